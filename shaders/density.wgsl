// Density ρ_i = m (W(0) + Σ_j W_ij) + Ψ Σ_b W_ib; the boundary samples' constant sums for the
// pressure extrapolation; the viscosity operator's Gershgorin bound; the state's sums (its
// compression, the interior's gradient moment, the mean pressure).
// Loops visit the 3 × 3 × 3 cells z outermost, one x-span per (y, z), slots in sorted order:
// the order of the CPU's neighbour lists, so sums are added in the same order.

// Also, for an interior particle (ρ ≥ INTERIOR_DENSITY ρ0), its gradient moment
// tr(−Σ_j V_j x_ji ⊗ ∇W_ij)/3 with V = m/ρ0 over fluid and wall neighbours (the twin of
// `CpuIisph::gradient_moment`), kept in rho.y until `viscosity_rate` overwrites it; the interior
// particles are counted in `info`.
@compute @workgroup_size(WG)
fn density(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    let kn = kernel_of(params);
    let h2 = kn.h * kn.h;
    let xi = x[i].xyz;
    let blk = block_around(params, cell_coords(params, xi));
    var fluid = 0.0;
    var boundary = 0.0;
    var moment = 0.0;
    for (var z = blk.lo.z; z <= blk.hi.z; z++) {
        for (var y = blk.lo.y; y <= blk.hi.y; y++) {
            let a = scan[cell_linear(params, vec3<u32>(blk.lo.x, y, z))];
            let b = scan[cell_linear(params, vec3<u32>(blk.hi.x, y, z)) + 1u];
            for (var k = a; k < b; k++) {
                let d = xi - x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 && k != i {
                    let r = sqrt(r2);
                    fluid += kernel_w(kn, r);
                    moment -= dot(d * kernel_grad_factor(kn, r), d);
                }
            }
        }
    }
    for (var z = blk.lo.z; z <= blk.hi.z; z++) {
        for (var y = blk.lo.y; y <= blk.hi.y; y++) {
            let a = b_start[cell_linear(params, vec3<u32>(blk.lo.x, y, z))];
            let b = b_start[cell_linear(params, vec3<u32>(blk.hi.x, y, z)) + 1u];
            for (var k = a; k < b; k++) {
                let d = xi - b_x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 {
                    let r = sqrt(r2);
                    boundary += kernel_w(kn, r);
                    moment -= dot(d * kernel_grad_factor(kn, r), d);
                }
            }
        }
    }
    let m = params.particle_mass;
    let rho_i = m * (kn.k + fluid) + params.boundary_psi * boundary;
    var own = 0.0;
    if rho_i >= INTERIOR_DENSITY * params.rest_density {
        own = m / params.rest_density * moment / 3.0;
        atomicAdd(&info[INFO_INTERIOR], 1u);
    }
    rho[i] = vec2<f32>(rho_i, own);
}

// Per boundary sample: Σ_f W_bf and Σ_f ρ_f g·(x_b − x_f) W_bf (constant within a step).
@compute @workgroup_size(WG)
fn boundary_weights(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                    @builtin(local_invocation_id) lid: vec3<u32>) {
    let s = invocation(wid, nwg, lid, WG);
    if s >= params.boundary_count { return; }
    let kn = kernel_of(params);
    let h2 = kn.h * kn.h;
    let xb = b_x[s].xyz;
    let g = params.gravity.xyz;
    let blk = block_around(params, cell_coords(params, xb));
    var weight = 0.0;
    var hydro = 0.0;
    for (var z = blk.lo.z; z <= blk.hi.z; z++) {
        for (var y = blk.lo.y; y <= blk.hi.y; y++) {
            let a = scan[cell_linear(params, vec3<u32>(blk.lo.x, y, z))];
            let b = scan[cell_linear(params, vec3<u32>(blk.hi.x, y, z)) + 1u];
            for (var k = a; k < b; k++) {
                let d = xb - x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 {
                    let w = kernel_w(kn, sqrt(r2));
                    weight += w;
                    hydro += rho[k].x * dot(g, d) * w;
                }
            }
        }
    }
    b_state[s] = vec4<f32>(weight, hydro, 0.0, 0.0);
}

