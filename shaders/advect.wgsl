// Non-pressure forces and what the pressure solve needs: v* = v + Δt g (+ viscosity in
// explicit substeps), the source s_i and the diagonal a_ii.

// v* = v (the viscosity substeps and then gravity follow); also scales the previous pressure
// by the warm-start factor.
@compute @workgroup_size(WG)
fn predict_gravity(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                   @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    // Gravity is added after the viscosity, in `wall_contact` (as `CpuIisph::predict_velocity`).
    v_star[i] = vec4<f32>(v[i].xyz, 0.0);
    p[i] = p[i] * params.warm_start;
}

// One explicit substep of ν Σ_j 10 (m/ρ_j) (v_ij·x_ij)/(|x_ij|² + 0.01h²) ∇W_ij plus the
// no-slip wall term, from `from` to the returned velocity.
fn viscosity_substep(i: u32, vi: vec3<f32>, from_tmp: bool) -> vec3<f32> {
    let kn = kernel_of(params);
    let h2 = kn.h * kn.h;
    let eps = 0.01 * kn.h * kn.h;
    let m = params.particle_mass;
    let xi = x[i].xyz;
    let blk = block_around(params, cell_coords(params, xi));
    var acc = vec3<f32>(0.0);
    for (var z = blk.lo.z; z <= blk.hi.z; z++) {
        for (var y = blk.lo.y; y <= blk.hi.y; y++) {
            let a = scan[cell_linear(params, vec3<u32>(blk.lo.x, y, z))];
            let b = scan[cell_linear(params, vec3<u32>(blk.hi.x, y, z)) + 1u];
            for (var k = a; k < b; k++) {
                let d = xi - x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 && k != i {
                    let grad = d * kernel_grad_factor(kn, sqrt(r2));
                    var vk = v_star[k].xyz;
                    if from_tmp { vk = v_tmp[k].xyz; }
                    acc += m / rho[k].x / (r2 + eps) * dot(vi - vk, d) * grad;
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
                    let grad = d * kernel_grad_factor(kn, sqrt(r2));
                    acc += params.boundary_psi / params.rest_density / (r2 + eps) * dot(vi, d) * grad;
                }
            }
        }
    }
    return vi + step_u.sub_dt * LAPLACIAN_FACTOR * params.viscosity * acc;
}

// Substeps alternate v_star → v_tmp → v_star.
@compute @workgroup_size(WG)
fn viscosity_to_tmp(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                    @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    v_tmp[i] = vec4<f32>(viscosity_substep(i, v_star[i].xyz, false), 0.0);
}

@compute @workgroup_size(WG)
fn viscosity_to_star(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                     @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    v_star[i] = vec4<f32>(viscosity_substep(i, v_tmp[i].xyz, true), 0.0);
}

// Gravity, then no penetration before the solve (the twin of `CpuIisph::wall_contact`): a v*
// that would carry a particle past a wall plane within the step keeps only the normal speed
// that brings it onto the plane.
@compute @workgroup_size(WG)
fn wall_contact(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    let xi = x[i].xyz;
    let vmin = (params.domain_min.xyz - xi) * step_u.inv_dt;
    let vmax = (params.domain_max.xyz - xi) * step_u.inv_dt;
    let vs = v_star[i].xyz + step_u.dt * params.gravity.xyz;
    v_star[i] = vec4<f32>(min(max(vs, vmin), vmax), 0.0);
}

// ρ0 − ρ_i with the deficiency of free-surface particles left out (the twin of
// `cpu::iisph::density_term`).
fn density_term(rho0: f32, rho_i: f32) -> f32 {
    return min(rho0 - rho_i, 0.0);
}

