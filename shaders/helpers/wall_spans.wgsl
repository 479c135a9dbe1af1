// The wall samples' spans of a block's rows (see `spans.wgsl`). Needs `params` and `b_start`
// bound.

fn wall_span(block: Block, row: u32) -> vec2<u32> {
    let cells = row_cells(params, block, row);
    return vec2<u32>(b_start[cells.x], b_start[cells.y]);
}
