// Shared by every family: the uniform structs (twins of Rust's `Params`, `StepUniform` and
// `ScanLevel`), the kernels, cell maths and dispatch indexing. No bindings here.

struct Params {
    gravity: vec4<f32>,
    grid_origin: vec4<f32>,   // w = cell size
    grid_dims: vec4<u32>,     // w = total cells
    domain_min: vec4<f32>,
    domain_max: vec4<f32>,
    wall_min: vec4<f32>,      // the wall planes: the domain's, open faces moved far out
    wall_max: vec4<f32>,
    particle_radius: f32,
    support_radius: f32,
    particle_mass: f32,
    rest_density: f32,
    viscosity: f32,
    omega: f32,
    warm_start: f32,
    gradient_correction: f32,
    error_measure: u32,       // 0 compression, 1 signed
    fluid_count: u32,
    boundary_count: u32,
    inv_cell_size: f32,
    kernel_k: f32,
    kernel_l: f32,
    method: u32,              // 0 IISPH, 1 WCSPH
    equation: u32,            // WCSPH: 0 Tait, 1 linear
    stiffness: f32,
    sound_speed: f32,
    boundary_psi: f32,        // Ψ_b of the wall samples (kg)
    kernel_shape: u32,        // 0 cubic spline, 1 Wendland C2 (the passes read KERNEL_SHAPE)
    shifting: f32,            // particle shifting's coefficient A (0: none)
    shift_min_density: f32,   // fraction of ρ0 below which a particle is not shifted
    interior_lo: f32,         // the interior factor's band in c = |G + B| h / ρ0
    interior_hi: f32,
    laplacian_factor: f32,    // the viscosity's pair-sum factor, exact on the lattice
    expand_at_walls: u32,     // 1: expansion recompressed next to walls too (the BCC crystal)
    eddy_length2: f32,        // (C_s d)² of the Smagorinsky eddy viscosity (0: off)
}

// What changes from step to step (written by the host before a submission).
struct StepUniform {
    dt: f32,
    // Δt of one explicit viscosity substep.
    sub_dt: f32,
    // |a_ii| below which a particle counts as isolated.
    tiny: f32,
    // 1 when this is the last Jacobi batch the host will issue: the final passes run even
    // without convergence.
    finish: u32,
    // 1/Δt as the host rounds it (the wall contact).
    inv_dt: f32,
    // η of this solve (tighter for the first step, see `StepRules::solve_bounds`).
    eta: f32,
    // The fewest iterations of this solve (more for deep fluid, `solve_bounds`).
    min_iterations: u32,
    // The share of a compression and of an interior expansion this step's source removes
    // (`StepRules::density_rates`).
    compression_rate: f32,
    expansion_rate: f32,
    // 1 in the commit of a step: the sort drops what entered a sink or left through an open
    // face (`flows.wgsl`).
    exchange: u32,
}

// One particle's row of the pressure equation A p = s: its source s_i and diagonal a_ii.
struct PpeRow {
    s: f32,
    aii: f32,
}

// One level of the multi-level exclusive scan.
struct ScanLevel {
    count: u32,
    offset: u32,
    sums: u32,
}

// A particle is interior for the gradient moment at ρ ≥ this · ρ0 (`kernel::INTERIOR_DENSITY`).
const INTERIOR_DENSITY: f32 = 0.995;

// Reductions and the scan run in workgroups of this fixed size; particle passes use WG.
const RED_WG: u32 = 256u;
override WG: u32 = 64u;
// The subgroup size of a family that runs one subgroup per workgroup (`scan_lanes.wgsl`), where
// the device has one fixed size (`GpuContext::subgroup_size`).
override SUBGROUP: u32 = 8u;

// Neighbour lists (`lists.wgsl`): per particle or sample, a count in row 0 and up to this many
// indices in rows 1.. (row r of item i at r · items + i, so neighbouring threads read
// neighbouring words). A count of LIST_OVERFLOW marks an item with more neighbours than its
// list holds; its passes walk the cells instead (same terms, same order). The buffers are sized
// for these defaults; a pipeline may lower them (a test forces the walk that way).
override LIST_FF: u32 = 48u;        // fluid → fluid (26 on the lattice)
override LIST_FW: u32 = 32u;        // fluid → wall (19 in a lattice corner)
override LIST_WF: u32 = 20u;        // wall → fluid (9 at a lattice face)
const LIST_OVERFLOW: u32 = 0xffffffffu;
// Whether the lists of fluid indices (fluid → fluid, wall → fluid) hold two entries a word, 16
// bits each, low half first (`KernelOptions::list_halves`: the solver packs them when every
// fluid index fits, up to 65,536 particles). The count in row 0 stays a whole word.
override HALVES: bool = true;

