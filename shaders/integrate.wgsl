// Symplectic Euler into x_new / v_new (the sort's input), stopped at the wall planes, with
// the checks the host reads before accepting the step: the largest new speed (displacement
// bound) and the first non-finite value. Then, once the step is accepted, confinement to the
// domain (a guard rail behind the wall contact). The twin of `cpu/integrate.rs`.

fn non_finite(f: f32) -> bool {
    return (bitcast<u32>(f) & 0x7f800000u) == 0x7f800000u;
}

fn non_finite3(a: vec3<f32>) -> bool {
    return non_finite(a.x) || non_finite(a.y) || non_finite(a.z);
}

@compute @workgroup_size(WG)
fn integrate(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i < params.fluid_count && finishing() { fold_max(0u, bitcast<u32>(integrate_at(i))); }
    folds_done();
    flush_max(lid.x, 0u, INFO_NEW_SPEED);
}

// Integrates particle i; returns |v_new|.
fn integrate_at(i: u32) -> f32 {
    let dt = step_u.dt;
    let xi = x[i].xyz;
    var vn = v_star[i].xyz + dt * a_p[i].xyz;
    var xn = xi + dt * vn;
    // No penetration (the twin of the CPU's `stop_at_walls`): a step that would end beyond a
    // wall plane stops on it, with the normal velocity that took it there.
    let lo = params.wall_min.xyz;
    let hi = params.wall_max.xyz;
    var depth = 0.0;
    for (var a = 0u; a < 3u; a++) {
        if xn[a] < lo[a] {
            depth = max(depth, lo[a] - xn[a]);
            xn[a] = lo[a];
            vn[a] = (lo[a] - xi[a]) * step_u.inv_dt;
        } else if xn[a] > hi[a] {
            depth = max(depth, xn[a] - hi[a]);
            xn[a] = hi[a];
            vn[a] = (hi[a] - xi[a]) * step_u.inv_dt;
        }
    }
    // The obstacles' faces likewise (the CPU's `stop_at_obstacle`).
    for (var k = 0u; k < obstacle_count(); k++) {
        let e = box_entry(k, xi, xn);
        let a = u32(e.x);
        if a < 3u {
            depth = max(depth, abs(xn[a] - e.y));
            xn[a] = e.y;
            vn[a] = (e.y - xi[a]) * step_u.inv_dt;
        }
    }
    // The mesh obstacles' surfaces (the CPU's `SdfGrid::stop`).
    for (var k = 0u; k < sdf_count(); k++) {
        let s = sdf_stop(k, xn);
        if s.w > 0.0 {
            depth = max(depth, s.w);
            xn = s.xyz;
            vn = (xn - xi) * step_u.inv_dt;
        }
    }
    if depth > 0.0 {
        atomicAdd(&info[INFO_CONTACTS], 1u);
        atomicMax(&info[INFO_OVERSHOOT], bitcast<u32>(depth));
    }
    let speed = length(vn);
    // Fluid in a nozzle's inflow region moves with it, whatever the solve gave it, so the
    // emitted layers stay a spacing apart (`CpuIisph::drive_inflow`).
    let nozzle = inflow(xi);
    if nozzle != NO_NOZZLE {
        vn = nozzle_velocity(nozzle);
        xn = xi + dt * vn;
    }
    v_new[i] = vec4<f32>(vn, 0.0);
    x_new[i] = vec4<f32>(xn, 0.0);
    p_tmp[i] = p[i];
    id_tmp[i] = id[i];
    var quantity = 4u;
    if non_finite3(xn) { quantity = 0u; }
    else if non_finite3(vn) { quantity = 1u; }
    else if non_finite(p[i]) { quantity = 2u; }
    else if non_finite(rho[i]) { quantity = 3u; }
    if quantity < 4u { atomicMin(&info[INFO_BAD], (id[i] << 2u) | quantity); }
    return speed;
}

// Puts particles that left the domain back ½ spacing inside it, removing the velocity
// component that carried them out (the twin of `CpuIisph::confine`).
@compute @workgroup_size(WG)
fn confine(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    var xn = x_new[i].xyz;
    var vn = v_new[i].xyz;
    let lo = params.wall_min.xyz;
    let hi = params.wall_max.xyz;
    let inset = params.particle_radius;
    var out = false;
    for (var a = 0u; a < 3u; a++) {
        if xn[a] < lo[a] {
            xn[a] = lo[a] + inset;
            vn[a] = max(vn[a], 0.0);
            out = true;
        } else if xn[a] > hi[a] {
            xn[a] = hi[a] - inset;
            vn[a] = min(vn[a], 0.0);
            out = true;
        }
    }
    if out {
        x_new[i] = vec4<f32>(xn, 0.0);
        v_new[i] = vec4<f32>(vn, 0.0);
        atomicAdd(&info[INFO_ESCAPED], 1u);
    }
}
