//! The GPU IISPH step: buffers, pipelines and the dispatch sequence.
//!
//! One step is two kinds of submission:
//! - **solve batches**: the first carries v*, the source and a_ii; each carries a batch of
//!   Jacobi iterations and, at its end, the final wall pressures, a^p and the integration,
//!   which run only in the batch where the solve ends (converged, or the last one allowed).
//!   The host reads the 80-byte `info` block after each batch: iteration count, convergence,
//!   errors, the largest new speed and the first non-finite value. Inside a batch there is no
//!   host synchronisation.
//! - **commit**: confinement, then the sort (count, scan, scatter, per-cell sort by id,
//!   reorder), density, the boundary samples' sums and the viscosity bound for the next step,
//!   with the speeds and the mean pressure the next Δt needs and the gradient moment the next
//!   commit's scale needs. The host reads `info` again.
//!
//! Everything stays on the device between frames; `snapshot` reads the fluid back for export.

use glam::Vec3;
use wgpu::util::DeviceExt;

use super::context::GpuContext;
use super::shaders;
use crate::cpu::grid::{permute, Grid};
use crate::cpu::iisph::{ISOLATED_DIAGONAL, MAX_RETRIES};
use crate::error::{Error, Result};
use crate::params::Params;
use crate::sampling::Sampled;
use crate::scene::TimeSettings;
use crate::solver::{Snapshot, Solver, SolverState, StageData, StepStats};

/// Must equal `RED_WG` in `common.wgsl` (`tests/shaders.rs` checks it).
pub const RED_WG: u32 = 256;
/// Default workgroup size of the particle passes (`WG` in `common.wgsl`).
pub const DEFAULT_WORKGROUP: u32 = 64;
/// Slots of the `info` buffer (see `common.wgsl`).
const INFO_WORDS: usize = 20;
const INFO_CFL_SPEED: usize = 0;
const INFO_SPEED: usize = 1;
const INFO_VISC_RATE: usize = 2;
const INFO_NEW_SPEED: usize = 3;
const INFO_BAD: usize = 4;
const INFO_ESCAPED: usize = 5;
const INFO_ITERATIONS: usize = 6;
const INFO_CONVERGED: usize = 7;
const INFO_ERR_MEAN: usize = 8;
const INFO_ERR_MAX: usize = 9;
const INFO_COMPRESSION_MEAN: usize = 10;
const INFO_COMPRESSION_MAX: usize = 11;
const INFO_CONTACTS: usize = 12;
const INFO_OVERSHOOT: usize = 13;
const INFO_PRESSURE_MEAN: usize = 14;
const INFO_MOMENT_SUM: usize = 15;
const INFO_INTERIOR: usize = 16;

/// Every `info` slot by its WGSL name, for the test that holds `common.wgsl` to them.
pub const INFO_SLOTS: [(&str, usize); 17] = [
    ("INFO_CFL_SPEED", INFO_CFL_SPEED),
    ("INFO_SPEED", INFO_SPEED),
    ("INFO_VISC_RATE", INFO_VISC_RATE),
    ("INFO_NEW_SPEED", INFO_NEW_SPEED),
    ("INFO_BAD", INFO_BAD),
    ("INFO_ESCAPED", INFO_ESCAPED),
    ("INFO_ITERATIONS", INFO_ITERATIONS),
    ("INFO_CONVERGED", INFO_CONVERGED),
    ("INFO_ERR_MEAN", INFO_ERR_MEAN),
    ("INFO_ERR_MAX", INFO_ERR_MAX),
    ("INFO_COMPRESSION_MEAN", INFO_COMPRESSION_MEAN),
    ("INFO_COMPRESSION_MAX", INFO_COMPRESSION_MAX),
    ("INFO_CONTACTS", INFO_CONTACTS),
    ("INFO_OVERSHOOT", INFO_OVERSHOOT),
    ("INFO_PRESSURE_MEAN", INFO_PRESSURE_MEAN),
    ("INFO_MOMENT_SUM", INFO_MOMENT_SUM),
    ("INFO_INTERIOR", INFO_INTERIOR),
];

/// The per-submission uniform (twin of `StepUniform` in `common.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct StepUniform {
    pub dt: f32,
    pub sub_dt: f32,
    pub tiny: f32,
    pub finish: u32,
    /// 1/Δt as the host rounds it (the wall contact multiplies by it on both paths).
    pub inv_dt: f32,
    /// η of this solve (`cpu::iisph::solve_bounds`: tighter for the first).
    pub eta: f32,
    pub _pad: [u32; 2],
}

/// One level of the multi-level scan (twin of `ScanLevel` in `common.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ScanLevel {
    pub count: u32,
    pub offset: u32,
    pub sums: u32,
    pub _pad: u32,
}

/// The device buffers, named as in `bindings.wgsl`.
struct Buffers {
    params: wgpu::Buffer,
    step: wgpu::Buffer,
    x: wgpu::Buffer,
    v: wgpu::Buffer,
    x_new: wgpu::Buffer,
    v_new: wgpu::Buffer,
    p: wgpu::Buffer,
    p_tmp: wgpu::Buffer,
    p_start: wgpu::Buffer,
    id: wgpu::Buffer,
    id_tmp: wgpu::Buffer,
    rho: wgpu::Buffer,
    v_star: wgpu::Buffer,
    v_tmp: wgpu::Buffer,
    grad_sum: wgpu::Buffer,
    sa: wgpu::Buffer,
    a_p: wgpu::Buffer,
    partials: wgpu::Buffer,
    cell_count: wgpu::Buffer,
    scan: wgpu::Buffer,
    order: wgpu::Buffer,
    b_x: wgpu::Buffer,
    b_start: wgpu::Buffer,
    b_state: wgpu::Buffer,
    info: wgpu::Buffer,
    levels: wgpu::Buffer,
    info_readback: wgpu::Buffer,
}

