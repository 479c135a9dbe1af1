// What the pressure solve needs from v* (the twin of `cpu/source.rs`): the source s_i, G_i + B_i
// and the exact diagonal a_ii.

// The density part of the source (the twin of `cpu::source::density_term`): a compression
// removed at the step's compression rate, an expansion at its expansion rate times `expands`
// (the interior factor away from walls, 0 next to one).
fn density_term(rho0: f32, rho_i: f32, expands: f32) -> f32 {
    let error = rho0 - rho_i;
    return step_u.compression_rate * min(error, 0.0) + expands * step_u.expansion_rate * max(error, 0.0);
}

// How far particle i's expansion is recompressed: its interior factor, 0 next to a wall
// unless `expand_at_walls`.
fn expansion_share(grad: vec3<f32>, walled: bool) -> f32 {
    return select(interior_factor(params, grad), 0.0, walled && params.expand_at_walls == 0u);
}

// s_i = density_term(ρ0, ρ_i, interior) − Δt Σ_j m (v*_i − v*_j)·∇W_ij − Δt Σ_b Ψ (v*_i − v_b)·∇W_ib, G_i + B_i, and
// the exact diagonal a_ii (see `CpuIisph::compute_diagonal` for the derivation):
//   a_ii = Δt² [(G_i + B_i)·∂a_i/∂p_i − Σ_j m ∇W_ij·∂a_j/∂p_i],
// over this step's lists and summed in the CPU's order: the wall samples' part of ∂a_j/∂p_i
// as Σ_b∈N(i) Ψ w_bi / ρ0² Σ_j∈N(b)∩N(i) ∇W_ij·∇W_jb, with N(b) b's wall → fluid list.
// Two entry points: `source_diagonal` for a step in which some list overflowed (such a
// particle walks the cells), `source_diagonal_lists` for the others, the usual case, which
// leaves the walk out: lavapipe runs an `if` body under a mask even when no lane takes it, and
// the walk's nested loops cost that pass about a sixth.
@compute @workgroup_size(WG)
fn source_diagonal(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                   @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    source_at(i, true);
}

@compute @workgroup_size(WG)
fn source_diagonal_lists(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                         @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    source_at(i, false);
}

