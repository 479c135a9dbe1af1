// The fluid's pull on the floating bodies (the twin of `CpuIisph::float_bodies` and
// `CpuIisph::viscous_drag`): per fluid particle and per body, the reaction to what the body's
// samples did to it, which the host sums in f64 (`gpu/bodies.rs`). `b_owner` names each
// sample's body (NOT_FLOATING for the others), `body_centres` each body's centre of mass;
// `body_parts` and `body_drag` hold two rows per particle and body, at (k · capacity + i) · 2.

const NOT_FLOATING: u32 = 0xffffffffu;

fn body_count() -> u32 {
    return arrayLength(&body_centres);
}

fn body_slot(k: u32, i: u32) -> u32 {
    let capacity = arrayLength(&body_parts) / (2u * body_count());
    return 2u * (k * capacity + i);
}

// The sample at position t ≥ 1 of i's wall list. (Where the list overflowed, the passes walk
// the cells instead.)
fn wall_neighbour(i: u32, t: u32) -> u32 {
    return list_fw[t * params.fluid_count + i];
}

// Σ_b∈k m Ψ (p_i/ρ_i² + p_b/ρ0²) ∇W_ib and Σ (x_b − c_k) × it, for each body k.
@compute @workgroup_size(WG)
fn body_forces(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    let kernel = kernel_of(params);
    let h2 = kernel.h * kernel.h;
    let xi = x[i].xyz;
    let rho_i = rho[i];
    let qi = p[i] / (rho_i * rho_i);
    let inv_rho0_2 = 1.0 / (params.rest_density * params.rest_density);
    let c = params.particle_mass * params.boundary_psi;
    let walls = list_fw[i];
    let block = block_near(params, xi);
    for (var k = 0u; k < body_count(); k++) {
        let centre = body_centres[k].xyz;
        var force = vec3<f32>(0.0);
        var torque = vec3<f32>(0.0);
        if walls != LIST_OVERFLOW {
            for (var t = 1u; t <= walls; t++) {
                let b = wall_neighbour(i, t);
                if b_owner[b] != k { continue; }
                let xb = b_x_pressure[b];
                let d = xi - xb.xyz;
                let f = c * (qi + xb.w * inv_rho0_2) * (d * kernel_grad_factor(kernel, sqrt(dot(d, d))));
                force += f;
                torque += cross(xb.xyz - centre, f);
            }
        } else {
            for (var row = 0u; row < block_rows(block); row++) {
                let span = wall_span(block, row);
                for (var b = span.x; b < span.y; b++) {
                    let xb = b_x_pressure[b];
                    let d = xi - xb.xyz;
                    if dot(d, d) >= h2 || b_owner[b] != k { continue; }
                    let f = c * (qi + xb.w * inv_rho0_2) * (d * kernel_grad_factor(kernel, sqrt(dot(d, d))));
                    force += f;
                    torque += cross(xb.xyz - centre, f);
                }
            }
        }
        let s = body_slot(k, i);
        body_parts[s] = vec4<f32>(force, 0.0);
        body_parts[s + 1u] = vec4<f32>(torque, 0.0);
    }
}

// One viscosity substep's no-slip reaction on each body, from the velocities the substep
// starts from: the fluid particle gains m h F ν Ψ/ρ0 (v_ib·x_ib)/(|x_ib|² + 0.01 h²) ∇W_ib, so
// the body loses as much (impulse, and its moment about the centre), added up over the step.
fn add_drag(i: u32, vi: vec3<f32>, nu_i: f32) {
    let kernel = kernel_of(params);
    let h2 = kernel.h * kernel.h;
    let eps = 0.01 * h2;
    let xi = x[i].xyz;
    // With the eddy viscosity the particle's own ν_i, as the fluid's substep takes it.
    let nu = select(params.viscosity, nu_i, params.eddy_length2 > 0.0);
    let c = params.particle_mass * step_u.sub_dt * params.laplacian_factor * nu
        * params.boundary_psi / params.rest_density;
    let walls = list_fw[i];
    let block = block_near(params, xi);
    for (var k = 0u; k < body_count(); k++) {
        let centre = body_centres[k].xyz;
        var impulse = vec3<f32>(0.0);
        var moment = vec3<f32>(0.0);
        if walls != LIST_OVERFLOW {
            for (var t = 1u; t <= walls; t++) {
                let b = wall_neighbour(i, t);
                if b_owner[b] != k { continue; }
                let xb = b_x[b].xyz;
                let d = xi - xb;
                let r2 = dot(d, d);
                let push = c * (dot(vi - b_v[b].xyz, d) / (r2 + eps)) * (d * kernel_grad_factor(kernel, sqrt(r2)));
                impulse -= push;
                moment -= cross(xb - centre, push);
            }
        } else {
            for (var row = 0u; row < block_rows(block); row++) {
                let span = wall_span(block, row);
                for (var b = span.x; b < span.y; b++) {
                    let xb = b_x[b].xyz;
                    let d = xi - xb;
                    let r2 = dot(d, d);
                    if r2 >= h2 || b_owner[b] != k { continue; }
                    let push = c * (dot(vi - b_v[b].xyz, d) / (r2 + eps)) * (d * kernel_grad_factor(kernel, sqrt(r2)));
                    impulse -= push;
                    moment -= cross(xb - centre, push);
                }
            }
        }
        let s = body_slot(k, i);
        body_drag[s] += vec4<f32>(impulse, 0.0);
        body_drag[s + 1u] += vec4<f32>(moment, 0.0);
    }
}

