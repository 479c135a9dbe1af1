//! The device data of one scene, kept apart from the kernels (`shaders::Kernels`): every
//! buffer, named as the WGSL binds it, the scan's levels, the per-submission uniform, and the
//! check that the scene fits the adapter's bindings.

use wgpu::util::DeviceExt;

use super::context::GpuContext;
use super::iisph::RED_WG;
use super::readback::INFO_WORDS;
pub(super) use super::rows::vec4s;
use super::rows::{obstacle_boxes, probe_point_rows, sdf_words};
use crate::error::{Error, Result};
use crate::grid::{permute, Grid};
use crate::params::Params;
use crate::sampling::Sampled;

/// The per-submission uniform (twin of `StepUniform` in `common.wgsl`, laid out by `encase`).
#[derive(Clone, Copy, Debug, Default, PartialEq, encase::ShaderType)]
pub struct StepUniform {
    pub dt: f32,
    pub sub_dt: f32,
    pub tiny: f32,
    pub finish: u32,
    /// 1/Δt as the host rounds it (the wall contact multiplies by it on both paths).
    pub inv_dt: f32,
    /// η of this solve (`StepRules::solve_bounds`: tighter for the first).
    pub eta: f32,
    /// The fewest iterations of this solve (`StepRules::solve_bounds`: more for deep fluid).
    pub min_iterations: u32,
    /// The share of a compression and of an interior expansion this step's source asks the
    /// pressure to remove (`StepRules::density_rates`).
    pub compression_rate: f32,
    pub expansion_rate: f32,
    /// 1 in a step's commit: its sort drops the fluid that entered a sink or left through an
    /// open face (`shaders/helpers/flows.wgsl`).
    pub exchange: u32,
}

/// The byte offset of `fluid_count` in the params uniform, found from the bytes `encase` lays
/// out (so it follows the struct).
pub(super) fn fluid_count_offset(params: &Params) -> u64 {
    let (mut a, mut b) = (*params, *params);
    a.fluid_count = 0;
    b.fluid_count = u32::MAX;
    let (a, b) = (uniform_bytes(&a), uniform_bytes(&b));
    let at = (0..a.len())
        .find(|&k| a[k] != b[k])
        .expect("fluid_count is in the uniform");
    (at - at % 4) as u64
}

/// One level of the multi-level scan (twin of `ScanLevel` in `common.wgsl`, laid out by
/// `encase`).
#[derive(Clone, Copy, Debug, Default, PartialEq, encase::ShaderType)]
pub struct ScanLevel {
    pub count: u32,
    pub offset: u32,
    pub sums: u32,
}

/// The bytes of a uniform struct as WGSL lays it out (`encase`: members at their WGSL
/// offsets), zero-padded to a multiple of 16 bytes. The padding matters: drivers may load a
/// uniform in 16-byte rows, and with robust buffer access a row that runs past the buffer's end
/// reads as zeros, whole (lavapipe read a 24-byte `StepUniform`'s `inv_dt` and `eta` as 0).
pub fn uniform_bytes<T: encase::ShaderType + encase::internal::WriteInto>(value: &T) -> Vec<u8> {
    let mut buffer = encase::UniformBuffer::new(Vec::new());
    buffer
        .write(value)
        .expect("a uniform struct fits a growable buffer");
    let mut bytes = buffer.into_inner();
    bytes.resize(bytes.len().next_multiple_of(16), 0);
    bytes
}

/// Declares `Buffers`, one `wgpu::Buffer` field per name, and `total_bytes` over all of them,
/// so no buffer goes uncounted.
macro_rules! buffers {
    ($($field:ident),+ $(,)?) => {
        /// The device buffers, each named as the WGSL binds it (`wgsl_type` gives its type
        /// there). Fluid arrays are in the grid's (cell, id) order unless named otherwise.
        pub(crate) struct Buffers {
            $(pub(super) $field: wgpu::Buffer,)+
        }

        impl Buffers {
            /// Bytes allocated on the device for the scene.
            pub(super) fn total_bytes(&self) -> u64 {
                [$(&self.$field),+].iter().map(|b| b.size()).sum()
            }
        }
    };
}

buffers!(
    params,
    step_u,
    x,
    v,
    x_new,
    v_new,
    p,
    p_tmp,
    p_start,
    id,
    id_tmp,
    rho,
    grad_moment,
    v_star,
    v_tmp,
    grad_sum,
    ppe_rows,
    a_p,
    x_pi,
    partials,
    cell_count,
    scan,
    order,
    b_x,
    b_start,
    b_v,
    poses,
    b_owner,
    body_centres,
    body_parts,
    body_drag,
    body_sums,
    obstacles,
    sdf,
    b_sums,
    b_x_pressure,
    list_ff,
    list_fw,
    list_wf,
    b_active,
    active_samples,
    active_count,
    active_args,
    info,
    levels,
    info_readback,
    probe_points,
    point_sums,
    probe_readback,
    flows,
    counts,
);

