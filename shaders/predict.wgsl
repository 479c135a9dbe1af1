// Non-pressure forces (the twin of `cpu/predict.rs`): the viscosity operator's Gershgorin
// bound, v* = v, the explicit viscosity substeps, then gravity and the wall contact.

// The pair terms of the viscosity rate and of one substep, one function each, so the lists
// and the cell walk add the very same values.
// 2m/(ρ_i + ρ_k): the volume a viscous pair term weighs with, the same for both (the twin of
// `pair_volume`).
fn pair_volume(rho_i: f32, rho_k: f32) -> f32 {
    return 2.0 * params.particle_mass / (rho_i + rho_k);
}

fn rate_fluid(kernel: Kernel, xi: vec3<f32>, rho_i: f32, k: u32) -> f32 {
    let d = xi - x[k].xyz;
    let r2 = dot(d, d);
    let r = sqrt(r2);
    let grad = d * kernel_grad_factor(kernel, r);
    return pair_volume(rho_i, rho[k]) / (r2 + 0.01 * kernel.h * kernel.h) * length(grad) * r;
}

fn rate_wall(kernel: Kernel, xi: vec3<f32>, b: u32) -> f32 {
    let d = xi - b_x[b].xyz;
    let r2 = dot(d, d);
    let r = sqrt(r2);
    let grad = d * kernel_grad_factor(kernel, r);
    return params.boundary_psi / params.rest_density / (r2 + 0.01 * kernel.h * kernel.h) * length(grad) * r;
}

// w: the pair's weight, 1 (exact) without the eddy viscosity, first in the product as on the CPU.
fn viscous_fluid(kernel: Kernel, xi: vec3<f32>, rho_i: f32, vi: vec3<f32>, k: u32, from_tmp: bool, w: f32) -> vec3<f32> {
    let d = xi - x[k].xyz;
    let r2 = dot(d, d);
    let grad = d * kernel_grad_factor(kernel, sqrt(r2));
    var vk = v_star[k].xyz;
    if from_tmp { vk = v_tmp[k].xyz; }
    return w * pair_volume(rho_i, rho[k]) / (r2 + 0.01 * kernel.h * kernel.h) * dot(vi - vk, d) * grad;
}

fn viscous_wall(kernel: Kernel, xi: vec3<f32>, vi: vec3<f32>, b: u32, w: f32) -> vec3<f32> {
    let d = xi - b_x[b].xyz;
    let r2 = dot(d, d);
    let grad = d * kernel_grad_factor(kernel, sqrt(r2));
    return w * params.boundary_psi / params.rest_density / (r2 + 0.01 * kernel.h * kernel.h) * dot(vi - wall_velocity(b), d) * grad;
}

// D_i = 10 Σ_j (2m/(ρ_i + ρ_j)) |∇W_ij| r_ij / (r_ij² + 0.01 h²) + the wall term (1/s per unit ν), over
// this step's lists (the cells for a particle whose list overflowed).
@compute @workgroup_size(WG)
fn viscosity_rate(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                  @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i < params.fluid_count {
        var rate = viscosity_rate_at(i);
        // With the eddy viscosity: ν_i into v_star.w for the substeps, and the row's ν_i D_i.
        if params.eddy_length2 > 0.0 {
            let nu = params.viscosity + params.eddy_length2 * strain_rate(i);
            v_star[i].w = nu;
            rate *= nu;
        }
        fold_max(0u, bitcast<u32>(rate));
    }
    folds_done();
    flush_max(lid.x, 0u, INFO_VISC_RATE);
}

fn viscosity_rate_at(i: u32) -> f32 {
    let kernel = kernel_of(params);
    let h2 = kernel.h * kernel.h;
    let n = params.fluid_count;
    let xi = x[i].xyz;
    let rho_i = rho[i];
    let block = block_near(params, xi);
    var rate = 0.0;
    let fluid_neighbours = list_ff[i];
    if fluid_neighbours != LIST_OVERFLOW {
        for (var t = 1u; t <= fluid_neighbours; t += 2u) {
            let k = fluid_pair(i, t);
            rate += rate_fluid(kernel, xi, rho_i, k.x);
            if t < fluid_neighbours { rate += rate_fluid(kernel, xi, rho_i, k.y); }
        }
    } else {
        for (var row = 0u; row < block_rows(block); row++) {
            let span = fluid_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - x[k].xyz;
                if dot(d, d) < h2 && k != i { rate += rate_fluid(kernel, xi, rho_i, k); }
            }
        }
    }
    let wall_neighbours = list_fw[i];
    if wall_neighbours != LIST_OVERFLOW {
        for (var t = 1u; t <= wall_neighbours; t++) { rate += rate_wall(kernel, xi, list_fw[t * n + i]); }
    } else {
        for (var row = 0u; row < block_rows(block); row++) {
            let span = wall_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - b_x[k].xyz;
                if dot(d, d) < h2 { rate += rate_wall(kernel, xi, k); }
            }
        }
    }
    return params.laplacian_factor * rate;
}

