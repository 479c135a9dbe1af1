// Reductions of the state for the host's choices (the twin of `cpu/reduce.rs`): the mean
// pressure of the pressure time-step limit.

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