/// The WGSL type of each bound buffer, by its name in `Buffers` and in the shaders.
pub(crate) fn wgsl_type(name: &str) -> Option<&'static str> {
    Some(match name {
        "params" => "Params",
        "step_u" => "StepUniform",
        // The current state, sorted.
        "x" | "v" => "array<vec4<f32>>",
        "p" => "array<f32>",
        "id" => "array<u32>",
        // The integration's output in the previous order, which the sort reads.
        "x_new" | "v_new" => "array<vec4<f32>>",
        "p_tmp" => "array<f32>",
        "id_tmp" => "array<u32>",
        "rho" => "array<f32>",
        // An interior particle's gradient moment (0 for the others), for the gradient scale.
        "grad_moment" => "array<f32>",
        // v* and the other half of the viscosity substeps' ping-pong.
        "v_star" | "v_tmp" => "array<vec4<f32>>",
        // G_i + B_i.
        "grad_sum" => "array<vec4<f32>>",
        // (s_i, a_ii).
        "ppe_rows" => "array<PpeRow>",
        "a_p" => "array<vec4<f32>>",
        // (x_i, p_i/ρ_i²) during a solve, written wherever p is: what a^p reads of a fluid
        // neighbour in one load. Between solves, particle shifting's δ_i.
        "x_pi" => "array<vec4<f32>>",
        // Per-workgroup (sum, max) of a reduction (two per workgroup for the state's sums).
        "partials" => "array<vec2<f32>>",
        "cell_count" => "array<atomic<u32>>",
        // Region 0: cell_start (cells + 1 entries); then the scan's block sums, level by level.
        "scan" => "array<u32>",
        // Sorted slot → index in the previous order.
        "order" => "array<u32>",
        // Boundary samples sorted in their own grid (static) and its cell starts; per sample
        // (Σ_f W_bf, Σ_f ρ_f g·(x_b − x_f) W_bf), constant within a step, and (x_b, p_b): what
        // a^p reads of a wall neighbour in one load.
        "b_x" => "array<vec4<f32>>",
        // The samples' velocities in b_x's order where something moves (one zero row where
        // nothing does), and the pose of the domain, each box and each mesh field
        // (`gpu/motion.rs`, `poses.wgsl`).
        "b_v" | "poses" => "array<vec4<f32>>",
        // Per sample its floating body (in b_x's order), per body its centre of mass, and per
        // fluid particle and body two rows of the pull on it (`bodies.wgsl`); one row each
        // where nothing floats.
        "b_owner" => "array<u32>",
        "body_centres" | "body_parts" | "body_drag" | "body_sums" => "array<vec4<f32>>",
        "obstacles" => "array<vec4<f32>>",
        // The mesh obstacles' distance fields, a header and the values (`obstacles.wgsl`).
        "sdf" => "array<u32>",
        "b_start" => "array<u32>",
        "b_sums" => "array<vec2<f32>>",
        "b_x_pressure" => "array<vec4<f32>>",
        "info" => "array<atomic<u32>>",
        // This step's neighbour lists: fluid → fluid, fluid → wall, wall → fluid (row 0 the
        // count, rows 1.. the indices, strided by the item count; see `lists.wgsl`).
        "list_ff" | "list_fw" | "list_wf" => "array<u32>",
        // Per sample: whether a fluid particle is within the support this step (`density`
        // marks them); the active samples compacted, their count, and the indirect dispatch's
        // workgroups (x, y, z) over them.
        "b_active" | "active_count" => "array<atomic<u32>>",
        "active_args" => "array<u32>",
        "active_samples" => "array<u32>",
        // The probe points as (at, normal) vec4 pairs (one dummy point when there are none),
        // and the sums at each (`probes.wgsl`).
        "probe_points" | "point_sums" => "array<vec4<f32>>",
        // The emitters, sinks and open faces (`Flows::device_rows`, `flows.wgsl`).
        "flows" => "array<vec4<f32>>",
        // The count the sort of a step's commit starts from (copied into `params`).
        "counts" => "array<u32>",
        _ => return None,
    })
}

