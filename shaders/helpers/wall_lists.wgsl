// The wall → fluid lists (see `lists.wgsl`), for the families that bind `list_wf`.

// Entries t and t + 1 (t odd) of wall sample s's fluid list; entry t + 1 means something only
// when t is below the count.
fn sample_pair(s: u32, t: u32) -> vec2<u32> {
    let nb = params.boundary_count;
    if HALVES {
        let w = list_wf[(t + 1u) / 2u * nb + s];
        return vec2<u32>(w & 0xffffu, w >> 16u);
    }
    return vec2<u32>(list_wf[t * nb + s], list_wf[min(t + 1u, LIST_WF) * nb + s]);
}
