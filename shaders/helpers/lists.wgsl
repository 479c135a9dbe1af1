// Reading the neighbour lists that `density` (fluid → fluid, fluid → wall) and
// `boundary_weights` (wall → fluid) build once per step from the cell walk, in the walk's order:
// a pass that iterates a list adds the same terms in the same order as one that walks the cells.
// Row 0 of a list holds the count (or LIST_OVERFLOW), rows 1.. the indices, strided by the item
// count. Include only with the lists the family binds: this file with `list_ff` (and
// `list_fw`), `wall_lists.wgsl` with `list_wf`.
// The lists of fluid indices are read two entries at a time (`fluid_pair`, `sample_pair`): with
// HALVES one load brings both. A CPU driver loads a word lane by lane: in a gather
// microbenchmark the index was a quarter of a pair's time (`BENCHMARKS.md`).

// Entries t and t + 1 (t odd) of particle i's fluid list; entry t + 1 means something only
// when t is below the count.
fn fluid_pair(i: u32, t: u32) -> vec2<u32> {
    let n = params.fluid_count;
    if HALVES {
        let w = list_ff[(t + 1u) / 2u * n + i];
        return vec2<u32>(w & 0xffffu, w >> 16u);
    }
    return vec2<u32>(list_ff[t * n + i], list_ff[min(t + 1u, LIST_FF) * n + i]);
}