/// What the host last read from `info`.
#[derive(Clone, Copy, Debug, Default)]
struct Info {
    words: [u32; INFO_WORDS],
}

impl Info {
    fn f(&self, slot: usize) -> f32 {
        f32::from_bits(self.words[slot])
    }
}

/// Passes timestamped per submission at most.
const PROFILED_PASSES: usize = 32;

/// Timestamp queries around every compute pass, summed per stage.
struct Profiler {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// Stage of each pass recorded in the submission being built.
    labels: std::cell::RefCell<Vec<&'static str>>,
    /// Device seconds per stage so far.
    totals: std::cell::RefCell<Vec<(&'static str, f64)>>,
    period_ns: f64,
}

/// The GPU IISPH solver.
pub struct GpuIisph {
    ctx: GpuContext,
    params: Params,
    time_settings: TimeSettings,
    time: f64,
    steps: u64,
    dt_prev: f32,
    diagonal_scale: f32,
    /// The kernel-gradient scale of the passes since the last commit (its `kernel_l` is in the
    /// params uniform), and the one the next commit takes, from that commit's moment.
    gradient_scale: f32,
    next_gradient_scale: f32,
    n: u32,
    nb: u32,
    cells: u32,
    workgroup: u32,
    bufs: Buffers,
    group0: wgpu::BindGroup,
    group1: wgpu::BindGroup,
    level_stride: u32,
    levels: Vec<ScanLevel>,
    pipelines: shaders::Pipelines,
    info: Info,
    /// Iterations of the previous solve: the size of the next first batch.
    last_iterations: u32,
    profiler: Option<Profiler>,
}

/// Bytes of one f32 vec4 / vec2 / scalar.
const VEC4: u64 = 16;
const VEC2: u64 = 8;
const WORD: u64 = 4;

impl GpuIisph {
    /// Uploads a sampled scene and prepares the first step. Fails with the numbers when the
    /// adapter cannot hold the scene.
    pub fn new(
        ctx: GpuContext,
        params: Params,
        time_settings: TimeSettings,
        sampled: &Sampled,
    ) -> Result<GpuIisph> {
        Self::with_workgroup(ctx, params, time_settings, sampled, DEFAULT_WORKGROUP)
    }

