//! The GPU IISPH solver: its state, construction and dispatch helpers. The device data is in
//! `data.rs` (buffers, the uniforms), each stage's kernels and their recording in
//! `gpu/<stage>.rs` (one typed kernel struct per WGSL family, `shaders.rs` for how families
//! compose), the step in `step.rs`, what comes back in `readback.rs`.
//!
//! One step is two kinds of submission:
//! - **solve batches**: the first carries v*, the source and a_ii; each carries a batch of
//!   Jacobi iterations and, at its end, the final wall pressures, a^p and the integration,
//!   which run only in the batch where the solve ends (converged, or the last one allowed).
//!   The host reads the `info` block after each batch: iteration count, convergence,
//!   errors, the largest new speed and the first non-finite value. Inside a batch there is no
//!   host synchronisation.
//! - **commit**: confinement, then the sort (count, scan, scatter, per-cell sort by id,
//!   reorder), density, the boundary samples' sums and the viscosity bound for the next step,
//!   with the speeds and the mean pressure the next Δt needs and the gradient moment the next
//!   commit's scale needs. The host reads `info` again.
//!
//! Everything stays on the device between frames; `snapshot` reads the fluid back for export.

use super::context::GpuContext;
use super::shaders;
use crate::error::Result;
use crate::params::Params;
use crate::sampling::Sampled;
use crate::step_rules::StepRules;

use super::data::{check_fits, Buffers, GpuData};
pub use super::data::{uniform_bytes, ScanLevel, StepUniform, LIST_FF, LIST_FW, LIST_WF};
pub use super::info::INFO_SLOTS;
use super::readback::{Info, Profiler};

/// Values per workgroup of a reduction (`common.wgsl`'s `RED_WG`, held to it by
/// `tests/shaders.rs`).
pub use crate::reduction::RED_WG;
/// Default workgroup size of the particle passes (`WG` in `common.wgsl`).
pub const DEFAULT_WORKGROUP: u32 = 64;
/// The most fluid particles whose indices fit a list entry of 16 bits (`HALVES`).
pub const HALF_ENTRIES: u32 = 1 << 16;

/// The GPU IISPH solver.
pub struct GpuIisph {
    pub(super) ctx: GpuContext,
    pub(super) params: Params,
    pub(super) rules: StepRules,
    pub(super) time: f64,
    pub(super) steps: u64,
    pub(super) dt_prev: f32,
    /// The CFL step of this step (`StepRules::cfl_step`; 0 before the first).
    pub(super) cfl_dt: f32,
    pub(super) diagonal_scale: f32,
    /// The kernel-gradient scale of the passes since the last commit (its `kernel_l` is in the
    /// params uniform), and the one the next commit takes, from that commit's moment.
    pub(super) gradient_scale: f32,
    pub(super) next_gradient_scale: f32,
    /// The live fluid count: the last commit's (`INFO_LIVE` where fluid comes and goes).
    pub(super) n: u32,
    /// The fluid slots the buffers hold (`initial_capacity`), and the most they may grow to:
    /// the scene's particles and all its emitters lay (`Flows::emitted_over_run`).
    pub(super) capacity: u32,
    pub(super) most_capacity: u32,
    /// The scene without its fluid: what new buffers are made from when the run outgrows them
    /// (`grow`).
    pub(super) statics: Sampled,
    /// How many slots the particle passes of the submission being recorded cover: n, or in a
    /// commit n plus the layers it appends, which its sort may drop (every pass skips the slots
    /// at and beyond `params.fluid_count`, which the device sets from its sort).
    pub(super) span: u32,
    /// The emitters, sinks and open faces, the id the next emitted particle gets and the
    /// layers each emitter has laid (as on the CPU path).
    pub(super) flows: crate::flows::Flows,
    pub(super) next_id: u32,
    pub(super) layers: Vec<u64>,
    /// Where `fluid_count` lies in the params uniform (the sort copies its live count there).
    pub(super) count_offset: u64,
    pub(super) nb: u32,
    pub(super) cells: u32,
    pub(super) workgroup: u32,
    pub(super) bufs: Buffers,
    pub(super) level_stride: u32,
    pub(super) levels: Vec<ScanLevel>,
    pub(super) kernels: shaders::Kernels,
    pub(super) groups: shaders::BindGroups,
    pub(super) info: Info,
    /// Iterations of the previous solve: the size of the next first batch.
    pub(super) last_iterations: u32,
    pub(super) profiler: Option<Profiler>,
    /// Dispatches recorded since construction (for `bench`).
    pub(super) dispatches: std::cell::Cell<u64>,
    /// Capacities of the fluid → fluid, fluid → wall and wall → fluid lists.
    pub(super) list_capacity: [u32; 3],
    /// The subgroup size of the software adapter's subgroup passes, the density's tiles and the
    /// scan's blocks (`KernelOptions::software_subgroup`; 0: the walk lane by lane and the levels).
    pub(super) software_subgroup: u32,
    /// Whether the lists of fluid indices hold two entries a word (`KernelOptions::list_halves`).
    pub(super) list_halves: bool,
    /// The probe points (`Sampled::probe_points`; 0: none), the time from which a step's
    /// commit sums at them (`Solver::probes_due`), and the last sums it read back with the
    /// step count of the state they are for.
    pub(super) probe_count: u32,
    /// The probe points and those that move with an obstacle (`None`: they all stand still).
    pub(super) probe_motion: Option<(Vec<crate::probes::ProbePoint>, crate::probes::PointMotion)>,
    pub(super) probes_due: Option<f64>,
    pub(super) probe_sums: Option<(u64, Vec<crate::probes::PointSums>)>,
    /// The moving obstacles and domain (`None`: the samples stay as uploaded).
    pub(super) moving: Option<super::motion::GpuMotion>,
}