struct Kernel {
    h: f32,
    k: f32,
    l: f32,
    wendland: bool,
}

// The kernel's shape as a pipeline constant (`Params::kernel_shape`, 0 cubic spline, 1 Wendland
// C2), so each pass compiles only its own kernel's branch.
override KERNEL_SHAPE: u32 = 1u;

// 1 inside the fluid, 0 at its free surface, from c = |G_i + B_i| h / ρ0 (the twin of
// `Params::interior_factor`).
fn interior_factor(p: Params, grad: vec3<f32>) -> f32 {
    let c = length(grad) * p.support_radius / p.rest_density;
    return clamp((p.interior_hi - c) / (p.interior_hi - p.interior_lo), 0.0, 1.0);
}

fn kernel_of(p: Params) -> Kernel {
    return Kernel(p.support_radius, p.kernel_k, p.kernel_l, KERNEL_SHAPE == 1u);
}

// W(r), support h: the cubic spline or Wendland C2 (the twin of `Kernel::w`).
fn kernel_w(kernel: Kernel, r: f32) -> f32 {
    let q = r / kernel.h;
    if kernel.wendland {
        if q > 1.0 { return 0.0; }
        let f = 1.0 - q;
        return kernel.k * f * f * f * f * (1.0 + 4.0 * q);
    }
    if q <= 0.5 {
        let q2 = q * q;
        return kernel.k * (6.0 * q2 * q - 6.0 * q2 + 1.0);
    } else if q <= 1.0 {
        let f = 1.0 - q;
        return kernel.k * 2.0 * f * f * f;
    }
    return 0.0;
}

// F(r) with ∇W(x) = F(r) x (the twin of `Kernel::grad_factor`).
fn kernel_grad_factor(kernel: Kernel, r: f32) -> f32 {
    let q = r / kernel.h;
    if r <= 1.0e-9 || q > 1.0 {
        return 0.0;
    }
    if kernel.wendland {
        let f = 1.0 - q;
        return -kernel.l * f * f * f / (kernel.h * kernel.h);
    }
    let per_x = kernel.l / (r * kernel.h);
    if q <= 0.5 {
        return per_x * q * (3.0 * q - 2.0);
    }
    let f = 1.0 - q;
    return -per_x * f * f;
}

// Cell of a position, clamped into the grid (the twin of `Grid::cell_coords`).
fn cell_coords(p: Params, x: vec3<f32>) -> vec3<u32> {
    let q = (x - p.grid_origin.xyz) * p.inv_cell_size;
    let top = vec3<f32>(p.grid_dims.xyz - vec3<u32>(1u));
    let c = vec3<u32>(min(q, top));
    // NaN and negative coordinates go to cell 0, as on the CPU.
    return select(vec3<u32>(0u), c, q > vec3<f32>(0.0));
}

fn cell_linear(p: Params, c: vec3<u32>) -> u32 {
    return c.x + p.grid_dims.x * (c.y + p.grid_dims.y * c.z);
}

// The 3 × 3 × 3 block of cells around the cell of a point, clamped into the grid: x from lo.x
// to hi.x is one contiguous span of sorted slots per (y, z). `row_cells` leaves out the cells
// of a row that lie beyond the support from the point.
struct Block {
    lo: vec3<u32>,
    hi: vec3<u32>,
    centre: vec3<f32>,
    // The reach test's slack (`REACH_SLACK`, `REACH_ROUNDING`).
    slack: f32,
}

fn block_near(p: Params, x: vec3<f32>) -> Block {
    let c = cell_coords(p, x);
    let lo = select(c - vec3<u32>(1u), vec3<u32>(0u), c == vec3<u32>(0u));
    let hi = min(c + vec3<u32>(1u), p.grid_dims.xyz - vec3<u32>(1u));
    let o = p.grid_origin.xyz;
    let far = max(abs(o), abs(o + vec3<f32>(p.grid_dims.xyz) * p.grid_origin.w));
    let slack = REACH_SLACK * p.support_radius + REACH_ROUNDING * max(far.x, max(far.y, far.z));
    return Block(lo, hi, x, slack);
}

