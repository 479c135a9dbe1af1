// Density ρ_i = m (W(0) + Σ_j W_ij) + Ψ Σ_b W_ib and the interior's gradient moments (the twin
// of `cpu/density.rs`; `reduce.wgsl` sums the compression and the moments).
// Loops visit the 3 × 3 × 3 cells z outermost, one x-span per (y, z), slots in sorted order
// (`spans.wgsl`): the order of the CPU's neighbour lists, so sums are added in the same order.

// It also writes this step's fluid → fluid and fluid → wall lists (`lists.wgsl`) and lists the
// active wall samples, those within a fluid particle's support, for `boundary.wgsl`.
// Also, for an interior particle (ρ ≥ INTERIOR_DENSITY ρ0), its gradient moment
// tr(−Σ_j V_j x_ji ⊗ ∇W_ij)/3 with V = m/ρ0 over fluid and wall neighbours (the twin of
// `CpuIisph::gradient_moment`), into `grad_moment`; the interior particles are counted in `info`.
// Two walks find the neighbours: each invocation its own (`density_at`, here, with its entry
// point in `density_entry.wgsl`), or a subgroup's invocations together (`density_tiled.wgsl`).
// Both add the same terms in the same order, through the functions below.

// One particle's sums, in the walk's order, with its list lengths.
struct DensitySums {
    fluid: f32,
    boundary: f32,
    moment: f32,
    fluid_neighbours: u32,
    wall_neighbours: u32,
    // With HALVES, an odd entry of the fluid list waits here for the even one it shares a
    // word with (`list_fluid`, `store_density`).
    half: u32,
}

var<private> sums: DensitySums;

// W and the moment's term −(F(r) d)·d of a neighbour at d, r2 = |d|² (fluid or wall).
fn density_terms(kernel: Kernel, d: vec3<f32>, r2: f32) -> vec2<f32> {
    let r = sqrt(r2);
    return vec2<f32>(kernel_w(kernel, r), dot(d * kernel_grad_factor(kernel, r), d));
}

// Appends fluid neighbour k to particle i's list.
fn list_fluid(i: u32, k: u32) {
    sums.fluid_neighbours += 1u;
    if sums.fluid_neighbours > LIST_FF { return; }
    if !HALVES {
        list_ff[sums.fluid_neighbours * params.fluid_count + i] = k;
    } else if sums.fluid_neighbours % 2u == 1u {
        sums.half = k;
    } else {
        list_ff[sums.fluid_neighbours / 2u * params.fluid_count + i] = sums.half | (k << 16u);
    }
}

// Appends wall neighbour k to particle i's list. The first particle to reach a sample makes it
// active (in no particular order: each sample's results are its own, so the order changes
// nothing).
fn list_wall(i: u32, k: u32) {
    sums.wall_neighbours += 1u;
    if sums.wall_neighbours <= LIST_FW { list_fw[sums.wall_neighbours * params.fluid_count + i] = k; }
    if atomicExchange(&b_active[k], 1u) == 0u {
        active_samples[atomicAdd(&active_count[0], 1u)] = k;
    }
}

// Fluid neighbour k of particle i at d = x_i − x_k, r2 = |d|² < h².
fn fluid_hit(i: u32, d: vec3<f32>, r2: f32, k: u32) {
    let terms = density_terms(kernel_of(params), d, r2);
    sums.fluid += terms.x;
    sums.moment -= terms.y;
    list_fluid(i, k);
}

// Wall neighbour k of particle i at d = x_i − x_k, r2 = |d|² < h².
fn wall_hit(i: u32, d: vec3<f32>, r2: f32, k: u32) {
    let terms = density_terms(kernel_of(params), d, r2);
    sums.boundary += terms.x;
    sums.moment -= terms.y;
    list_wall(i, k);
}

// ρ_i, the list counts and the moment of particle i from its sums; 1 when it is interior.
// A particle whose list overflowed is counted in the workgroup's fold 1 (`INFO_LIST_OVERFLOWS`).
fn store_density(i: u32) -> u32 {
    if HALVES && sums.fluid_neighbours % 2u == 1u && sums.fluid_neighbours <= LIST_FF {
        list_ff[(sums.fluid_neighbours + 1u) / 2u * params.fluid_count + i] = sums.half;
    }
    list_ff[i] = select(LIST_OVERFLOW, sums.fluid_neighbours, sums.fluid_neighbours <= LIST_FF);
    list_fw[i] = select(LIST_OVERFLOW, sums.wall_neighbours, sums.wall_neighbours <= LIST_FW);
    if sums.fluid_neighbours > LIST_FF || sums.wall_neighbours > LIST_FW { fold_add(1u, 1u); }
    let kernel = kernel_of(params);
    let m = params.particle_mass;
    let rho_i = m * (kernel.k + sums.fluid) + params.boundary_psi * sums.boundary;
    var own = 0.0;
    var interior = 0u;
    if rho_i >= INTERIOR_DENSITY * params.rest_density {
        own = m / params.rest_density * sums.moment / 3.0;
        interior = 1u;
    }
    rho[i] = rho_i;
    grad_moment[i] = own;
    return interior;
}

// ρ_i, the lists and the moment of particle i from its own walk; 1 when it is interior.
fn density_at(i: u32) -> u32 {
    let h2 = params.support_radius * params.support_radius;
    let xi = x[i].xyz;
    let block = block_near(params, xi);
    sums = DensitySums();
    for (var row = 0u; row < block_rows(block); row++) {
        let span = fluid_span(block, row);
        for (var k = span.x; k < span.y; k++) {
            let d = xi - x[k].xyz;
            let r2 = dot(d, d);
            if r2 < h2 && k != i { fluid_hit(i, d, r2, k); }
        }
    }
    for (var row = 0u; row < block_rows(block); row++) {
        let span = wall_span(block, row);
        for (var k = span.x; k < span.y; k++) {
            let d = xi - b_x[k].xyz;
            let r2 = dot(d, d);
            if r2 < h2 { wall_hit(i, d, r2, k); }
        }
    }
    return store_density(i);
}
