// The relaxed Jacobi iteration of the pressure Poisson equation (the twin of `cpu/jacobi.rs`),
// one pass per stage: wall pressures p_b (boundary.wgsl) → pressure acceleration a^p → (Ap),
// update p, density error → reduction. Also the warm start and WCSPH's state equation.
// The host records iterations in batches; each pass returns at once when the reduction has
// marked the solve converged, so iterations after convergence are empty and the result is the
// CPU's, without a host round trip per iteration.

// The initial guess: the previous step's pressure times the warm-start factor (the twin of
// `CpuIisph::scale_pressure`).
@compute @workgroup_size(WG)
fn warm_start(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
              @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    let p_i = p[i] * params.warm_start;
    p[i] = p_i;
    store_x_pi(i, x[i].xyz, p_i);
}

// (x_i, p_i/ρ_i²) for the a^p of i's neighbours, after every change of p_i within a solve.
fn store_x_pi(i: u32, xi: vec3<f32>, p_i: f32) {
    let rho_i = rho[i];
    x_pi[i] = vec4<f32>(xi, p_i / (rho_i * rho_i));
}

// The pair terms, one function each, so the list and the walk add the very same values.
// m (p_i/ρ_i² + p_k/ρ_k²) ∇W_ik for fluid neighbour k (pi = p_i/ρ_i²), with x_k and
// p_k/ρ_k² from one load of x_pi.
fn fluid_push(kernel: Kernel, xi: vec3<f32>, pi: f32, k: u32) -> vec3<f32> {
    let xk = x_pi[k];
    let d = xi - xk.xyz;
    let gw = d * kernel_grad_factor(kernel, sqrt(dot(d, d)));
    return params.particle_mass * (pi + xk.w) * gw;
}

// Ψ (p_i/ρ_i² + p_b/ρ0²) ∇W_ib for wall neighbour b.
fn wall_push(kernel: Kernel, xi: vec3<f32>, pi: f32, b: u32) -> vec3<f32> {
    let inv_rho0_2 = 1.0 / (params.rest_density * params.rest_density);
    let xb = b_x_pressure[b];
    let d = xi - xb.xyz;
    let gw = d * kernel_grad_factor(kernel, sqrt(dot(d, d)));
    return params.boundary_psi * (pi + xb.w * inv_rho0_2) * gw;
}

// m a^p_k·∇W_ik for fluid neighbour k.
fn accel_flux(kernel: Kernel, xi: vec3<f32>, k: u32) -> f32 {
    let d = xi - x[k].xyz;
    let gw = d * kernel_grad_factor(kernel, sqrt(dot(d, d)));
    return params.particle_mass * dot(a_p[k].xyz, gw);
}

// a^p_i = −Σ_j m (p_i/ρ_i² + p_j/ρ_j²) ∇W_ij − Σ_b Ψ (p_i/ρ_i² + p_b/ρ0²) ∇W_ib, over this
// step's lists (or the cells, for a particle whose list overflowed).
fn update_pressure_accel(i: u32) {
    let kernel = kernel_of(params);
    let h2 = kernel.h * kernel.h;
    let n = params.fluid_count;
    let xi = x[i].xyz;
    let rho_i = rho[i];
    let pi = p[i] / (rho_i * rho_i);
    let block = block_near(params, xi);
    var acc = vec3<f32>(0.0);
    let fluid_neighbours = list_ff[i];
    if fluid_neighbours != LIST_OVERFLOW {
        for (var t = 1u; t <= fluid_neighbours; t += 2u) {
            let k = fluid_pair(i, t);
            acc -= fluid_push(kernel, xi, pi, k.x);
            if t < fluid_neighbours { acc -= fluid_push(kernel, xi, pi, k.y); }
        }
    } else {
        for (var row = 0u; row < block_rows(block); row++) {
            let span = fluid_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - x[k].xyz;
                if dot(d, d) < h2 && k != i { acc -= fluid_push(kernel, xi, pi, k); }
            }
        }
    }
    let wall_neighbours = list_fw[i];
    if wall_neighbours != LIST_OVERFLOW {
        for (var t = 1u; t <= wall_neighbours; t++) {
            acc -= wall_push(kernel, xi, pi, list_fw[t * n + i]);
        }
    } else {
        for (var row = 0u; row < block_rows(block); row++) {
            let span = wall_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - b_x[k].xyz;
                if dot(d, d) < h2 { acc -= wall_push(kernel, xi, pi, k); }
            }
        }
    }
    a_p[i] = vec4<f32>(acc, 0.0);
}