// s_i, G_i + B_i and a_ii of particle i; `walks` (a constant at each call) whether a particle
// whose lists overflowed may be among them.
fn source_at(i: u32, walks: bool) {
    let n = params.fluid_count;
    let fluid_neighbours = list_ff[i];
    let wall_neighbours = list_fw[i];
    var overflow = false;
    if walks {
        overflow = fluid_neighbours == LIST_OVERFLOW || wall_neighbours == LIST_OVERFLOW;
        if !overflow {
            for (var t = 1u; t <= wall_neighbours; t++) {
                overflow = overflow || list_wf[list_fw[t * n + i]] == LIST_OVERFLOW;
            }
        }
    }
    let kernel = kernel_of(params);
    let h2 = kernel.h * kernel.h;
    let m = params.particle_mass;
    let psi = params.boundary_psi;
    let rho0 = params.rest_density;
    let inv_rho0_2 = 1.0 / (rho0 * rho0);
    let dt = step_u.dt;
    let xi = x[i].xyz;
    let vi = v_star[i].xyz;
    let rho_i = rho[i];
    let inv_rho2 = 1.0 / (rho_i * rho_i);
    if overflow {
        // From the cell walk instead, for a particle one of whose lists (or one of whose wall
        // samples' lists) overflowed: the same terms, a_ii summed per fluid neighbour j over
        // the wall samples near j.
        let block = block_near(params, xi);

        var grad = vec3<f32>(0.0);
        var flux = 0.0;
        for (var row = 0u; row < block_rows(block); row++) {
            let span = fluid_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 && k != i {
                    let gw = d * kernel_grad_factor(kernel, sqrt(r2));
                    grad += m * gw;
                    flux += m * dot(vi - v_star[k].xyz, gw);
                }
            }
        }
        // The boundary part of G_i + B_i and of ∂a_i/∂p_i.
        var da_wall = vec3<f32>(0.0);
        var walled = false;
        for (var row = 0u; row < block_rows(block); row++) {
            let span = wall_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - b_x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 {
                    walled = true;
                    let r = sqrt(r2);
                    let gw = d * kernel_grad_factor(kernel, r);
                    grad += psi * gw;
                    flux += psi * dot(vi - wall_velocity(k), gw);
                    let weight = b_sums[k].x;
                    if weight > 0.0 {
                        da_wall += psi * inv_rho0_2 * (kernel_w(kernel, r) / weight) * gw;
                    }
                }
            }
        }
        let s = density_term(rho0, rho_i, expansion_share(grad, walled)) - dt * flux;
        grad_sum[i] = vec4<f32>(grad, 0.0);

        var sum = dot(grad, -grad * inv_rho2 - da_wall);
        for (var row = 0u; row < block_rows(block); row++) {
            let span = fluid_span(block, row);
            for (var j = span.x; j < span.y; j++) {
                let xj = x[j].xyz;
                let d = xi - xj;
                let r2 = dot(d, d);
                if r2 < h2 && j != i {
                    let gw = d * kernel_grad_factor(kernel, sqrt(r2));
                    var da_j = m * inv_rho2 * gw;
                    // Wall samples near j whose extrapolated pressure depends on p_i.
                    let bj = block_near(params, xj);
                    for (var row_bj = 0u; row_bj < block_rows(bj); row_bj++) {
                        let span_bj = wall_span(bj, row_bj);
                        for (var k = span_bj.x; k < span_bj.y; k++) {
                            let xb = b_x[k].xyz;
                            let djb = xj - xb;
                            let rjb2 = dot(djb, djb);
                            let dib = xb - xi;
                            let rib2 = dot(dib, dib);
                            if rjb2 < h2 && rib2 < h2 {
                                let weight = b_sums[k].x;
                                if weight > 0.0 {
                                    let w_bi = kernel_w(kernel, sqrt(rib2)) / weight;
                                    let gjb = djb * kernel_grad_factor(kernel, sqrt(rjb2));
                                    da_j -= psi * inv_rho0_2 * w_bi * gjb;
                                }
                            }
                        }
                    }
                    sum -= m * dot(gw, da_j);
                }
            }
        }
        ppe_rows[i] = PpeRow(s, dt * dt * sum);
        return;
    }

    var grad = vec3<f32>(0.0);
    var flux = 0.0;
    for (var t = 1u; t <= fluid_neighbours; t += 2u) {
        let k = fluid_pair(i, t);
        var gw = fluid_grad(kernel, xi, k.x);
        grad += m * gw;
        flux += m * dot(vi - v_star[k.x].xyz, gw);
        if t < fluid_neighbours {
            gw = fluid_grad(kernel, xi, k.y);
            grad += m * gw;
            flux += m * dot(vi - v_star[k.y].xyz, gw);
        }
    }
    for (var t = 1u; t <= wall_neighbours; t++) {
        let b = list_fw[t * n + i];
        let d = xi - b_x[b].xyz;
        let gw = d * kernel_grad_factor(kernel, sqrt(dot(d, d)));
        grad += psi * gw;
        flux += psi * dot(vi - wall_velocity(b), gw);
    }
    let s = density_term(rho0, rho_i, expansion_share(grad, wall_neighbours > 0u)) - dt * flux;
    grad_sum[i] = vec4<f32>(grad, 0.0);

    // ∂a_i/∂p_i, and in the same pass over i's samples the wall part of
    // Σ_j m ∇W_ij·∂a_j/∂p_i: for each sample b, its fluid neighbours j that are also i's. Each
    // sum has its own accumulator, added to in the CPU's order.
    var da_i = -grad * inv_rho2;
    var wall = 0.0;
    for (var t = 1u; t <= wall_neighbours; t++) {
        let b = list_fw[t * n + i];
        let xb = b_x[b].xyz;
        let d = xi - xb;
        let r = sqrt(dot(d, d));
        let c = psi * inv_rho0_2 * wall_share(kernel_w(kernel, r), b_sums[b].x);
        da_i -= c * (d * kernel_grad_factor(kernel, r));
        var part = 0.0;
        let count = list_wf[b];
        for (var u = 1u; u <= count; u += 2u) {
            let j = sample_pair(b, u);
            part -= shared_term(kernel, i, xi, xb, j.x);
            if u < count { part -= shared_term(kernel, i, xi, xb, j.y); }
        }
        wall += c * part;
    }
    // (G_i + B_i)·∂a_i/∂p_i and the fluid part of Σ_j m ∇W_ij·∂a_j/∂p_i.
    var sum = dot(grad, da_i);
    for (var t = 1u; t <= fluid_neighbours; t += 2u) {
        let k = fluid_pair(i, t);
        var gw = fluid_grad(kernel, xi, k.x);
        sum -= m * dot(gw, m * inv_rho2 * gw);
        if t < fluid_neighbours {
            gw = fluid_grad(kernel, xi, k.y);
            sum -= m * dot(gw, m * inv_rho2 * gw);
        }
    }
    ppe_rows[i] = PpeRow(s, dt * dt * (sum + m * wall));
}

// ∇W_ik for fluid neighbour k of the particle at xi.
fn fluid_grad(kernel: Kernel, xi: vec3<f32>, k: u32) -> vec3<f32> {
    let d = xi - x[k].xyz;
    return d * kernel_grad_factor(kernel, sqrt(dot(d, d)));
}

// ∇W_ij·∇W_bj for fluid neighbour j of wall sample b (at xb) when j is also particle i's
// neighbour, else 0.
fn shared_term(kernel: Kernel, i: u32, xi: vec3<f32>, xb: vec3<f32>, j: u32) -> f32 {
    let h2 = kernel.h * kernel.h;
    let xj = x[j].xyz;
    let dij = xi - xj;
    let rij2 = dot(dij, dij);
    if rij2 < h2 && j != i {
        let gij = dij * kernel_grad_factor(kernel, sqrt(rij2));
        let dbj = xb - xj;
        let gbj = dbj * kernel_grad_factor(kernel, sqrt(dot(dbj, dbj)));
        return dot(gij, gbj);
    }
    return 0.0;
}

// w_bi = W_bi / Σ_f W_bf, 0 for a sample whose weights sum to 0 (the twin of
// `cpu::source::wall_share`).
fn wall_share(w: f32, weight: f32) -> f32 {
    if weight > 0.0 { return w / weight; }
    return 0.0;
}