// |S_i| = √(2 S:S), S the symmetric part of Σ_k (m/ρ_k)(v_k − v_i) ⊗ ∇W_ik over the fluid
// neighbours (the twin of `cpu::predict::strain_rate`).
fn strain_term(kernel: Kernel, xi: vec3<f32>, vi: vec3<f32>, k: u32) -> mat3x3<f32> {
    let d = xi - x[k].xyz;
    let grad = d * kernel_grad_factor(kernel, sqrt(dot(d, d)));
    let dv = (params.particle_mass / rho[k]) * (v[k].xyz - vi);
    // Column a holds dv_a ∇W: g[a][b] = dv_a ∂_b W.
    return mat3x3<f32>(dv.x * grad, dv.y * grad, dv.z * grad);
}

fn strain_rate(i: u32) -> f32 {
    let kernel = kernel_of(params);
    let h2 = kernel.h * kernel.h;
    let xi = x[i].xyz;
    let vi = v[i].xyz;
    var g = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    let fluid_neighbours = list_ff[i];
    if fluid_neighbours != LIST_OVERFLOW {
        for (var t = 1u; t <= fluid_neighbours; t += 2u) {
            let k = fluid_pair(i, t);
            g += strain_term(kernel, xi, vi, k.x);
            if t < fluid_neighbours { g += strain_term(kernel, xi, vi, k.y); }
        }
    } else {
        let block = block_near(params, xi);
        for (var row = 0u; row < block_rows(block); row++) {
            let span = fluid_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - x[k].xyz;
                if dot(d, d) < h2 && k != i { g += strain_term(kernel, xi, vi, k); }
            }
        }
    }
    let sxy = 0.5 * (g[0].y + g[1].x);
    let sxz = 0.5 * (g[0].z + g[2].x);
    let syz = 0.5 * (g[1].z + g[2].y);
    let ss = g[0].x * g[0].x + g[1].y * g[1].y + g[2].z * g[2].z
        + 2.0 * (sxy * sxy + sxz * sxz + syz * syz);
    return sqrt(2.0 * ss);
}

// v* = v (the viscosity substeps and then gravity follow).
@compute @workgroup_size(WG)
fn predict(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                   @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    // Gravity is added after the viscosity, in `wall_contact` (as `CpuIisph::predict_velocity`).
    // w: the eddy viscosity's ν_i, from `viscosity_rate`.
    var nu = 0.0;
    if params.eddy_length2 > 0.0 { nu = v_star[i].w; }
    v_star[i] = vec4<f32>(v[i].xyz, nu);
}

