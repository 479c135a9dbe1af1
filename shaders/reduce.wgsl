// Reductions of the state after density, for the host's choices (the twin of `cpu/reduce.rs`
// and of the compression and gradient-moment sums of `cpu/density.rs`), in one pass: the
// compression's mean and maximum, the interior particles' gradient moments' sum (the cubic
// spline's next gradient scale) and the mean pressure (the pressure time-step limit). Each
// channel is added in the order a reduction of its own would take.

// Per workgroup: (Σ max(ρ_i/ρ0 − 1, 0), its largest, Σ of the moments `density` left in
// `grad_moment`, Σ p_i), into `partials`.
@compute @workgroup_size(RED_WG)
fn state_sums(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
              @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, RED_WG);
    var v = vec4<f32>(0.0);
    if i < params.fluid_count {
        let e = max(rho[i] / params.rest_density - 1.0, 0.0);
        v = vec4<f32>(e, e, grad_moment[i], p[i]);
    }
    let total = reduce_workgroup4(lid.x, v);
    store_partial4(lid.x, group_index(wid, nwg), total);
}

// The sums into `info` (the mean pressure for IISPH only, whose time step it limits).
@compute @workgroup_size(RED_WG)
fn reduce_state(@builtin(local_invocation_id) lid: vec3<u32>) {
    let total = fold_partials4(lid.x);
    if lid.x == 0u {
        // No fluid (a scene that has not poured yet) has no compression, as on the CPU.
        let n = f32(max(params.fluid_count, 1u));
        atomicStore(&info[INFO_COMPRESSION_MEAN], bitcast<u32>(total.x / n));
        atomicStore(&info[INFO_COMPRESSION_MAX], bitcast<u32>(total.y));
        atomicStore(&info[INFO_MOMENT_SUM], bitcast<u32>(total.z));
        if params.method == 0u {
            atomicStore(&info[INFO_PRESSURE_SUM], bitcast<u32>(total.w));
        }
    }
}