// D_i = 10 Σ_j (m/ρ_j) |∇W_ij| r_ij / (r_ij² + 0.01 h²) + the wall term (1/s per unit ν).
@compute @workgroup_size(WG)
fn viscosity_rate(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                  @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    let kn = kernel_of(params);
    let h2 = kn.h * kn.h;
    let eps = 0.01 * kn.h * kn.h;
    let m = params.particle_mass;
    let xi = x[i].xyz;
    let blk = block_around(params, cell_coords(params, xi));
    var rate = 0.0;
    for (var z = blk.lo.z; z <= blk.hi.z; z++) {
        for (var y = blk.lo.y; y <= blk.hi.y; y++) {
            let a = scan[cell_linear(params, vec3<u32>(blk.lo.x, y, z))];
            let b = scan[cell_linear(params, vec3<u32>(blk.hi.x, y, z)) + 1u];
            for (var k = a; k < b; k++) {
                let d = xi - x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 && k != i {
                    let r = sqrt(r2);
                    let grad = d * kernel_grad_factor(kn, r);
                    rate += m / rho[k].x / (r2 + eps) * length(grad) * r;
                }
            }
        }
    }
    for (var z = blk.lo.z; z <= blk.hi.z; z++) {
        for (var y = blk.lo.y; y <= blk.hi.y; y++) {
            let a = b_start[cell_linear(params, vec3<u32>(blk.lo.x, y, z))];
            let b = b_start[cell_linear(params, vec3<u32>(blk.hi.x, y, z)) + 1u];
            for (var k = a; k < b; k++) {
                let d = xi - b_x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 {
                    let r = sqrt(r2);
                    let grad = d * kernel_grad_factor(kn, r);
                    rate += params.boundary_psi / params.rest_density / (r2 + eps) * length(grad) * r;
                }
            }
        }
    }
    let d_i = LAPLACIAN_FACTOR * rate;
    rho[i].y = d_i;
    atomicMax(&info[INFO_VISC_RATE], bitcast<u32>(d_i));
}

// Per workgroup: Σ max(ρ_i/ρ0 − 1, 0) and the largest, into `partials`.
@compute @workgroup_size(RED_WG)
fn compression(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, RED_WG);
    var e = 0.0;
    if i < params.fluid_count { e = max(rho[i].x / params.rest_density - 1.0, 0.0); }
    let total = reduce_workgroup(lid.x, e, e);
    store_partial(lid.x, group_index(wid, nwg), total);
}

// The mean and max compression of the state into `info`.
@compute @workgroup_size(RED_WG)
fn reduce_compression(@builtin(local_invocation_id) lid: vec3<u32>) {
    let total = fold_partials(lid.x);
    if lid.x == 0u {
        atomicStore(&info[INFO_COMPRESSION_MEAN], bitcast<u32>(total.x / f32(params.fluid_count)));
        atomicStore(&info[INFO_COMPRESSION_MAX], bitcast<u32>(total.y));
    }
}

// Per workgroup: Σ of the gradient moments `density` left in rho.y, into `partials`.
@compute @workgroup_size(RED_WG)
fn gradient_moment(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                   @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, RED_WG);
    var moment = 0.0;
    if i < params.fluid_count { moment = rho[i].y; }
    let total = reduce_workgroup(lid.x, moment, 0.0);
    store_partial(lid.x, group_index(wid, nwg), total);
}

// The moments' sum into `info`.
@compute @workgroup_size(RED_WG)
fn reduce_moment(@builtin(local_invocation_id) lid: vec3<u32>) {
    let total = fold_partials(lid.x);
    if lid.x == 0u {
        atomicStore(&info[INFO_MOMENT_SUM], bitcast<u32>(total.x));
    }
}

// Per workgroup: Σ p_i, into `partials` (the pressure time-step limit's mean).
@compute @workgroup_size(RED_WG)
fn pressure_sum(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, RED_WG);
    var pi = 0.0;
    if i < params.fluid_count { pi = p[i]; }
    let total = reduce_workgroup(lid.x, pi, pi);
    store_partial(lid.x, group_index(wid, nwg), total);
}

// The mean pressure into `info`.
@compute @workgroup_size(RED_WG)
fn reduce_pressure(@builtin(local_invocation_id) lid: vec3<u32>) {
    let total = fold_partials(lid.x);
    if lid.x == 0u {
        atomicStore(&info[INFO_PRESSURE_MEAN], bitcast<u32>(total.x / f32(params.fluid_count)));
    }
}