// One explicit substep of ν Σ_j 10 (2m/(ρ_i + ρ_j)) (v_ij·x_ij)/(|x_ij|² + 0.01h²) ∇W_ij plus the
// no-slip wall term, from `from` to the returned velocity.
fn viscosity_substep(i: u32, vi: vec3<f32>, from_tmp: bool) -> vec3<f32> {
    let kernel = kernel_of(params);
    let h2 = kernel.h * kernel.h;
    let n = params.fluid_count;
    let xi = x[i].xyz;
    let rho_i = rho[i];
    let block = block_near(params, xi);
    // With the eddy viscosity a fluid pair weighs ½(ν_i + ν_k) and a wall sample ν_i (the ν in
    // w of the velocities read); without it every weight is 1 (exact) and ν multiplies the sum.
    let eddy = params.eddy_length2 > 0.0;
    let nu_i = viscosity_of(i, from_tmp);
    var acc = vec3<f32>(0.0);
    let fluid_neighbours = list_ff[i];
    if fluid_neighbours != LIST_OVERFLOW {
        for (var t = 1u; t <= fluid_neighbours; t += 2u) {
            let k = fluid_pair(i, t);
            acc += viscous_fluid(kernel, xi, rho_i, vi, k.x, from_tmp, pair_weight(eddy, nu_i, k.x, from_tmp));
            if t < fluid_neighbours { acc += viscous_fluid(kernel, xi, rho_i, vi, k.y, from_tmp, pair_weight(eddy, nu_i, k.y, from_tmp)); }
        }
    } else {
        for (var row = 0u; row < block_rows(block); row++) {
            let span = fluid_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - x[k].xyz;
                if dot(d, d) < h2 && k != i { acc += viscous_fluid(kernel, xi, rho_i, vi, k, from_tmp, pair_weight(eddy, nu_i, k, from_tmp)); }
            }
        }
    }
    let w = select(1.0, nu_i, eddy);
    let wall_neighbours = list_fw[i];
    if wall_neighbours != LIST_OVERFLOW {
        for (var t = 1u; t <= wall_neighbours; t++) { acc += viscous_wall(kernel, xi, vi, list_fw[t * n + i], w); }
    } else {
        for (var row = 0u; row < block_rows(block); row++) {
            let span = wall_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - b_x[k].xyz;
                if dot(d, d) < h2 { acc += viscous_wall(kernel, xi, vi, k, w); }
            }
        }
    }
    return vi + step_u.sub_dt * params.laplacian_factor * select(params.viscosity, 1.0, eddy) * acc;
}

// The eddy viscosity's ν_k, carried in w of the velocities a substep reads.
fn viscosity_of(k: u32, from_tmp: bool) -> f32 {
    if from_tmp { return v_tmp[k].w; }
    return v_star[k].w;
}

fn pair_weight(eddy: bool, nu_i: f32, k: u32, from_tmp: bool) -> f32 {
    if !eddy { return 1.0; }
    return 0.5 * (nu_i + viscosity_of(k, from_tmp));
}

// Substeps alternate v_star → v_tmp → v_star, each carrying ν_i in w.
@compute @workgroup_size(WG)
fn viscosity_to_tmp(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                    @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    v_tmp[i] = vec4<f32>(viscosity_substep(i, v_star[i].xyz, false), v_star[i].w);
}

@compute @workgroup_size(WG)
fn viscosity_to_star(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                     @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    v_star[i] = vec4<f32>(viscosity_substep(i, v_tmp[i].xyz, true), v_tmp[i].w);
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
    var vc = v_star[i].xyz + step_u.dt * params.gravity.xyz;
    // The domain's planes, then the obstacles in order (`CpuIisph::wall_contact`), a moving
    // one's in its own frame on the velocity relative to it (`motion::in_frame`).
    vc = contact_in_frame(0u, 0u, 0u, xi, vc);
    for (var k = 0u; k < obstacle_count(); k++) { vc = contact_in_frame(box_slot(k), 1u, k, xi, vc); }
    for (var k = 0u; k < sdf_count(); k++) { vc = contact_in_frame(field_slot(k), 2u, k, xi, vc); }
    v_star[i] = vec4<f32>(vc, 0.0);
}

// The contact of `kind` (0 the domain's planes, 1 box k, 2 mesh field k) for v at x.
fn contact_of(kind: u32, k: u32, x: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    if kind == 0u {
        let vmin = (params.wall_min.xyz - x) * step_u.inv_dt;
        let vmax = (params.wall_max.xyz - x) * step_u.inv_dt;
        // Selects rather than min/max, which may turn a NaN into a bound and hide it from the
        // non-finite guard (`contact_velocity` on the CPU).
        return select(select(v, vmax, v > vmax), vmin, v < vmin);
    }
    if kind == 1u {
        // A v* whose step would end inside the box keeps, along the axis of the face it
        // enters through, the speed that reaches the face.
        var vc = v;
        let e = box_entry(k, x, x + step_u.dt * vc);
        let a = u32(e.x);
        if a < 3u { vc[a] = (e.y - x[a]) * step_u.inv_dt; }
        return vc;
    }
    return sdf_contact_velocity(k, v, x, step_u.dt, step_u.inv_dt);
}

// `contact_of` in the frame of the pose in `slot` where it moves (`Pose::relative`).
fn contact_in_frame(slot: u32, kind: u32, k: u32, x: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    if !pose_moves(slot) { return contact_of(kind, k, x, v); }
    let p = pose_of(slot);
    let vb = pose_velocity_at(p, x);
    return rotate(p, contact_of(kind, k, pose_to_body(p, x), rotate_back(p, v - vb))) + vb;
}