impl GpuIisph {
    /// Uploads a sampled scene and prepares the first step. Fails with the numbers when the
    /// adapter cannot hold the scene.
    pub fn new(
        ctx: GpuContext,
        params: Params,
        rules: StepRules,
        sampled: &Sampled,
    ) -> Result<GpuIisph> {
        Self::with_workgroup(ctx, params, rules, sampled, DEFAULT_WORKGROUP)
    }

    pub fn with_workgroup(
        ctx: GpuContext,
        params: Params,
        rules: StepRules,
        sampled: &Sampled,
        workgroup: u32,
    ) -> Result<GpuIisph> {
        let options = shaders::KernelOptions {
            workgroup,
            ..Default::default()
        };
        Self::with_options(ctx, params, rules, sampled, options)
    }

    /// With the kernels' overridable constants (for tests: lists so short that every pass
    /// walks the cells instead). List capacities above the defaults are lowered to them, and
    /// any list whose buffer would exceed the adapter's largest binding is shortened to fit
    /// (to none at all: then every pass walks the cells, as before the lists).
    pub fn with_options(
        ctx: GpuContext,
        params: Params,
        rules: StepRules,
        sampled: &Sampled,
        mut options: shaders::KernelOptions,
    ) -> Result<GpuIisph> {
        let n = sampled.fluid_positions.len() as u32;
        let nb = sampled.boundary_positions.len() as u32;
        let cells = params.grid_dims[3];
        let max = ctx.max_binding();
        let capacity64 = n as u64 + sampled.flows.emitted_over_run();
        check_fits(
            max,
            &ctx.info.to_string(),
            capacity64,
            nb as u64,
            cells as u64,
        )?;
        let most_capacity = capacity64 as u32;
        let capacity = initial_capacity(sampled, rules.time.end, most_capacity);
        let defaults = shaders::KernelOptions::default().list_capacity;
        let most = list_capacity_for(&params);
        // Options that ask for smaller lists than the defaults (a test of the overflow path)
        // get them; the defaults mean the scene's own.
        let asked = if options.list_capacity == defaults {
            most
        } else {
            std::array::from_fn(|k| options.list_capacity[k].min(most[k]))
        };
        // The lists and their halves are chosen for the most the run may hold, so that growing
        // needs new buffers only, not new kernels.
        let items = [most_capacity, most_capacity, nb];
        for k in 0..3 {
            options.list_capacity[k] = list_capacity_within(max, items[k]).min(asked[k]);
        }
        options.kernel_shape = params.kernel_shape;
        // Two list entries a word where every fluid index fits in 16 bits: a pass over a list
        // then loads half the words for its indices, and the lists take half the memory (on
        // lavapipe a^p and the wall pressure took 5–12 % less time, `BENCHMARKS.md`).
        options.list_halves &= most_capacity <= HALF_ENTRIES;
        // The tiled density and the subgroup scan where they were measured faster: a software
        // adapter with fixed-size subgroups (on lavapipe they take about a fifth off the
        // density pass and half off the sort's share, `BENCHMARKS.md`). Hardware GPUs keep the
        // walk lane by lane and the levels until a measurement on one says otherwise.
        options.software_subgroup = match ctx.subgroup_size {
            Some(size)
                if options.software_subgroups
                    && ctx.software
                    && options.workgroup.is_multiple_of(size) =>
            {
                size
            }
            _ => 0,
        };
        let workgroup = options.workgroup;
        let GpuData {
            bufs,
            level_stride,
            levels,
        } = GpuData::new(
            &ctx,
            &params,
            sampled,
            capacity,
            options.list_capacity,
            options.list_halves,
        );
        let kernels = shaders::Kernels::new(&ctx.device, &options);
        let groups = kernels.bind_groups(&ctx.device, &bufs);

        let diagonal_scale = params.diagonal_scale();
        let dt_prev = rules.first_dt();
        let mut solver = GpuIisph {
            ctx,
            params,
            rules,
            time: 0.0,
            steps: 0,
            dt_prev,
            cfl_dt: 0.0,
            diagonal_scale,
            gradient_scale: params.gradient_correction,
            next_gradient_scale: params.gradient_correction,
            n,
            capacity,
            most_capacity,
            statics: Sampled {
                fluid_positions: Vec::new(),
                fluid_velocities: Vec::new(),
                fluid_pressures: Vec::new(),
                ..sampled.clone()
            },
            span: n,
            flows: sampled.flows.clone(),
            next_id: n,
            layers: vec![0; sampled.flows.nozzles.len()],
            count_offset: super::data::fluid_count_offset(&params),
            nb,
            cells,
            workgroup,
            bufs,
            level_stride,
            levels,
            kernels,
            groups,
            info: Info::default(),
            last_iterations: 0,
            profiler: None,
            dispatches: std::cell::Cell::new(0),
            list_capacity: options.list_capacity,
            software_subgroup: options.software_subgroup,
            list_halves: options.list_halves,
            probe_count: sampled.probe_points.len() as u32,
            probe_motion: (!sampled.probe_motion.is_empty())
                .then(|| (sampled.probe_points.clone(), sampled.probe_motion.clone())),
            probes_due: None,
            probe_sums: None,
            moving: super::motion::GpuMotion::of(sampled, &params),
        };
        solver.write_step(StepUniform {
            dt: dt_prev,
            ..Default::default()
        });
        solver.reset_info();
        solver.place_samples(0.0);
        solver.write_poses();
        let mut enc = solver.encoder("wgsph.prepare");
        solver.encode_prepare(&mut enc);
        solver.info = solver.submit_and_read_info(enc)?;
        solver.next_gradient_scale = solver.scale_after_commit();
        Ok(solver)
    }