// Before a substep that reads v_star, and before one that reads v_tmp.
@compute @workgroup_size(WG)
fn body_drag_star(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                  @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    add_drag(i, v_star[i].xyz, v_star[i].w);
}

@compute @workgroup_size(WG)
fn body_drag_tmp(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                 @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count { return; }
    add_drag(i, v_tmp[i].xyz, v_tmp[i].w);
}

// The rows summed over the fluid on the device, in a fixed order: `body_sums` holds the totals
// first (four rows per body: force, torque, impulse, moment), then the partials of each
// workgroup of RED_WG particles, row by row (`gpu/bodies.rs` reads the totals alone).
var<workgroup> body_red: array<vec4<f32>, RED_WG>;
const BODY_LANES: u32 = 16u;
const BODY_RUN: u32 = RED_WG / BODY_LANES;

// Σ v over the workgroup, valid in invocation 0: BODY_LANES runs of BODY_RUN values added in
// order, then the runs in order (as `reduce_workgroup4`). Call from uniform control flow.
fn body_workgroup_sum(t: u32, v: vec4<f32>) -> vec4<f32> {
    body_red[t] = v;
    workgroupBarrier();
    if t < BODY_LANES {
        let first = t * BODY_RUN;
        var a = body_red[first];
        for (var k = first + 1u; k < first + BODY_RUN; k++) {
            a += body_red[k];
        }
        body_red[first] = a;
    }
    workgroupBarrier();
    var total = vec4<f32>(0.0);
    if t == 0u {
        total = body_red[0];
        for (var r = 1u; r < BODY_LANES; r++) {
            total += body_red[r * BODY_RUN];
        }
    }
    workgroupBarrier();
    return total;
}

fn body_groups() -> u32 {
    return (params.fluid_count + RED_WG - 1u) / RED_WG;
}

// Row r (0 force, 1 torque, 2 impulse, 3 moment) of particle i for body k.
fn body_row(k: u32, i: u32, r: u32) -> vec4<f32> {
    let s = body_slot(k, i);
    if r < 2u { return body_parts[s + r]; }
    return body_drag[s + r - 2u];
}

@compute @workgroup_size(RED_WG)
fn body_partials(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                 @builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let g = group_index(wid, nwg);
    let i = invocation(wid, nwg, lid, RED_WG);
    let groups = body_groups();
    let rows = 4u * body_count();
    for (var q = 0u; q < rows; q++) {
        var v = vec4<f32>(0.0);
        if i < params.fluid_count { v = body_row(q / 4u, i, q % 4u); }
        let total = body_workgroup_sum(t, v);
        if t == 0u && g < groups { body_sums[rows + q * groups + g] = total; }
    }
}

@compute @workgroup_size(RED_WG)
fn body_fold(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let groups = body_groups();
    let rows = 4u * body_count();
    for (var q = 0u; q < rows; q++) {
        var a = vec4<f32>(0.0);
        for (var g = t; g < groups; g += RED_WG) { a += body_sums[rows + q * groups + g]; }
        let total = body_workgroup_sum(t, a);
        if t == 0u { body_sums[q] = total; }
    }
}