    pub fn with_workgroup(
        ctx: GpuContext,
        params: Params,
        time_settings: TimeSettings,
        sampled: &Sampled,
        workgroup: u32,
    ) -> Result<GpuIisph> {
        let n = sampled.fluid_positions.len() as u32;
        let nb = sampled.boundary_positions.len() as u32;
        let cells = params.grid_dims[3];
        check_fits(
            ctx.max_binding(),
            &ctx.info.to_string(),
            n as u64,
            nb as u64,
            cells as u64,
        )?;
        let device = &ctx.device;

        // The boundary is static: sort it once, on the CPU, exactly as the CPU path does.
        let mut bgrid = Grid::new(&params);
        let bid: Vec<u32> = (0..nb).collect();
        bgrid.build(&sampled.boundary_positions, &bid);
        let mut xb = Vec::new();
        permute(&bgrid.order, &sampled.boundary_positions, &mut xb);

        // Scan levels: level 0 scans cells + 1 entries into region 0.
        let mut levels = Vec::new();
        let (mut count, mut offset, mut next) = (cells + 1, 0u32, cells + 1);
        loop {
            let blocks = count.div_ceil(RED_WG);
            levels.push(ScanLevel {
                count,
                offset,
                sums: next,
                _pad: 0,
            });
            next += blocks;
            if blocks == 1 {
                break;
            }
            offset = levels.last().unwrap().sums;
            count = blocks;
        }
        let scan_len = next as u64;
        let level_stride = ctx.limits.min_uniform_buffer_offset_alignment.max(16);
        let mut level_bytes = vec![0u8; level_stride as usize * levels.len()];
        for (k, l) in levels.iter().enumerate() {
            let at = k * level_stride as usize;
            level_bytes[at..at + 16].copy_from_slice(bytemuck::bytes_of(l));
        }

        let storage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        let empty = |label: &str, bytes: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes.max(16).next_multiple_of(4),
                usage: storage,
                mapped_at_creation: false,
            })
        };
        let init = |label: &str, contents: &[u8]| {
            let mut bytes = contents.to_vec();
            bytes.resize(bytes.len().max(16), 0);
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &bytes,
                usage: storage,
            })
        };
        let n64 = n as u64;
        let vec4s =
            |v: &[Vec3]| -> Vec<[f32; 4]> { v.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect() };
        let ids: Vec<u32> = (0..n).collect();
        let viscous = params.viscosity > 0.0;
        let bufs = Buffers {
            params: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("wgsph.params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            }),
            step: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("wgsph.step"),
                size: std::mem::size_of::<StepUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            x: empty("wgsph.x", VEC4 * n64),
            v: empty("wgsph.v", VEC4 * n64),
            x_new: init(
                "wgsph.x_new",
                bytemuck::cast_slice(&vec4s(&sampled.fluid_positions)),
            ),
            v_new: init(
                "wgsph.v_new",
                bytemuck::cast_slice(&vec4s(&sampled.fluid_velocities)),
            ),
            p: empty("wgsph.p", WORD * n64),
            // The sort gathers the first pressures from here: the hydrostatic guess.
            p_tmp: init(
                "wgsph.p_tmp",
                bytemuck::cast_slice(&sampled.fluid_pressures),
            ),
            p_start: empty("wgsph.p_start", WORD * n64),
            id: empty("wgsph.id", WORD * n64),
            id_tmp: init("wgsph.id_tmp", bytemuck::cast_slice(&ids)),
            rho: empty("wgsph.rho", VEC2 * n64),
            v_star: empty("wgsph.v_star", VEC4 * n64),
            v_tmp: empty("wgsph.v_tmp", if viscous { VEC4 * n64 } else { 16 }),
            grad_sum: empty("wgsph.grad_sum", VEC4 * n64),
            sa: empty("wgsph.sa", VEC2 * n64),
            a_p: empty("wgsph.a_p", VEC4 * n64),
            partials: empty("wgsph.partials", VEC2 * n.div_ceil(RED_WG) as u64),
            cell_count: empty("wgsph.cell_count", WORD * cells as u64),
            scan: empty("wgsph.scan", WORD * scan_len),
            order: empty("wgsph.order", WORD * n64),
            b_x: init("wgsph.b_x", bytemuck::cast_slice(&vec4s(&xb))),
            b_start: init("wgsph.b_start", bytemuck::cast_slice(&bgrid.cell_start)),
            b_state: empty("wgsph.b_state", VEC4 * nb as u64),
            info: empty("wgsph.info", WORD * INFO_WORDS as u64),
            levels: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("wgsph.levels"),
                contents: &level_bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            }),
            info_readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("wgsph.info_readback"),
                size: WORD * INFO_WORDS as u64,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        };

        let uniform = |binding: u32, dynamic: bool| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: dynamic,
                min_binding_size: None,
            },
            count: None,
        };
        let mut entries = vec![uniform(0, false), uniform(1, false)];
        for binding in 2..2 + super::context::STORAGE_BUFFERS {
            entries.push(wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: false },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            });
        }
        let layout0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("wgsph.layout.state"),
            entries: &entries,
        });
        let layout1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("wgsph.layout.scan_level"),
            entries: &[uniform(0, true)],
        });
        let b = &bufs;
        let order: [&wgpu::Buffer; 24] = [
            &b.params,
            &b.step,
            &b.x,
            &b.v,
            &b.x_new,
            &b.v_new,
            &b.p,
            &b.p_tmp,
            &b.id,
            &b.id_tmp,
            &b.rho,
            &b.v_star,
            &b.v_tmp,
            &b.grad_sum,
            &b.sa,
            &b.a_p,
            &b.partials,
            &b.cell_count,
            &b.scan,
            &b.order,
            &b.b_x,
            &b.b_start,
            &b.b_state,
            &b.info,
        ];
        let group_entries: Vec<wgpu::BindGroupEntry> = order
            .iter()
            .enumerate()
            .map(|(k, buf)| wgpu::BindGroupEntry {
                binding: k as u32,
                resource: buf.as_entire_binding(),
            })
            .collect();
        let group0 = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("wgsph.group.state"),
            layout: &layout0,
            entries: &group_entries,
        });
        let group1 = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("wgsph.group.scan_level"),
            layout: &layout1,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &bufs.levels,
                    offset: 0,
                    size: Some(std::num::NonZeroU64::new(16).unwrap()),
                }),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("wgsph.pipeline_layout"),
            bind_group_layouts: &[Some(&layout0), Some(&layout1)],
            immediate_size: 0,
        });
        let pipelines = shaders::Pipelines::new(device, &pipeline_layout, workgroup);

        let diagonal_scale = params.diagonal_scale();
        let dt_prev = time_settings.dt.unwrap_or(time_settings.dt_max) as f32;
        let mut solver = GpuIisph {
            ctx,
            params,
            time_settings,
            time: 0.0,
            steps: 0,
            dt_prev,
            diagonal_scale,
            gradient_scale: params.gradient_correction,
            next_gradient_scale: params.gradient_correction,
            n,
            nb,
            cells,
            workgroup,
            bufs,
            group0,
            group1,
            level_stride,
            levels,
            pipelines,
            info: Info::default(),
            last_iterations: 0,
            profiler: None,
        };
        solver.write_step(StepUniform {
            dt: dt_prev,
            ..Default::default()
        });
        solver.reset_info();
        let mut enc = solver.encoder("wgsph.prepare");
        solver.encode_prepare(&mut enc);
        solver.info = solver.submit_and_read_info(enc)?;
        solver.next_gradient_scale = solver.scale_after_commit();
        Ok(solver)
    }

    /// The gradient scale the next commit takes, from the moment the last one summed (the host
    /// half of `kernel::next_gradient_scale`, the same call as the CPU path's).
    fn scale_after_commit(&self) -> f32 {
        crate::kernel::next_gradient_scale(
            self.gradient_scale,
            self.info.f(INFO_MOMENT_SUM) as f64,
            self.info.words[INFO_INTERIOR],
            self.params.gradient_correction,
        )
    }

    /// Makes `scale` the kernel-gradient scale of every pass from the next submission on.
    fn set_gradient_scale(&mut self, scale: f32) {
        self.gradient_scale = scale;
        self.params.kernel_l = self.params.kernel_scaled(scale).constants().1;
        self.ctx
            .queue
            .write_buffer(&self.bufs.params, 0, bytemuck::bytes_of(&self.params));
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The kernel-gradient scale the next commit takes (for parity tests).
    pub fn next_gradient_scale(&self) -> f32 {
        self.next_gradient_scale
    }

    /// Mean wall seconds of one host round trip (an empty submission, then mapping the 80-byte
    /// `info` block back): what each convergence check between Jacobi batches costs.
    pub fn round_trip_seconds(&self, trips: u32) -> Result<f64> {
        let start = std::time::Instant::now();
        for _ in 0..trips {
            let enc = self.encoder("wgsph.round_trip");
            self.submit_and_read_info(enc)?;
        }
        Ok(start.elapsed().as_secs_f64() / trips.max(1) as f64)
    }

    /// The adapter this solver runs on.
    pub fn adapter(&self) -> &super::context::AdapterInfo {
        &self.ctx.info
    }

    fn encoder(&self, label: &str) -> wgpu::CommandEncoder {
        self.ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
    }

    fn write_step(&self, s: StepUniform) {
        self.ctx
            .queue
            .write_buffer(&self.bufs.step, 0, bytemuck::bytes_of(&s));
    }

    /// Zeroes every `info` slot (the non-finite marker to !0) at the start of the next
    /// submission.
    fn reset_info(&self) {
        let mut words = [0u32; INFO_WORDS];
        words[INFO_BAD] = u32::MAX;
        self.ctx
            .queue
            .write_buffer(&self.bufs.info, 0, bytemuck::cast_slice(&words));
    }

    /// Resets the solve's `info` slots (3–9, 12–13) at the start of the next submission,
    /// keeping the state's maxima and compression from the last commit.
    fn reset_solve_info(&self) {
        let mut words = [0u32; 7];
        words[INFO_BAD - INFO_NEW_SPEED] = u32::MAX;
        self.ctx.queue.write_buffer(
            &self.bufs.info,
            (INFO_NEW_SPEED * 4) as u64,
            bytemuck::cast_slice(&words),
        );
        self.ctx.queue.write_buffer(
            &self.bufs.info,
            (INFO_CONTACTS * 4) as u64,
            bytemuck::cast_slice(&[0u32; 2]),
        );
    }

    /// Begins a compute pass; with profiling on, its start and end are timestamped and its
    /// time is added to `stage`.
    fn begin_pass<'e>(
        &self,
        enc: &'e mut wgpu::CommandEncoder,
        label: &'static str,
        stage: &'static str,
    ) -> wgpu::ComputePass<'e> {
        let writes = self.profiler.as_ref().and_then(|p| {
            let mut labels = p.labels.borrow_mut();
            if labels.len() >= PROFILED_PASSES {
                return None;
            }
            let k = labels.len() as u32;
            labels.push(stage);
            Some(wgpu::ComputePassTimestampWrites {
                query_set: &p.set,
                beginning_of_pass_write_index: Some(2 * k),
                end_of_pass_write_index: Some(2 * k + 1),
            })
        });
        enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: writes,
        })
    }

    /// Timestamps every compute pass from now on (when the adapter has timestamp queries),
    /// for `stage_seconds`. Costs one more readback per submission.
    pub fn enable_profiling(&mut self) -> bool {
        if !self.ctx.timestamps || self.profiler.is_some() {
            return self.profiler.is_some();
        }
        let device = &self.ctx.device;
        let bytes = 16 * PROFILED_PASSES as u64;
        self.profiler = Some(Profiler {
            set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("wgsph.timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2 * PROFILED_PASSES as u32,
            }),
            resolve: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("wgsph.timestamps.resolve"),
                size: bytes,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("wgsph.timestamps.readback"),
                size: bytes,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            labels: std::cell::RefCell::new(Vec::new()),
            totals: std::cell::RefCell::new(Vec::new()),
            period_ns: self.ctx.queue.get_timestamp_period() as f64,
        });
        true
    }

    /// Records one dispatch of `threads` invocations in workgroups of `size`, split over y
    /// when there are more workgroups than one dimension allows.
    fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        pipeline: &wgpu::ComputePipeline,
        threads: u32,
        size: u32,
        level: usize,
    ) {
        let groups = threads.div_ceil(size).max(1);
        let max = self.ctx.limits.max_compute_workgroups_per_dimension;
        let (gx, gy) = if groups <= max {
            (groups, 1)
        } else {
            (max, groups.div_ceil(max))
        };
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &self.group0, &[]);
        pass.set_bind_group(1, &self.group1, &[level as u32 * self.level_stride]);
        pass.dispatch_workgroups(gx, gy, 1);
    }

    fn particles(&self, pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline) {
        self.dispatch(pass, pipeline, self.n, self.workgroup, 0);
    }

    fn samples(&self, pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline) {
        self.dispatch(pass, pipeline, self.nb, self.workgroup, 0);
    }

    /// Sort (from x_new, v_new, p_tmp, id_tmp into the sorted state), density, the boundary
    /// samples' sums and the viscosity bound.
    fn encode_prepare(&self, enc: &mut wgpu::CommandEncoder) {
        enc.clear_buffer(&self.bufs.cell_count, 0, None);
        {
            let mut pass = self.begin_pass(enc, "wgsph.grid.count_scan", "sort");
            self.particles(&mut pass, &self.pipelines.grid.count_cells);
            for (k, level) in self.levels.iter().enumerate() {
                let scan = &self.pipelines.scan;
                let entry = if k == 0 {
                    &scan.scan_counts
                } else {
                    &scan.scan_level
                };
                self.dispatch(&mut pass, entry, level.count, RED_WG, k);
            }
            for k in (0..self.levels.len() - 1).rev() {
                self.dispatch(
                    &mut pass,
                    &self.pipelines.scan.scan_add,
                    self.levels[k].count,
                    RED_WG,
                    k,
                );
            }
        }
        enc.clear_buffer(&self.bufs.cell_count, 0, None);
        let mut pass = self.begin_pass(enc, "wgsph.grid.sort", "sort");
        self.particles(&mut pass, &self.pipelines.grid.scatter);
        self.dispatch(
            &mut pass,
            &self.pipelines.grid.sort_cells,
            self.cells,
            self.workgroup,
            0,
        );
        self.particles(&mut pass, &self.pipelines.grid.reorder);
        drop(pass);
        let mut pass = self.begin_pass(enc, "wgsph.density", "density, wall sums, bounds");
        self.particles(&mut pass, &self.pipelines.density.density);
        // The moments `density` left in rho.y, before `viscosity_rate` overwrites them.
        self.dispatch(
            &mut pass,
            &self.pipelines.density.gradient_moment,
            self.n,
            RED_WG,
            0,
        );
        self.dispatch(
            &mut pass,
            &self.pipelines.density.reduce_moment,
            1,
            RED_WG,
            0,
        );
        self.samples(&mut pass, &self.pipelines.density.boundary_weights);
        if self.params.viscosity > 0.0 {
            self.particles(&mut pass, &self.pipelines.density.viscosity_rate);
        }
        self.dispatch(
            &mut pass,
            &self.pipelines.density.compression,
            self.n,
            RED_WG,
            0,
        );
        self.dispatch(
            &mut pass,
            &self.pipelines.density.reduce_compression,
            1,
            RED_WG,
            0,
        );
        if !self.params.is_wcsph() && self.time_settings.dt.is_none() {
            self.dispatch(
                &mut pass,
                &self.pipelines.density.pressure_sum,
                self.n,
                RED_WG,
                0,
            );
            self.dispatch(
                &mut pass,
                &self.pipelines.density.reduce_pressure,
                1,
                RED_WG,
                0,
            );
        }
    }

    /// v*, source and diagonal for the step in the step uniform.
    fn encode_predict(&self, enc: &mut wgpu::CommandEncoder, substeps: u32) {
        self.encode_predict_velocity(enc, substeps);
        let mut pass = self.begin_pass(enc, "wgsph.advect.source", "source, a_ii");
        self.particles(&mut pass, &self.pipelines.advect.source_diagonal);
    }

    /// v* = v + Δt g, then the viscosity substeps.
    fn encode_predict_velocity(&self, enc: &mut wgpu::CommandEncoder, substeps: u32) {
        {
            let mut pass = self.begin_pass(enc, "wgsph.advect.predict", "v* and viscosity");
            self.particles(&mut pass, &self.pipelines.advect.predict_gravity);
            for k in 0..substeps {
                let entry = if k % 2 == 0 {
                    &self.pipelines.advect.viscosity_to_tmp
                } else {
                    &self.pipelines.advect.viscosity_to_star
                };
                self.particles(&mut pass, entry);
            }
        }
        if substeps % 2 == 1 {
            enc.copy_buffer_to_buffer(
                &self.bufs.v_tmp,
                0,
                &self.bufs.v_star,
                0,
                VEC4 * self.n as u64,
            );
        }
        let mut pass = self.begin_pass(enc, "wgsph.advect.contact", "v* and viscosity");
        self.particles(&mut pass, &self.pipelines.advect.wall_contact);
    }

    /// `iterations` Jacobi iterations, then the passes that end a solve (they run only if
    /// it ended in this batch).
    fn encode_batch(&self, enc: &mut wgpu::CommandEncoder, iterations: u32) {
        let mut pass = self.begin_pass(enc, "wgsph.iisph.batch", "Jacobi and integrate");
        for _ in 0..iterations {
            self.samples(&mut pass, &self.pipelines.iisph.boundary_pressure);
            self.particles(&mut pass, &self.pipelines.iisph.pressure_accel);
            self.dispatch(&mut pass, &self.pipelines.iisph.jacobi, self.n, RED_WG, 0);
            self.dispatch(&mut pass, &self.pipelines.iisph.reduce_error, 1, RED_WG, 0);
        }
        self.samples(&mut pass, &self.pipelines.iisph.boundary_pressure_final);
        self.particles(&mut pass, &self.pipelines.iisph.pressure_accel_final);
        self.particles(&mut pass, &self.pipelines.integrate.integrate);
    }

    fn submit_and_read_info(&self, mut enc: wgpu::CommandEncoder) -> Result<Info> {
        let bytes = WORD * INFO_WORDS as u64;
        enc.copy_buffer_to_buffer(&self.bufs.info, 0, &self.bufs.info_readback, 0, bytes);
        let timed = self
            .profiler
            .as_ref()
            .map_or(0, |p| p.labels.borrow().len());
        if let (Some(p), true) = (&self.profiler, timed > 0) {
            let n = 2 * timed as u32;
            enc.resolve_query_set(&p.set, 0..n, &p.resolve, 0);
            enc.copy_buffer_to_buffer(&p.resolve, 0, &p.readback, 0, 8 * n as u64);
        }
        self.ctx.queue.submit([enc.finish()]);
        if let (Some(p), true) = (&self.profiler, timed > 0) {
            let words = read_mapped(&self.ctx, &p.readback, 16 * timed as u64)?;
            let stamps: &[u64] = bytemuck::cast_slice(&words);
            let mut labels = p.labels.borrow_mut();
            let mut totals = p.totals.borrow_mut();
            for (k, stage) in labels.iter().enumerate() {
                let ns = stamps[2 * k + 1].saturating_sub(stamps[2 * k]) as f64 * p.period_ns;
                match totals.iter_mut().find(|(s, _)| s == stage) {
                    Some(t) => t.1 += 1e-9 * ns,
                    None => totals.push((stage, 1e-9 * ns)),
                }
            }
            labels.clear();
        }
        let words = read_mapped(&self.ctx, &self.bufs.info_readback, bytes)?;
        let mut info = Info::default();
        info.words.copy_from_slice(bytemuck::cast_slice(&words));
        Ok(info)
    }

    /// Δt from the GPU's reduction of max|v + Δt_prev g| after the last sort.
    fn choose_dt(&self, dt_limit: f64) -> (f32, bool) {
        let vmax = self.info.f(INFO_CFL_SPEED);
        let pressure_mean = self.info.f(INFO_PRESSURE_MEAN);
        crate::solver::choose_dt(
            &self.time_settings,
            &self.params,
            vmax,
            pressure_mean,
            dt_limit,
        )
    }

    /// Explicit viscosity substeps for a step of `dt` (as on the CPU).
    fn substeps(&self, dt: f32) -> u32 {
        let nu = self.params.viscosity;
        if nu == 0.0 {
            return 0;
        }
        let dmax = self.info.f(INFO_VISC_RATE);
        let limit = if dmax > 0.0 {
            1.0 / (nu * dmax)
        } else {
            f32::INFINITY
        };
        (dt / limit).ceil().max(1.0) as u32
    }

    /// Predict and solve for a step of `dt`, integrating into x_new / v_new. `restore`
    /// resets p to the step's starting pressures first (a retry). Returns the last `info`
    /// and the number of round trips.
    fn solve(&mut self, dt: f32, restore: bool) -> Result<(Info, u32)> {
        let substeps = self.substeps(dt);
        let (eta, max_iterations) = crate::cpu::iisph::solve_bounds(&self.params, self.steps);
        let mut uniform = StepUniform {
            dt,
            sub_dt: if substeps > 0 {
                dt / substeps as f32
            } else {
                0.0
            },
            tiny: ISOLATED_DIAGONAL * self.diagonal_scale * dt * dt,
            finish: 0,
            inv_dt: 1.0 / dt,
            eta,
            _pad: [0; 2],
        };
        let max_it = max_iterations.max(1);
        let first = self
            .last_iterations
            .max(self.params.min_iterations)
            .clamp(1, max_it);
        let mut issued = 0u32;
        let mut trips = 0u32;
        let mut enc = self.encoder("wgsph.solve");
        if restore {
            enc.copy_buffer_to_buffer(&self.bufs.p_start, 0, &self.bufs.p, 0, WORD * self.n as u64);
        } else {
            enc.copy_buffer_to_buffer(&self.bufs.p, 0, &self.bufs.p_start, 0, WORD * self.n as u64);
        }
        self.reset_solve_info();
        if self.params.is_wcsph() {
            // Local pressure: the state equation, then the final passes and the integration.
            self.encode_predict_velocity(&mut enc, substeps);
            uniform.finish = 1;
            self.write_step(uniform);
            {
                let mut pass =
                    self.begin_pass(&mut enc, "wgsph.wcsph", "state equation and integrate");
                self.particles(&mut pass, &self.pipelines.advect.state_equation);
                self.samples(&mut pass, &self.pipelines.iisph.boundary_pressure_final);
                self.particles(&mut pass, &self.pipelines.iisph.pressure_accel_final);
                self.particles(&mut pass, &self.pipelines.integrate.integrate);
            }
            let mut info = self.submit_and_read_info(enc)?;
            // The error of a WCSPH step is the compression its state equation saw.
            info.words[INFO_ERR_MEAN] = self.info.words[INFO_COMPRESSION_MEAN];
            info.words[INFO_ERR_MAX] = self.info.words[INFO_COMPRESSION_MAX];
            return Ok((info, 1));
        }
        self.encode_predict(&mut enc, substeps);
        let mut batch = first;
        loop {
            let batch_now = batch.min(max_it - issued);
            uniform.finish = (issued + batch_now >= max_it) as u32;
            self.write_step(uniform);
            self.encode_batch(&mut enc, batch_now);
            issued += batch_now;
            let info = self.submit_and_read_info(enc)?;
            trips += 1;
            if info.words[INFO_CONVERGED] != 0 || uniform.finish != 0 {
                return Ok((info, trips));
            }
            batch = (first / 2).max(2);
            enc = self.encoder("wgsph.solve");
        }
    }

    /// Runs v*, source, a_ii and a solve of exactly the scene's iteration bounds for a step
    /// of `dt` from the current state, without integrating it into the state; returns the
    /// stage data in sorted order (for parity tests against `CpuIisph::probe_solve`).
    pub fn probe_solve(&mut self, dt: f32) -> Result<StageData> {
        let (info, _) = self.solve(dt, false)?;
        let mut data = self.stage_data()?;
        data.iterations = info.words[INFO_ITERATIONS];
        // Leave the pressures as they were for a later step.
        let mut enc = self.encoder("wgsph.probe_restore");
        enc.copy_buffer_to_buffer(&self.bufs.p_start, 0, &self.bufs.p, 0, WORD * self.n as u64);
        self.ctx.queue.submit([enc.finish()]);
        Ok(data)
    }

    /// The sorted state and the per-stage arrays as they are now.
    pub fn stage_data(&self) -> Result<StageData> {
        let n = self.n as u64;
        let ids: Vec<u32> = self.read(&self.bufs.id, WORD * n)?;
        let cell_start: Vec<u32> = self.read(&self.bufs.scan, WORD * (self.cells as u64 + 1))?;
        let rho: Vec<[f32; 2]> = self.read(&self.bufs.rho, VEC2 * n)?;
        let sa: Vec<[f32; 2]> = self.read(&self.bufs.sa, VEC2 * n)?;
        let pressure: Vec<f32> = self.read(&self.bufs.p, WORD * n)?;
        let a_p: Vec<[f32; 4]> = self.read(&self.bufs.a_p, VEC4 * n)?;
        let positions: Vec<[f32; 4]> = self.read(&self.bufs.x, VEC4 * n)?;
        Ok(StageData {
            ids,
            cell_start,
            positions: positions
                .iter()
                .map(|a| Vec3::new(a[0], a[1], a[2]))
                .collect(),
            density: rho.iter().map(|a| a[0]).collect(),
            source: sa.iter().map(|a| a[0]).collect(),
            diagonal: sa.iter().map(|a| a[1]).collect(),
            pressure,
            pressure_accel: a_p.iter().map(|a| Vec3::new(a[0], a[1], a[2])).collect(),
            iterations: 0,
        })
    }

    fn read<T: bytemuck::Pod>(&self, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<T>> {
        let bytes = bytes.max(4);
        let staging = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("wgsph.readback"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.encoder("wgsph.readback");
        enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes);
        self.ctx.queue.submit([enc.finish()]);
        let words = read_mapped(&self.ctx, &staging, bytes)?;
        Ok(bytemuck::cast_slice(&words).to_vec())
    }
}