    /// The list capacities the kernels run with (the defaults, or what the adapter's largest
    /// binding allows).
    pub fn list_capacity(&self) -> [u32; 3] {
        self.list_capacity
    }

    /// The fluid slots the buffers hold now (they grow where emitters need more).
    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    /// Whether the lists of fluid indices hold two 16-bit entries a word.
    pub fn list_halves(&self) -> bool {
        self.list_halves
    }

    /// How many particles and wall samples the last commit found with more neighbours than
    /// their lists hold (they walk the cells; with none, s_i and a_ii leave the walk out).
    pub fn lists_overflowed(&self) -> u32 {
        self.info.words[super::readback::INFO_LIST_OVERFLOWS]
    }

    /// The subgroup size where the software adapter's subgroup passes run (the density in
    /// subgroup tiles, the scan one subgroup per block), `None` where they do not.
    pub fn software_subgroup(&self) -> Option<u32> {
        (self.software_subgroup > 0).then_some(self.software_subgroup)
    }

    /// Bytes the scene holds on the device.
    pub fn device_bytes(&self) -> u64 {
        self.bufs.total_bytes()
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The kernel-gradient scale the next commit takes (for parity tests).
    pub fn next_gradient_scale(&self) -> f32 {
        self.next_gradient_scale
    }

    /// The adapter this solver runs on.
    pub fn adapter(&self) -> &super::context::AdapterInfo {
        &self.ctx.info
    }

    pub(super) fn encoder(&self, label: &str) -> wgpu::CommandEncoder {
        self.ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
    }

    pub(super) fn write_step(&self, s: StepUniform) {
        self.ctx
            .queue
            .write_buffer(&self.bufs.step_u, 0, &super::data::uniform_bytes(&s));
    }

    /// Records one dispatch of `pipeline` over `threads` invocations in workgroups of
    /// `size`, with its family's bind group, split over y when there are more workgroups than
    /// one dimension allows.
    pub(super) fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        pipeline: &wgpu::ComputePipeline,
        threads: u32,
        size: u32,
    ) {
        let groups = threads.div_ceil(size).max(1);
        let max = self.ctx.limits.max_compute_workgroups_per_dimension;
        let (gx, gy) = if groups <= max {
            (groups, 1)
        } else {
            (max, groups.div_ceil(max))
        };
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.dispatch_workgroups(gx, gy, 1);
        self.dispatches.set(self.dispatches.get() + 1);
    }

