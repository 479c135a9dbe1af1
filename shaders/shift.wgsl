// Particle shifting of the accepted step (the twin of `CpuIisph::shift` in
// `cpu/integrate.rs`), a family of its own so that the integration binds no neighbour lists.
// Two passes:
// `shift_deltas` writes each particle's δ_i into `x_pi` (free between solves: every solve's
// warm start rewrites it), then `shift_particles` moves each by δ_i less its neighbourhood's
// Shepard mean of δ, at most `SHIFT_CAP` spacings, unless that leaves the domain or enters an
// obstacle.
@compute @workgroup_size(WG)
fn shift_deltas(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    x_pi[i] = vec4<f32>(shift_delta(i), 0.0);
}

// δ_i = −A d |v| Δt (G + B)/ρ0 of a particle at least `shift_min_density` ρ0 dense, at most
// `SHIFT_CAP` spacings (the twin of `shift_delta`).
fn shift_delta(i: u32) -> vec3<f32> {
    let rho0 = params.rest_density;
    // Fading in over the last 5 % below `shift_min_density` ρ0 (`SHIFT_FADE`).
    let weight = min((rho[i] / rho0 - params.shift_min_density) / SHIFT_FADE + 1.0, 1.0);
    if !(weight > 0.0) { return vec3<f32>(0.0); }
    let d = 2.0 * params.particle_radius;
    let grad = grad_sum[i].xyz;
    var delta = (-weight * params.shifting * d * length(v_new[i].xyz) * step_u.dt / rho0) * grad;
    // Near the free surface only along it (the normal part fades over the surface band).
    let c = length(grad) * params.support_radius / rho0;
    let normal_part = 1.0 - clamp((SHIFT_SURFACE_HI - c) / (SHIFT_SURFACE_HI - SHIFT_SURFACE_LO), 0.0, 1.0);
    let g2 = dot(grad, grad);
    if normal_part > 0.0 && g2 > 0.0 {
        delta -= (normal_part * dot(delta, grad) / g2) * grad;
    }
    let cap = SHIFT_CAP * d;
    let len = length(delta);
    if len > cap { delta *= cap / len; }
    return delta;
}

// Neighbour k's part of i's Shepard mean of δ: (W_ik δ_k / ρ_k, W_ik / ρ_k).
fn shift_term(kernel: Kernel, xi: vec3<f32>, k: u32) -> vec4<f32> {
    let d = xi - x[k].xyz;
    let w = kernel_w(kernel, sqrt(dot(d, d))) / rho[k];
    return vec4<f32>(w * x_pi[k].xyz, w);
}

// Particle i's own shift: δ_i less the Shepard mean of δ over itself and its fluid neighbours
// (this step's list, or the cells where it overflowed), at most `SHIFT_CAP` spacings (the
// twin of `local_shift`, in its order: itself, then the list).
fn local_shift(i: u32) -> vec3<f32> {
    let kernel = kernel_of(params);
    let xi = x[i].xyz;
    let w0 = kernel_w(kernel, 0.0) / rho[i];
    var acc = vec4<f32>(w0 * x_pi[i].xyz, w0);
    let count = list_ff[i];
    if count != LIST_OVERFLOW {
        for (var t = 1u; t <= count; t += 2u) {
            let k = fluid_pair(i, t);
            acc += shift_term(kernel, xi, k.x);
            if t < count { acc += shift_term(kernel, xi, k.y); }
        }
    } else {
        let h2 = kernel.h * kernel.h;
        let block = block_near(params, xi);
        for (var row = 0u; row < block_rows(block); row++) {
            let span = fluid_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xi - x[k].xyz;
                if dot(d, d) < h2 && k != i { acc += shift_term(kernel, xi, k); }
            }
        }
    }
    var own = x_pi[i].xyz - acc.xyz / acc.w;
    let cap = SHIFT_CAP * 2.0 * params.particle_radius;
    let len = length(own);
    if len > cap { own *= cap / len; }
    return own;
}

@compute @workgroup_size(WG)
fn shift_particles(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                   @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    let own = local_shift(i);
    let y = x_new[i].xyz + own;
    // A moving domain where it is at the step's end, a moving obstacle in its own frame (as
    // `CpuIisph::shift`).
    var yd = y;
    if pose_moves(0u) { yd = pose_to_step_end(pose_of(0u), y, step_u.dt); }
    let lo = params.domain_min.xyz;
    let hi = params.domain_max.xyz;
    if all(own == vec3<f32>(0.0)) || any(yd < lo) || any(yd > hi) { return; }
    for (var k = 0u; k < obstacle_count(); k++) {
        var yb = y;
        if pose_moves(box_slot(k)) { yb = pose_to_body(pose_of(box_slot(k)), y); }
        if inside_box(k, yb) { return; }
    }
    for (var k = 0u; k < sdf_count(); k++) {
        var yb = y;
        if pose_moves(field_slot(k)) { yb = pose_to_body(pose_of(field_slot(k)), y); }
        if sdf_sample(k, yb).x < 0.0 { return; }
    }
    x_new[i] = vec4<f32>(y, 0.0);
}