/// Maps a MAP_READ buffer after the queue's work is done and copies out its first `bytes`.
fn read_mapped(ctx: &GpuContext, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u32>> {
    let slice = buffer.slice(0..bytes);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Unsupported(format!("GPU device lost while waiting: {e}")))?;
    rx.recv()
        .map_err(|_| Error::Unsupported("GPU readback was dropped".into()))?
        .map_err(|e| Error::Unsupported(format!("GPU readback failed: {e}")))?;
    let words = {
        let view = slice
            .get_mapped_range()
            .map_err(|e| Error::Unsupported(format!("GPU readback could not be mapped: {e}")))?;
        bytemuck::cast_slice::<u8, u32>(&view).to_vec()
    };
    buffer.unmap();
    Ok(words)
}

/// Refuses a scene whose largest buffer exceeds what the adapter binds (`max` bytes), with
/// the numbers.
fn check_fits(max: u64, adapter: &str, n: u64, nb: u64, cells: u64) -> Result<()> {
    let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
    let need = [
        ("fluid particles", n, VEC4 * n),
        ("boundary samples", nb, VEC4 * nb),
        ("grid cells", cells, WORD * (cells + 1) * 2),
    ];
    for (what, count, bytes) in need {
        if bytes > max {
            let fit = match what {
                "fluid particles" | "boundary samples" => max / VEC4,
                _ => max / (2 * WORD),
            };
            return Err(Error::Unsupported(format!(
                "the scene has {count} {what}, which need {:.1} MiB in one buffer; adapter {} binds at most {:.1} MiB, so at most {fit} fit: use a larger particle_radius or a smaller domain",
                mib(bytes),
                adapter,
                mib(max)
            )));
        }
    }
    Ok(())
}

