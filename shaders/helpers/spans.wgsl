// The neighbour spans of a block of cells (`block_near`): for row r, the sorted slots of the
// fluid (`fluid_span`, here) or of the wall samples (`wall_span`, `wall_spans.wgsl`) in that
// row's cells, as [x, y).
// Every neighbour loop is
//     for (var row = 0u; row < block_rows(block); row++) {
//         let span = fluid_span(block, row);
//         for (var k = span.x; k < span.y; k++) { … }
//     }
// Needs `params` and `scan` (the fluid's cell starts, region 0) bound.

fn fluid_span(block: Block, row: u32) -> vec2<u32> {
    let cells = row_cells(params, block, row);
    return vec2<u32>(scan[cells.x], scan[cells.y]);
}