@compute @workgroup_size(WG)
fn pressure_accel(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                  @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count || !solving() { return; }
    update_pressure_accel(i);
}

// The converged flag as invocation 0 read it, for the whole workgroup's early return.
var<workgroup> converged_seen: u32;

// (Ap)_i = Δt² [a^p_i·(G_i + B_i) − Σ_j m a^p_j·∇W_ij]; p_i ← max(p_i + ω (s_i − (Ap)_i)/a_ii, 0)
// (0 for an isolated particle); the density error e_i into this workgroup's partial.
@compute @workgroup_size(RED_WG)
fn jacobi(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
          @builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    if t == 0u { converged_seen = atomicLoad(&info[INFO_CONVERGED]); }
    if workgroupUniformLoad(&converged_seen) != 0u { return; }
    let i = invocation(wid, nwg, lid, RED_WG);
    var term = 0.0;
    var e = 0.0;
    if i < params.fluid_count {
        let kernel = kernel_of(params);
        let h2 = kernel.h * kernel.h;
        let xi = x[i].xyz;
        let ai = a_p[i].xyz;
        var sum = dot(ai, grad_sum[i].xyz);
        let fluid_neighbours = list_ff[i];
        if fluid_neighbours != LIST_OVERFLOW {
            for (var s = 1u; s <= fluid_neighbours; s += 2u) {
                let k = fluid_pair(i, s);
                sum -= accel_flux(kernel, xi, k.x);
                if s < fluid_neighbours { sum -= accel_flux(kernel, xi, k.y); }
            }
        } else {
            let block = block_near(params, xi);
            for (var row = 0u; row < block_rows(block); row++) {
                let span = fluid_span(block, row);
                for (var k = span.x; k < span.y; k++) {
                    let d = xi - x[k].xyz;
                    if dot(d, d) < h2 && k != i { sum -= accel_flux(kernel, xi, k); }
                }
            }
        }
        let ap = step_u.dt * step_u.dt * sum;
        let row = ppe_rows[i];
        let residual = row.s - ap;
        let before = p[i];
        var after = 0.0;
        if abs(row.aii) > step_u.tiny {
            after = max(before + params.omega * residual / row.aii, 0.0);
        }
        p[i] = after;
        store_x_pi(i, xi, after);
        let rho0 = params.rest_density;
        if params.error_measure == 0u {
            e = -residual / rho0;
            term = max(e, 0.0);
        } else if after != 0.0 {
            e = (row.aii * (after - before) - residual) / rho0;
            term = e;
        }
    }
    let total = reduce_workgroup(t, term, max(e, 0.0));
    store_partial(t, group_index(wid, nwg), total);
}

// One workgroup folds the partials in a fixed order, counts the iteration and decides
// convergence: at least the solve's fewest iterations and a mean error ≤ η (both this
// solve's, from the host).
@compute @workgroup_size(RED_WG)
fn reduce_error(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    if t == 0u { converged_seen = atomicLoad(&info[INFO_CONVERGED]); }
    if workgroupUniformLoad(&converged_seen) != 0u { return; }
    let total = fold_partials(t);
    if t == 0u {
        let iterations = atomicLoad(&info[INFO_ITERATIONS]) + 1u;
        atomicStore(&info[INFO_ITERATIONS], iterations);
        // No fluid has no error (`combine_errors` on the CPU).
        let mean = total.x / f32(max(params.fluid_count, 1u));
        atomicStore(&info[INFO_ERR_MEAN], bitcast<u32>(mean));
        atomicStore(&info[INFO_ERR_MAX], bitcast<u32>(total.y));
        if iterations >= step_u.min_iterations && mean <= step_u.eta {
            atomicStore(&info[INFO_CONVERGED], 1u);
        }
    }
}

@compute @workgroup_size(WG)
fn pressure_accel_final(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                        @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count || !finishing() { return; }
    update_pressure_accel(i);
}

// WCSPH: p_i = max(0, EOS(ρ_i)).
@compute @workgroup_size(WG)
fn state_equation(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                  @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    let p_i = eos(params, rho[i]);
    p[i] = p_i;
    store_x_pi(i, x[i].xyz, p_i);
}
