// The density pass with a subgroup's invocations walking their cells together. On a device that
// runs a subgroup as one SIMD vector (lavapipe), a load whose address differs between lanes is a
// loop over the lanes, and it dominates a walk that loads every candidate's position. Here each
// lane loads one candidate of a tile of TILE (the subgroup's size), and the tile's positions
// reach every lane by broadcast, so each position is loaded once per subgroup rather than once
// per invocation that tests it.
//
// The lanes whose particles' cells share a row (y, z) walk together: the union of their rows'
// cell spans, row by row in the order of `density_at`, slots ascending. Each lane takes only the
// candidates in its own span with r < h, so it adds the same terms in the same order as its own
// walk would (`tests/gpu_parity.rs` checks the two bit for bit). Lanes of other rows, and lanes
// past the fluid, load and broadcast with the others and take nothing. `fluid_tile` and
// `wall_tile` (with TILE) are generated for the subgroup size (`gpu/shaders.rs`): a broadcast
// names its lane by a constant.

// What the candidate tests of a walk need of the lane's own particle and row.
struct TileLane {
    i: u32,
    xi: vec3<f32>,
    // The kernel and h², read once rather than per candidate.
    kernel: Kernel,
    h2: f32,
    // Whether the lane's particle walks the current group's rows.
    member: bool,
    // The lane's own slots [lo, hi) of the current row.
    lo: u32,
    hi: u32,
}

var<private> tile: TileLane;

const NO_ROW: u32 = 0xffffffffu;

// Fluid candidate k (at x_k, from the tile's lane t) of the lane's particle: its terms added
// where it is a neighbour (adding 0 elsewhere leaves a sum's bits as they were), and bit t set
// in the result. The neighbour's list entry comes after the tile (`fluid_list`): on a device
// that runs a branch under a mask over both sides, a store per candidate would cost a store loop
// over the lanes per candidate, where the tile's hits need one per hit.
fn fluid_candidate(k: u32, xk: vec3<f32>, t: u32) -> u32 {
    let d = tile.xi - xk;
    let r2 = dot(d, d);
    let hit = tile.member && k >= tile.lo && k < tile.hi && r2 < tile.h2 && k != tile.i;
    let terms = density_terms(tile.kernel, d, r2);
    sums.fluid += select(0.0, terms.x, hit);
    sums.moment -= select(0.0, terms.y, hit);
    return select(0u, 1u << t, hit);
}

// Wall candidate k (at x_k, from the tile's lane t) of the lane's particle, as `fluid_candidate`.
fn wall_candidate(k: u32, xk: vec3<f32>, t: u32) -> u32 {
    let d = tile.xi - xk;
    let r2 = dot(d, d);
    let hit = tile.member && k >= tile.lo && k < tile.hi && r2 < tile.h2;
    let terms = density_terms(tile.kernel, d, r2);
    sums.boundary += select(0.0, terms.x, hit);
    sums.moment -= select(0.0, terms.y, hit);
    return select(0u, 1u << t, hit);
}

// The lowest set bit of a tile's hit mask, cleared from it.
fn take_hit(hits: ptr<function, u32>) -> u32 {
    let t = firstTrailingBit(*hits);
    *hits &= *hits - 1u;
    return t;
}

// The list entries of a tile's fluid hits (bit t: slot base + t), in slot order.
fn fluid_list(base: u32, hits: u32) {
    var m = hits;
    while m != 0u { list_fluid(tile.i, base + take_hit(&m)); }
}

// The list entries of a tile's wall hits, as `fluid_list`.
fn wall_list(base: u32, hits: u32) {
    var m = hits;
    while m != 0u { list_wall(tile.i, base + take_hit(&m)); }
}