    /// One invocation per fluid particle.
    pub(super) fn particles(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        pipeline: &wgpu::ComputePipeline,
    ) {
        self.dispatch(pass, group, pipeline, self.span, self.workgroup);
    }

    /// The first half of a reduction over the fluid: one partial per `RED_WG` particles.
    pub(super) fn reduction(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        pipeline: &wgpu::ComputePipeline,
    ) {
        self.dispatch(pass, group, pipeline, self.span, RED_WG);
    }

    /// The second half: one workgroup folds the partials in a fixed order.
    pub(super) fn fold(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        pipeline: &wgpu::ComputePipeline,
    ) {
        self.dispatch(pass, group, pipeline, 1, RED_WG);
    }
}

/// The fluid slots a run starts with: all it may hold (`most`) where nothing leaves, as then the
/// count only rises; with a sink or an open face, the scene's fluid and what its emitters lay in
/// the first quarter of the run, grown when the live count needs more (`GpuIisph::grow`).
fn initial_capacity(sampled: &Sampled, end: f64, most: u32) -> u32 {
    let flows = &sampled.flows;
    if !flows.has_outflow() {
        return most;
    }
    let early = sampled.fluid_positions.len() as u64 + flows.emitted_by(0.25 * end);
    early.min(most as u64) as u32
}

/// The lists' capacities for the scene's support: the defaults (`LIST_FF`, `LIST_FW`,
/// `LIST_WF`) at 2 d, scaled by the cube of a wider support, so that the BCC crystal's 58
/// neighbours at 2.4 d (26 at 2 d) fit: 83 / 56 / 35. Lists that overflow fall back to the
/// cell walk, which made a BCC dam break's step 17× slower on lavapipe.
fn list_capacity_for(params: &Params) -> [u32; 3] {
    let ratio = params.support_radius / (2.0 * params.spacing());
    let scale = ratio.powi(3).max(1.0);
    [
        super::data::LIST_FF,
        super::data::LIST_FW,
        super::data::LIST_WF,
    ]
    .map(|c| (c as f32 * scale).ceil() as u32)
}

/// The most entries a list of `items` rows (count row included) may hold within `max` bytes.
fn list_capacity_within(max: u64, items: u32) -> u32 {
    let rows = max / (super::data::WORD * items.max(1) as u64);
    rows.saturating_sub(1).min(u32::MAX as u64) as u32
}

#[cfg(test)]
mod tests {
    use super::super::data::check_fits;
    use super::list_capacity_within;

    /// Lists shrink to the adapter's largest binding: 128 MiB holds 48 entries and a count for
    /// 684,784 items, fewer for more, none at all for 33.6 M.
    #[test]
    fn lists_are_shortened_to_fit_the_largest_binding() {
        let max = 128 << 20;
        assert_eq!(list_capacity_within(max, 684_784), 48);
        assert_eq!(list_capacity_within(max, 1_000_000), 32);
        assert_eq!(list_capacity_within(max, 8_388_608), 3);
        assert_eq!(list_capacity_within(max, 33_554_432), 0);
    }

    #[test]
    fn a_scene_too_large_for_the_adapter_is_refused_with_the_numbers() {
        let max = 128 << 20;
        assert!(check_fits(max, "test adapter", 1_000_000, 500_000, 100_000).is_ok());
        let e = check_fits(max, "test adapter", 9_000_000, 500_000, 100_000)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("9000000 fluid particles")
                && e.contains("128.0 MiB")
                && e.contains("at most 8388608 fit"),
            "{e}"
        );
        let e = check_fits(max, "test adapter", 1000, 10_000_000, 100)
            .unwrap_err()
            .to_string();
        assert!(e.contains("boundary samples"), "{e}");
    }
}
