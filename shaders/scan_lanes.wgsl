// The cell counts' exclusive prefix into cell_start (region 0 of `scan`), for a software
// adapter: the same integers as the multi-level scan of `neighbours.wgsl`, without its
// barriers. A CPU driver runs a workgroup's SIMD chunks one after another and suspends and
// resumes every chunk at each barrier, and runs every `if` body under a mask: the block scan's
// three barriers and its serial runs cost each chunk about as much as the whole workgroup's
// work, and made the scan of the double dam break's 46,656 cells 8 % of a step.
// Here a workgroup is one subgroup, a SIMD vector, and walks a block of SCAN_BLOCK counts a
// subgroup at a time, carrying the running sum as a uniform value; the subgroup's own prefix
// comes from `subgroupExclusiveAdd`. Three passes: each block's total (into the level's sums
// region), one subgroup's exclusive scan of the totals in place, and each block's prefix
// from its total's offset. Integer sums: exact in any order, so the result is the levels'.
// `level` is the multi-level scan's level 0 (count = cells + 1, sums = the totals' region).

const SCAN_BLOCK: u32 = 1024u;

fn scan_blocks_count() -> u32 {
    return (level.count + SCAN_BLOCK - 1u) / SCAN_BLOCK;
}

// The first and one past the last entry of block g.
fn block_cells(g: u32) -> vec2<u32> {
    let first = g * SCAN_BLOCK;
    return vec2<u32>(first, min(first + SCAN_BLOCK, level.count));
}

// Count of cell c, 0 at and past the grid's end (the +1 entry, whose prefix is the total).
fn cell_count_at(c: u32) -> u32 {
    if c < params.grid_dims.w { return atomicLoad(&cell_count[c]); }
    return 0u;
}

// The counts of block g, summed.
@compute @workgroup_size(SUBGROUP)
fn scan_block_sums(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                   @builtin(subgroup_invocation_id) lane: u32) {
    let g = group_index(wid, nwg);
    if g >= scan_blocks_count() { return; }
    let cells = block_cells(g);
    var total = 0u;
    for (var c = cells.x; c < cells.y; c += SUBGROUP) {
        total += subgroupAdd(cell_count_at(c + lane));
    }
    if lane == 0u { scan[level.sums + g] = total; }
}

// The block totals' exclusive prefix, in place (one workgroup).
@compute @workgroup_size(SUBGROUP)
fn scan_block_totals(@builtin(subgroup_invocation_id) lane: u32) {
    let blocks = scan_blocks_count();
    var running = 0u;
    for (var b = 0u; b < blocks; b += SUBGROUP) {
        let k = b + lane;
        var total = 0u;
        if k < blocks { total = scan[level.sums + k]; }
        let before = subgroupExclusiveAdd(total);
        if k < blocks { scan[level.sums + k] = running + before; }
        running += subgroupAdd(total);
    }
}

// Block g's exclusive prefix: its total's offset plus the counts before each cell in the block.
@compute @workgroup_size(SUBGROUP)
fn scan_block_prefix(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                     @builtin(subgroup_invocation_id) lane: u32) {
    let g = group_index(wid, nwg);
    if g >= scan_blocks_count() { return; }
    let cells = block_cells(g);
    var running = scan[level.sums + g];
    for (var c = cells.x; c < cells.y; c += SUBGROUP) {
        let value = cell_count_at(c + lane);
        let before = subgroupExclusiveAdd(value);
        if c + lane < cells.y { scan[level.offset + c + lane] = running + before; }
        running += subgroupAdd(value);
    }
}