// The rows (y, z) of the block around the group's row `key` (= y + dims.y z), clamped to the grid.
fn group_rows(key: u32) -> Block {
    let dims = params.grid_dims.xyz;
    let c = vec3<u32>(0u, key % dims.y, key / dims.y);
    let lo = select(c - vec3<u32>(1u), vec3<u32>(0u), c == vec3<u32>(0u));
    let hi = min(c + vec3<u32>(1u), dims - vec3<u32>(1u));
    return Block(lo, hi, vec3<f32>(0.0), 0.0);
}

// One row (y, z) of the group's walk: the lane's own cells of it [own.x, own.y) and whether it
// takes them (a member with cells in reach), and the union of the members' cells [first, end),
// first = NO_ROW when no member reaches the row. Call from subgroup-uniform control flow.
struct RowUnion {
    own: vec2<u32>,
    take: bool,
    first: u32,
    end: u32,
}

fn row_union(block: Block, y: u32, z: u32) -> RowUnion {
    let own = row_cells_at(params, block, y, z);
    let take = tile.member && own.y > own.x;
    let first = subgroupMin(select(NO_ROW, own.x, take));
    let end = subgroupMax(select(0u, own.y, take));
    return RowUnion(own, take, first, end);
}

// ρ_i, the lists and the moment of the lane's particle i (any lane calls it, past the fluid
// too, from subgroup-uniform control flow); 1 when it is interior.
fn density_tiled_at(i: u32, lane: u32) -> u32 {
    let n = params.fluid_count;
    let live = i < n;
    let xi = x[min(i, n - 1u)].xyz;
    let block = block_near(params, xi);
    let c = cell_coords(params, xi);
    let row = c.y + params.grid_dims.y * c.z;
    let kernel = kernel_of(params);
    tile = TileLane(i, xi, kernel, kernel.h * kernel.h, false, 0u, 0u);
    sums = DensitySums();
    var pending = live;
    loop {
        let next = subgroupMin(select(NO_ROW, row, pending));
        if next == NO_ROW { break; }
        tile.member = pending && row == next;
        pending = pending && !tile.member;
        let rows = group_rows(next);
        for (var z = rows.lo.z; z <= rows.hi.z; z++) {
            for (var y = rows.lo.y; y <= rows.hi.y; y++) {
                let u = row_union(block, y, z);
                if u.first == NO_ROW { continue; }
                tile.lo = select(0u, scan[u.own.x], u.take);
                tile.hi = select(0u, scan[u.own.y], u.take);
                let stop = scan[u.end];
                for (var base = scan[u.first]; base < stop; base += TILE) {
                    fluid_tile(base, x[min(base + lane, stop - 1u)].xyz);
                }
            }
        }
        for (var z = rows.lo.z; z <= rows.hi.z; z++) {
            for (var y = rows.lo.y; y <= rows.hi.y; y++) {
                let u = row_union(block, y, z);
                if u.first == NO_ROW { continue; }
                tile.lo = select(0u, b_start[u.own.x], u.take);
                tile.hi = select(0u, b_start[u.own.y], u.take);
                let stop = b_start[u.end];
                for (var base = b_start[u.first]; base < stop; base += TILE) {
                    wall_tile(base, b_x[min(base + lane, stop - 1u)].xyz);
                }
            }
        }
    }
    if !live { return 0u; }
    return store_density(i);
}

@compute @workgroup_size(WG)
fn density(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_id) lid: vec3<u32>,
           @builtin(subgroup_invocation_id) lane: u32, @builtin(subgroup_size) size: u32) {
    let i = invocation(wid, nwg, lid, WG);
    var interior = 0u;
    if size == TILE {
        interior = density_tiled_at(i, lane);
    } else if i < params.fluid_count {
        // A subgroup of another size than the tiles were generated for walks lane by lane.
        interior = density_at(i);
    }
    if i < params.fluid_count { fold_add(0u, interior); }
    folds_done();
    flush_add(lid.x, 0u, INFO_INTERIOR);
    flush_add(lid.x, 1u, INFO_LIST_OVERFLOWS);
}