impl Solver for GpuIisph {
    fn step(&mut self, dt_limit: f64) -> Result<StepStats> {
        crate::solver::check_dt_limit(dt_limit)?;
        let (mut dt, clamped) = self.choose_dt(dt_limit);
        let dt_min = self.time_settings.dt_min as f32;
        let spacing = self.params.spacing();
        let mut retries = 0;
        let mut trips = 0;
        let info = loop {
            let (info, t) = self.solve(dt, retries > 0)?;
            trips += t;
            let moved = info.f(INFO_NEW_SPEED) * dt;
            let ok = moved.is_finite() && moved <= spacing;
            if ok || dt <= dt_min || retries >= MAX_RETRIES {
                break info;
            }
            retries += 1;
            dt = (dt * 0.5).max(dt_min);
        };
        let bad = info.words[INFO_BAD];
        if bad != u32::MAX {
            let quantity = ["position", "velocity", "pressure", "density"][(bad & 3) as usize];
            return Err(Error::Numerical {
                step: self.steps + 1,
                time: self.time,
                message: format!(
                    "particle {} got a non-finite {quantity} (Δt = {dt:.3e} s); the last good state is kept",
                    bad >> 2
                ),
            });
        }
        // Commit: confine, sort and prepare the next step.
        self.write_step(StepUniform {
            dt,
            ..Default::default()
        });
        self.reset_info();
        self.set_gradient_scale(self.next_gradient_scale);
        let mut enc = self.encoder("wgsph.commit");
        {
            let mut pass = self.begin_pass(&mut enc, "wgsph.integrate.confine", "confine");
            self.particles(&mut pass, &self.pipelines.integrate.confine);
        }
        self.encode_prepare(&mut enc);
        let after = self.submit_and_read_info(enc)?;
        self.info = after;
        self.next_gradient_scale = self.scale_after_commit();
        let iterations = info.words[INFO_ITERATIONS];
        self.last_iterations = iterations;
        self.time = crate::solver::advance_time(self.time, dt, dt_limit);
        self.steps += 1;
        self.dt_prev = dt;
        Ok(StepStats {
            dt: dt as f64,
            iterations,
            density_error_mean: info.f(INFO_ERR_MEAN) as f64,
            density_error_max: info.f(INFO_ERR_MAX) as f64,
            max_speed: after.f(INFO_SPEED) as f64,
            escaped: after.words[INFO_ESCAPED],
            retries,
            hit_iteration_cap: !self.params.is_wcsph() && info.words[INFO_CONVERGED] == 0,
            clamped_at_dt_min: clamped,
            round_trips: trips + 1,
            compression_mean: after.f(INFO_COMPRESSION_MEAN) as f64,
            compression_max: after.f(INFO_COMPRESSION_MAX) as f64,
            wall_contacts: info.words[INFO_CONTACTS],
            wall_overshoot: info.f(INFO_OVERSHOOT) as f64,
        })
    }