// s_i = density_term(ρ0, ρ_i) − Δt Σ_j m (v*_i − v*_j)·∇W_ij − Δt Σ_b Ψ v*_i·∇W_ib, G_i + B_i, and
// the exact diagonal a_ii (see `CpuIisph::compute_diagonal` for the derivation):
//   a_ii = Δt² [(G_i + B_i)·∂a_i/∂p_i − Σ_j m ∇W_ij·∂a_j/∂p_i].
@compute @workgroup_size(WG)
fn source_diagonal(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                   @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    let kn = kernel_of(params);
    let h2 = kn.h * kn.h;
    let m = params.particle_mass;
    let psi = params.boundary_psi;
    let rho0 = params.rest_density;
    let inv_rho0_2 = 1.0 / (rho0 * rho0);
    let dt = step_u.dt;
    let xi = x[i].xyz;
    let vi = v_star[i].xyz;
    let rho_i = rho[i].x;
    let inv_rho2 = 1.0 / (rho_i * rho_i);
    let blk = block_around(params, cell_coords(params, xi));

    var grad = vec3<f32>(0.0);
    var flux = 0.0;
    for (var z = blk.lo.z; z <= blk.hi.z; z++) {
        for (var y = blk.lo.y; y <= blk.hi.y; y++) {
            let a = scan[cell_linear(params, vec3<u32>(blk.lo.x, y, z))];
            let b = scan[cell_linear(params, vec3<u32>(blk.hi.x, y, z)) + 1u];
            for (var k = a; k < b; k++) {
                let d = xi - x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 && k != i {
                    let gw = d * kernel_grad_factor(kn, sqrt(r2));
                    grad += m * gw;
                    flux += m * dot(vi - v_star[k].xyz, gw);
                }
            }
        }
    }
    // The boundary part of G_i + B_i and of ∂a_i/∂p_i.
    var da_wall = vec3<f32>(0.0);
    for (var z = blk.lo.z; z <= blk.hi.z; z++) {
        for (var y = blk.lo.y; y <= blk.hi.y; y++) {
            let a = b_start[cell_linear(params, vec3<u32>(blk.lo.x, y, z))];
            let b = b_start[cell_linear(params, vec3<u32>(blk.hi.x, y, z)) + 1u];
            for (var k = a; k < b; k++) {
                let d = xi - b_x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 {
                    let r = sqrt(r2);
                    let gw = d * kernel_grad_factor(kn, r);
                    grad += psi * gw;
                    flux += psi * dot(vi, gw);
                    let weight = b_state[k].x;
                    if weight > 0.0 {
                        da_wall += psi * inv_rho0_2 * (kernel_w(kn, r) / weight) * gw;
                    }
                }
            }
        }
    }
    let s = density_term(rho0, rho_i) - dt * flux;
    grad_sum[i] = vec4<f32>(grad, 0.0);

    var sum = dot(grad, -grad * inv_rho2 - da_wall);
    for (var z = blk.lo.z; z <= blk.hi.z; z++) {
        for (var y = blk.lo.y; y <= blk.hi.y; y++) {
            let a = scan[cell_linear(params, vec3<u32>(blk.lo.x, y, z))];
            let b = scan[cell_linear(params, vec3<u32>(blk.hi.x, y, z)) + 1u];
            for (var j = a; j < b; j++) {
                let xj = x[j].xyz;
                let d = xi - xj;
                let r2 = dot(d, d);
                if r2 < h2 && j != i {
                    let gw = d * kernel_grad_factor(kn, sqrt(r2));
                    var da_j = m * inv_rho2 * gw;
                    // Wall samples near j whose extrapolated pressure depends on p_i.
                    let bj = block_around(params, cell_coords(params, xj));
                    for (var bz = bj.lo.z; bz <= bj.hi.z; bz++) {
                        for (var by = bj.lo.y; by <= bj.hi.y; by++) {
                            let ba = b_start[cell_linear(params, vec3<u32>(bj.lo.x, by, bz))];
                            let bb = b_start[cell_linear(params, vec3<u32>(bj.hi.x, by, bz)) + 1u];
                            for (var k = ba; k < bb; k++) {
                                let xb = b_x[k].xyz;
                                let djb = xj - xb;
                                let rjb2 = dot(djb, djb);
                                let dib = xb - xi;
                                let rib2 = dot(dib, dib);
                                if rjb2 < h2 && rib2 < h2 {
                                    let weight = b_state[k].x;
                                    if weight > 0.0 {
                                        let w_bi = kernel_w(kn, sqrt(rib2)) / weight;
                                        let gjb = djb * kernel_grad_factor(kn, sqrt(rjb2));
                                        da_j -= psi * inv_rho0_2 * w_bi * gjb;
                                    }
                                }
                            }
                        }
                    }
                    sum -= m * dot(gw, da_j);
                }
            }
        }
    }
    sa[i] = vec2<f32>(s, dt * dt * sum);
}

// WCSPH: p_i = max(0, EOS(ρ_i)).
@compute @workgroup_size(WG)
fn state_equation(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                  @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    p[i] = eos(params, rho[i].x);
}