/// Capacities of the neighbour lists (twins of `LIST_FF`, `LIST_FW`, `LIST_WF` in
/// `common.wgsl`; `tests/shaders.rs` checks them).
pub const LIST_FF: u32 = 48;
pub const LIST_FW: u32 = 32;
pub const LIST_WF: u32 = 20;

/// Bytes of one f32 vec4 / vec2 / scalar.
pub(super) const VEC4: u64 = 16;
pub(super) const VEC2: u64 = 8;
pub(super) const WORD: u64 = 4;

/// The buffers and the scan's levels of one scene (each family's bind group over them is
/// made by its kernels, `shaders::Kernels::bind_groups`).
pub(super) struct GpuData {
    pub(super) bufs: Buffers,
    pub(super) level_stride: u32,
    pub(super) levels: Vec<ScanLevel>,
}

impl GpuData {
    /// Uploads a sampled scene (the caller has checked that it fits), with room for
    /// `capacity` fluid particles (at least the scene's; more where emitters add).
    /// `list_capacity`: the entries of the fluid → fluid, fluid → wall and wall → fluid lists;
    /// `halves`: whether the lists of fluid indices (fluid → fluid, wall → fluid) hold two
    /// entries a word (`HALVES`). Each list has a row for its count and rows for its entries.
    pub(super) fn new(
        ctx: &GpuContext,
        params: &Params,
        sampled: &Sampled,
        capacity: u32,
        list_capacity: [u32; 3],
        halves: bool,
    ) -> GpuData {
        let per_row = if halves { 2 } else { 1 };
        let [ff, fw, wf] = list_capacity;
        let [cap_ff, cap_fw, cap_wf] =
            [ff.div_ceil(per_row), fw, wf.div_ceil(per_row)].map(|rows| (1 + rows) as u64);
        let n = sampled.fluid_positions.len() as u32;
        debug_assert!(capacity >= n);
        let nb = sampled.boundary_positions.len() as u32;
        let cells = params.grid_dims[3];
        let params = *params;
        let device = &ctx.device;
        let floats = sampled.floating.iter().filter(|b| b.is_some()).count() as u64;
        let moving = floats > 0
            || sampled.motions.iter().any(Option::is_some)
            || sampled.domain_motion.is_some();
        let slots = super::motion::pose_slots(sampled);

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
        // One level per `level_stride` bytes, for the dynamic offset of each scan pass.
        let mut level_buffer =
            encase::DynamicUniformBuffer::new_with_alignment(Vec::new(), level_stride as u64);
        for (k, l) in levels.iter().enumerate() {
            let at = level_buffer
                .write(l)
                .expect("a uniform struct fits a growable buffer");
            assert_eq!(at, k as u64 * level_stride as u64);
        }
        let mut level_bytes = level_buffer.into_inner();
        // The last level's row is read whole too (see `uniform_bytes`).
        level_bytes.resize(levels.len() * level_stride as usize, 0);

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
        // The fluid's first values, in buffers with room for the capacity.
        let init_fluid = |label: &str, contents: &[u8], each: u64| {
            let mut bytes = contents.to_vec();
            bytes.resize((each * capacity as u64).max(16) as usize, 0);
            init(label, &bytes)
        };
        let n64 = capacity as u64;
        let ids: Vec<u32> = (0..n).collect();
        let viscous = params.is_viscous();
        let bufs = Buffers {
            params: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("wgsph.params"),
                contents: &uniform_bytes(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            }),
            step_u: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("wgsph.step"),
                size: uniform_bytes(&StepUniform::default()).len() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            x: empty("wgsph.x", VEC4 * n64),
            v: empty("wgsph.v", VEC4 * n64),
            x_new: init_fluid(
                "wgsph.x_new",
                bytemuck::cast_slice(&vec4s(&sampled.fluid_positions)),
                VEC4,
            ),
            v_new: init_fluid(
                "wgsph.v_new",
                bytemuck::cast_slice(&vec4s(&sampled.fluid_velocities)),
                VEC4,
            ),
            p: empty("wgsph.p", WORD * n64),
            // The sort gathers the first pressures from here: the hydrostatic guess.
            p_tmp: init_fluid(
                "wgsph.p_tmp",
                bytemuck::cast_slice(&sampled.fluid_pressures),
                WORD,
            ),
            p_start: empty("wgsph.p_start", WORD * n64),
            id: empty("wgsph.id", WORD * n64),
            id_tmp: init_fluid("wgsph.id_tmp", bytemuck::cast_slice(&ids), WORD),
            rho: empty("wgsph.rho", WORD * n64),
            grad_moment: empty("wgsph.grad_moment", WORD * n64),
            v_star: empty("wgsph.v_star", VEC4 * n64),
            v_tmp: empty("wgsph.v_tmp", if viscous { VEC4 * n64 } else { 16 }),
            grad_sum: empty("wgsph.grad_sum", VEC4 * n64),
            ppe_rows: empty("wgsph.ppe_rows", VEC2 * n64),
            a_p: empty("wgsph.a_p", VEC4 * n64),
            x_pi: empty("wgsph.x_pi", VEC4 * n64),
            // Two per workgroup (the four-channel state sums).
            partials: empty(
                "wgsph.partials",
                2 * VEC2 * capacity.div_ceil(RED_WG) as u64,
            ),
            cell_count: empty("wgsph.cell_count", WORD * cells as u64),
            scan: empty("wgsph.scan", WORD * scan_len),
            order: empty("wgsph.order", WORD * n64),
            b_x: init("wgsph.b_x", bytemuck::cast_slice(&vec4s(&xb))),
            b_start: init("wgsph.b_start", bytemuck::cast_slice(&bgrid.cell_start)),
            // Two rows at least where something moves: one row means still walls.
            b_v: empty(
                "wgsph.b_v",
                if moving {
                    VEC4 * nb.max(2) as u64
                } else {
                    VEC4
                },
            ),
            b_owner: empty(
                "wgsph.b_owner",
                if floats > 0 { WORD * nb as u64 } else { WORD },
            ),
            body_centres: empty("wgsph.body_centres", VEC4 * floats.max(1) as u64),
            body_parts: empty("wgsph.body_parts", 2 * VEC4 * (floats * n64).max(1)),
            body_drag: empty("wgsph.body_drag", 2 * VEC4 * (floats * n64).max(1)),
            // Four totals per body, then four partials per body and workgroup of the fluid.
            body_sums: empty(
                "wgsph.body_sums",
                4 * VEC4 * (floats * (1 + capacity.div_ceil(RED_WG) as u64)).max(1),
            ),
            poses: init(
                "wgsph.poses",
                bytemuck::cast_slice(&super::motion::pose_rows(&vec![None; slots])),
            ),
            obstacles: init(
                "wgsph.obstacles",
                bytemuck::cast_slice(&obstacle_boxes(sampled)),
            ),
            sdf: init("wgsph.sdf", bytemuck::cast_slice(&sdf_words(sampled))),
            b_sums: empty("wgsph.b_sums", VEC2 * nb as u64),
            b_x_pressure: empty("wgsph.b_x_pressure", VEC4 * nb as u64),
            list_ff: empty("wgsph.list_ff", WORD * cap_ff * n64),
            list_fw: empty("wgsph.list_fw", WORD * cap_fw * n64),
            list_wf: empty("wgsph.list_wf", WORD * cap_wf * nb as u64),
            b_active: empty("wgsph.b_active", WORD * nb as u64),
            active_samples: empty("wgsph.active_samples", WORD * nb as u64),
            active_count: empty("wgsph.active_count", WORD),
            active_args: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("wgsph.active_args"),
                size: 4 * WORD,
                usage: storage | wgpu::BufferUsages::INDIRECT,
                mapped_at_creation: false,
            }),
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
            probe_points: init(
                "wgsph.probe_points",
                bytemuck::cast_slice(&probe_point_rows(sampled)),
            ),
            point_sums: empty(
                "wgsph.point_sums",
                VEC4 * probe_point_rows(sampled).len() as u64,
            ),
            probe_readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("wgsph.probe_readback"),
                size: VEC4 * probe_point_rows(sampled).len() as u64,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            flows: init(
                "wgsph.flows",
                bytemuck::cast_slice(&sampled.flows.device_rows()),
            ),
            counts: empty("wgsph.counts", WORD),
        };

        GpuData {
            bufs,
            level_stride,
            levels,
        }
    }
}

/// Refuses a scene whose largest buffer exceeds what the adapter binds (`max` bytes), with
/// the numbers.
pub(super) fn check_fits(max: u64, adapter: &str, n: u64, nb: u64, cells: u64) -> Result<()> {
    let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
    // The largest buffer per item that cannot shrink (the neighbour lists shrink to fit, see
    // `GpuIisph::with_options`): a position, two scan words per cell.
    let (per_fluid, per_sample, per_cell) = (VEC4, VEC4, 2 * WORD);
    let need = [
        ("fluid particles", n, n * per_fluid, per_fluid),
        ("boundary samples", nb, nb * per_sample, per_sample),
        ("grid cells", cells, (cells + 1) * per_cell, per_cell),
    ];
    for (what, count, bytes, each) in need {
        if bytes > max {
            let fit = max / each;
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