    fn snapshot(&self) -> Result<Snapshot> {
        let n = self.n as usize;
        {
            let n64 = n as u64;
            let ids: Vec<u32> = self.read(&self.bufs.id, WORD * n64)?;
            let x: Vec<[f32; 4]> = self.read(&self.bufs.x, VEC4 * n64)?;
            let v: Vec<[f32; 4]> = self.read(&self.bufs.v, VEC4 * n64)?;
            let rho: Vec<[f32; 2]> = self.read(&self.bufs.rho, VEC2 * n64)?;
            let p: Vec<f32> = self.read(&self.bufs.p, WORD * n64)?;
            let mut s = Snapshot {
                positions: vec![Vec3::ZERO; n],
                velocities: vec![Vec3::ZERO; n],
                densities: vec![0.0; n],
                pressures: vec![0.0; n],
            };
            for k in 0..n {
                let i = ids[k] as usize;
                s.positions[i] = Vec3::new(x[k][0], x[k][1], x[k][2]);
                s.velocities[i] = Vec3::new(v[k][0], v[k][1], v[k][2]);
                s.densities[i] = rho[k][0];
                s.pressures[i] = p[k];
            }
            Ok(s)
        }
    }

    fn state(&self) -> Result<SolverState> {
        let s = self.snapshot()?;
        Ok(SolverState {
            time: self.time,
            steps: self.steps,
            dt_prev: self.dt_prev,
            positions: s.positions,
            velocities: s.velocities,
            pressures: s.pressures,
            gradient_scale: self.gradient_scale,
        })
    }

