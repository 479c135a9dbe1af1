// Multi-level exclusive scan of the cell counts into cell_start (region 0 of `scan`).
// Level 0 reads the atomic counts; every level writes its exclusive prefix in place and each
// workgroup's total into the next level's region; `scan_add` then adds the scanned totals
// back, top level down. Integer sums: the result is exact and deterministic.

// Workgroups of this level (a split dispatch may launch a few more).
fn blocks() -> u32 {
    return (level.count + RED_WG - 1u) / RED_WG;
}

var<workgroup> lane: array<u32, RED_WG>;

fn block_scan(value: u32, t: u32) -> u32 {
    lane[t] = value;
    workgroupBarrier();
    for (var stride = 1u; stride < RED_WG; stride = stride << 1u) {
        var add = 0u;
        if t >= stride { add = lane[t - stride]; }
        workgroupBarrier();
        lane[t] = lane[t] + add;
        workgroupBarrier();
    }
    // Inclusive prefix in lane[t]; exclusive is that minus the value.
    return lane[t] - value;
}

@compute @workgroup_size(RED_WG)
fn scan_counts(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, RED_WG);
    var value = 0u;
    if i < params.grid_dims.w { value = atomicLoad(&cell_count[i]); }
    let prefix = block_scan(value, lid.x);
    if i < level.count { scan[level.offset + i] = prefix; }
    let g = group_index(wid, nwg);
    if lid.x == RED_WG - 1u && g < blocks() { scan[level.sums + g] = prefix + value; }
}

@compute @workgroup_size(RED_WG)
fn scan_level(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
              @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, RED_WG);
    var value = 0u;
    if i < level.count { value = scan[level.offset + i]; }
    let prefix = block_scan(value, lid.x);
    if i < level.count { scan[level.offset + i] = prefix; }
    let g = group_index(wid, nwg);
    if lid.x == RED_WG - 1u && g < blocks() { scan[level.sums + g] = prefix + value; }
}

@compute @workgroup_size(RED_WG)
fn scan_add(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
            @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, RED_WG);
    if i < level.count {
        scan[level.offset + i] += scan[level.sums + group_index(wid, nwg)];
    }
}
