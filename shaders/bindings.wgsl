// The one bind group every pipeline shares (see `src/gpu/iisph.rs` for the layout).
// Fluid arrays are in the grid's (cell, id) order unless named otherwise.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> step_u: StepUniform;
// Current state, sorted.
@group(0) @binding(2) var<storage, read_write> x: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> v: array<vec4<f32>>;
// Integration output in the previous order; the sort reads it.
@group(0) @binding(4) var<storage, read_write> x_new: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> v_new: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> p: array<f32>;
@group(0) @binding(7) var<storage, read_write> p_tmp: array<f32>;
@group(0) @binding(8) var<storage, read_write> id: array<u32>;
@group(0) @binding(9) var<storage, read_write> id_tmp: array<u32>;
// (ρ, viscosity rate D_i).
@group(0) @binding(10) var<storage, read_write> rho: array<vec2<f32>>;
@group(0) @binding(11) var<storage, read_write> v_star: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read_write> v_tmp: array<vec4<f32>>;
// G_i + B_i.
@group(0) @binding(13) var<storage, read_write> grad_sum: array<vec4<f32>>;
// (s_i, a_ii).
@group(0) @binding(14) var<storage, read_write> sa: array<vec2<f32>>;
@group(0) @binding(15) var<storage, read_write> a_p: array<vec4<f32>>;
// Per-workgroup (sum, max) of the density error.
@group(0) @binding(16) var<storage, read_write> partials: array<vec2<f32>>;
@group(0) @binding(17) var<storage, read_write> cell_count: array<atomic<u32>>;
// Region 0: cell_start (cells + 1 entries); then the scan's block sums, level by level.
@group(0) @binding(18) var<storage, read_write> scan: array<u32>;
// Sorted slot → index in the previous order.
@group(0) @binding(19) var<storage, read_write> order: array<u32>;
// Boundary samples sorted in their own grid (static), its cell starts, and per sample
// (Σ_f W_bf, Σ_f ρ_f g·(x_b − x_f) W_bf, p_b, unused).
@group(0) @binding(20) var<storage, read_write> b_x: array<vec4<f32>>;
@group(0) @binding(21) var<storage, read_write> b_start: array<u32>;
@group(0) @binding(22) var<storage, read_write> b_state: array<vec4<f32>>;
@group(0) @binding(23) var<storage, read_write> info: array<atomic<u32>>;

@group(1) @binding(0) var<uniform> level: ScanLevel;

// Whether the pressure solve of this step is still iterating.
fn solving() -> bool {
    return atomicLoad(&info[INFO_CONVERGED]) == 0u;
}

// The passes after the loop (final p_b, final a^p, integration) run in the batch that ends the
// solve: when it converged, or when the host marks the batch as the last.
fn finishing() -> bool {
    return atomicLoad(&info[INFO_CONVERGED]) != 0u || step_u.finish != 0u;
}