    fn restore(&mut self, state: &SolverState) -> Result<()> {
        let n = self.n as usize;
        if state.positions.len() != n {
            return Err(Error::Unsupported(format!(
                "the saved state has {} particles, the scene {n}",
                state.positions.len()
            )));
        }
        let vec4s =
            |v: &[Vec3]| -> Vec<[f32; 4]> { v.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect() };
        let q = &self.ctx.queue;
        q.write_buffer(
            &self.bufs.x_new,
            0,
            bytemuck::cast_slice(&vec4s(&state.positions)),
        );
        q.write_buffer(
            &self.bufs.v_new,
            0,
            bytemuck::cast_slice(&vec4s(&state.velocities)),
        );
        q.write_buffer(&self.bufs.p_tmp, 0, bytemuck::cast_slice(&state.pressures));
        let ids: Vec<u32> = (0..n as u32).collect();
        q.write_buffer(&self.bufs.id_tmp, 0, bytemuck::cast_slice(&ids));
        self.time = state.time;
        self.steps = state.steps;
        self.dt_prev = state.dt_prev;
        self.write_step(StepUniform {
            dt: self.dt_prev,
            ..Default::default()
        });
        self.reset_info();
        self.set_gradient_scale(state.gradient_scale);
        let mut enc = self.encoder("wgsph.restore");
        self.encode_prepare(&mut enc);
        self.info = self.submit_and_read_info(enc)?;
        self.next_gradient_scale = self.scale_after_commit();
        Ok(())
    }

    fn time(&self) -> f64 {
        self.time
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn fluid_count(&self) -> usize {
        self.n as usize
    }
    fn boundary_count(&self) -> usize {
        self.nb as usize
    }
    fn backend(&self) -> &'static str {
        "gpu"
    }
    fn enable_profiling(&mut self) -> bool {
        GpuIisph::enable_profiling(self)
    }

    fn stage_seconds(&self) -> Vec<(&'static str, f64)> {
        self.profiler
            .as_ref()
            .map_or_else(Vec::new, |p| p.totals.borrow().clone())
    }

    fn round_trip_seconds(&self, trips: u32) -> Option<f64> {
        GpuIisph::round_trip_seconds(self, trips).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::check_fits;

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
