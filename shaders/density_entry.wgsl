// The density pass with each invocation walking its own cells (`density_at`).
@compute @workgroup_size(WG)
fn density(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i < params.fluid_count { fold_add(0u, density_at(i)); }
    folds_done();
    flush_add(lid.x, 0u, INFO_INTERIOR);
    flush_add(lid.x, 1u, INFO_LIST_OVERFLOWS);
}
