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
    // No penetration (the twin of the CPU's `stop_at_walls`, `stop_at_obstacle` and
    // `SdfGrid::stop`): a step that would end beyond a wall plane, in an obstacle's box or in a
    // mesh's solid ends on its surface, with the velocity that took it there; a moving one's
    // in its own frame (`motion::stop_in_frame`).
    var s = stop_in_frame(0u, 0u, 0u, xi, xn, vn);
    var depth = s.depth;
    for (var k = 0u; k < obstacle_count(); k++) {
        s = stop_in_frame(box_slot(k), 1u, k, xi, s.xn, s.vn);
        depth = max(depth, s.depth);
    }
    for (var k = 0u; k < sdf_count(); k++) {
        s = stop_in_frame(field_slot(k), 2u, k, xi, s.xn, s.vn);
        depth = max(depth, s.depth);
    }
    xn = s.xn;
    vn = s.vn;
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

// Where a step from x to xn with velocity vn ends, and how deep it went (0: not stopped).
struct Stop {
    xn: vec3<f32>,
    vn: vec3<f32>,
    depth: f32,
}

// The stop of `kind` (0 the domain's planes, 1 box k, 2 mesh field k).
fn stop_of(kind: u32, k: u32, x: vec3<f32>, xn_in: vec3<f32>, vn_in: vec3<f32>) -> Stop {
    var xn = xn_in;
    var vn = vn_in;
    var depth = 0.0;
    if kind == 0u {
        let lo = params.wall_min.xyz;
        let hi = params.wall_max.xyz;
        for (var a = 0u; a < 3u; a++) {
            if xn[a] < lo[a] {
                depth = max(depth, lo[a] - xn[a]);
                xn[a] = lo[a];
                vn[a] = (lo[a] - x[a]) * step_u.inv_dt;
            } else if xn[a] > hi[a] {
                depth = max(depth, xn[a] - hi[a]);
                xn[a] = hi[a];
                vn[a] = (hi[a] - x[a]) * step_u.inv_dt;
            }
        }
    } else if kind == 1u {
        let e = box_entry(k, x, xn);
        let a = u32(e.x);
        if a < 3u {
            depth = abs(xn[a] - e.y);
            xn[a] = e.y;
            vn[a] = (e.y - x[a]) * step_u.inv_dt;
        }
    } else {
        let s = sdf_stop(k, xn);
        if s.w > 0.0 {
            depth = s.w;
            xn = s.xyz;
            vn = (xn - x) * step_u.inv_dt;
        }
    }
    return Stop(xn, vn, depth);
}

// `stop_of` in the frame of the pose in `slot` where it moves: the step relative to the body,
// and where it was stopped, the velocity back in the world and the step redone with it.
fn stop_in_frame(slot: u32, kind: u32, k: u32, x: vec3<f32>, xn: vec3<f32>, vn: vec3<f32>) -> Stop {
    if !pose_moves(slot) { return stop_of(kind, k, x, xn, vn); }
    let p = pose_of(slot);
    let vb = pose_velocity_at(p, x);
    let xl = pose_to_body(p, x);
    let vl = rotate_back(p, vn - vb);
    let s = stop_of(kind, k, xl, xl + step_u.dt * vl, vl);
    if s.depth > 0.0 {
        let v = rotate(p, s.vn) + vb;
        return Stop(x + step_u.dt * v, v, s.depth);
    }
    return Stop(xn, vn, 0.0);
}

// Puts particles that left the domain (a moving one in its frame at the step's end) back ½
// spacing inside it, removing the velocity component, relative to its walls, that carried them
// out (the twin of `CpuIisph::confine`).
@compute @workgroup_size(WG)
fn confine(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    var xn = x_new[i].xyz;
    var vn = v_new[i].xyz;
    // A moving domain's frame, the velocity relative to its walls, and a tolerance for the
    // rounding of the frame's way (`CpuIisph::confine`).
    let moves = pose_moves(0u);
    var domain: Pose;
    var vb = vec3<f32>(0.0);
    var tol = 0.0;
    if moves {
        domain = pose_of(0u);
        vb = pose_velocity_at(domain, xn);
        xn = pose_to_step_end(domain, xn, step_u.dt);
        vn = rotate_back(domain, vn - vb);
        tol = 1e-4 * 2.0 * params.particle_radius;
    }
    let lo = params.wall_min.xyz - vec3<f32>(tol);
    let hi = params.wall_max.xyz + vec3<f32>(tol);
    let inset = params.particle_radius + tol;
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
    if out && moves {
        xn = pose_from_step_end(domain, xn, step_u.dt);
        vn = rotate(domain, vn) + vb;
    }
    if out {
        x_new[i] = vec4<f32>(xn, 0.0);
        v_new[i] = vec4<f32>(vn, 0.0);
        atomicAdd(&info[INFO_ESCAPED], 1u);
    }
}