// A cell is out of reach only when it lies farther than the support by more than this share of
// it plus REACH_ROUNDING of the grid's largest coordinate: far above the rounding of the cell
// bounds and of a particle's cell (about 6e-8 of the coordinate), so no candidate the distance
// test would take is ever left out, even in a grid far from the origin.
const REACH_SLACK: f32 = 1.0e-3;
const REACH_ROUNDING: f32 = 1.0e-6;

// The distance along one axis from v to cell c's extent [o + c s, o + (c + 1) s], less the
// slack; the grid's first and last cells reach to infinity outward (they hold what the grid
// clamps into them).
fn axis_gap(v: f32, c: u32, cells: u32, o: f32, s: f32, slack: f32) -> f32 {
    let lo = o + f32(c) * s;
    let hi = lo + s;
    var gap = 0.0;
    if c > 0u && v < lo { gap = lo - v; }
    if c + 1u < cells && v > hi { gap = v - hi; }
    return max(gap - slack, 0.0);
}

// How many rows of x-contiguous cells a block has: one per (y, z).
fn block_rows(block: Block) -> u32 {
    let size = block.hi - block.lo + vec3<u32>(1u);
    return size.y * size.z;
}

// The linear cells [first, last + 1) of a block's row, rows counted y fastest (z outermost, as
// the CPU's neighbour lists), without the cells beyond the support from the block's centre:
// an end cell of the row drops when its box is out of reach, and a whole row when its (y, z)
// is. About a quarter of the cells drop on average, and with them their candidates; the ones
// left are visited in the same order, so every sum is unchanged.
fn row_cells(p: Params, block: Block, row: u32) -> vec2<u32> {
    let ny = block.hi.y - block.lo.y + 1u;
    return row_cells_at(p, block, block.lo.y + row % ny, block.lo.z + row / ny);
}

// `row_cells` for the row of cells (y, z) of the block; empty ([0, 0)) when it is out of reach.
fn row_cells_at(p: Params, block: Block, y: u32, z: u32) -> vec2<u32> {
    let at = block.centre;
    let o = p.grid_origin.xyz;
    let s = p.grid_origin.w;
    let dims = p.grid_dims.xyz;
    let slack = block.slack;
    let h2 = p.support_radius * p.support_radius;
    let gy = axis_gap(at.y, y, dims.y, o.y, s, slack);
    let gz = axis_gap(at.z, z, dims.z, o.z, s, slack);
    let yz = gy * gy + gz * gz;
    if yz >= h2 { return vec2<u32>(0u); }
    // The centre's own column never drops (its gap is 0), so at most the two end cells do.
    var first = block.lo.x;
    var last = block.hi.x;
    let g_first = axis_gap(at.x, first, dims.x, o.x, s, slack);
    if first < last && g_first * g_first + yz >= h2 { first += 1u; }
    let g_last = axis_gap(at.x, last, dims.x, o.x, s, slack);
    if first < last && g_last * g_last + yz >= h2 { last -= 1u; }
    return vec2<u32>(cell_linear(p, vec3<u32>(first, y, z)),
                     cell_linear(p, vec3<u32>(last, y, z)) + 1u);
}

// Linear invocation index of a dispatch that may be split over x and y (more than 65,535
// workgroups).
fn invocation(wid: vec3<u32>, nwg: vec3<u32>, lid: vec3<u32>, size: u32) -> u32 {
    return (wid.x + wid.y * nwg.x) * size + lid.x;
}

fn group_index(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return wid.x + wid.y * nwg.x;
}

// WCSPH: p = max(0, EOS(ρ)) (the twin of `Params::eos`).
fn eos(p: Params, rho: f32) -> f32 {
    let ratio = rho / p.rest_density;
    var value = 0.0;
    if p.equation == 1u {
        value = p.stiffness * (ratio - 1.0);
    } else {
        let r2 = ratio * ratio;
        let r7 = r2 * r2 * r2 * ratio;
        value = p.stiffness * (r7 - 1.0);
    }
    return max(value, 0.0);
}
