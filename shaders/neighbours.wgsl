// Neighbours: the grid by counting sort, stable by (cell, particle id):
// count → multi-level scan → scatter → sort each cell's range by id → reorder.
// The sort reads the integration output (x_new, v_new, p_tmp, id_tmp) and writes the sorted
// state (x, v, p, id). The twin of `cpu/neighbours.rs` and `grid::Grid`.
//
// The scan: an exclusive prefix of the cell counts into cell_start (region 0 of `scan`).
// Level 0 reads the atomic counts; every level writes its exclusive prefix in place and each
// workgroup's total into the next level's region; `scan_add` then adds the scanned totals
// back, top level down. Integer sums: the result is exact and deterministic.

// Whether the sort drops particle i: at the end of a step (`StepUniform::exchange`), what
// entered a sink or left through an open face (`CpuIisph::exchange`). Dropped particles take
// no slot, so the sorted state ends at cell_start[cells], the live count.
fn leaves(i: u32) -> bool {
    return step_u.exchange != 0u && removed(x_new[i].xyz);
}

@compute @workgroup_size(WG)
fn count_cells(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count || leaves(i) { return; }
    let c = cell_linear(params, cell_coords(params, x_new[i].xyz));
    atomicAdd(&cell_count[c], 1u);
}

// Workgroups of this level (a split dispatch may launch a few more).
fn blocks() -> u32 {
    return (level.count + RED_WG - 1u) / RED_WG;
}

var<workgroup> lane: array<u32, RED_WG>;
var<workgroup> run_start: array<u32, SCAN_RUNS>;

// The block scan's runs: SCAN_RUNS invocations each scan SCAN_RUN consecutive values.
const SCAN_RUNS: u32 = 16u;
const SCAN_RUN: u32 = RED_WG / SCAN_RUNS;

// The exclusive prefix of `value` over the workgroup, in three barriers: each run is scanned
// in place by one invocation, invocation 0 scans the runs' totals, and each invocation adds its
// run's start. (A Hillis–Steele scan took 2 log2(RED_WG) + 1 barriers, which a CPU driver pays
// for in every SIMD chunk of the workgroup.) Integer sums: exact in any order.
fn block_scan(value: u32, t: u32) -> u32 {
    lane[t] = value;
    workgroupBarrier();
    if t < SCAN_RUNS {
        let first = t * SCAN_RUN;
        var running = 0u;
        for (var k = first; k < first + SCAN_RUN; k++) {
            running += lane[k];
            lane[k] = running;
        }
    }
    workgroupBarrier();
    if t == 0u {
        var start = 0u;
        for (var r = 0u; r < SCAN_RUNS; r++) {
            run_start[r] = start;
            start += lane[r * SCAN_RUN + SCAN_RUN - 1u];
        }
    }
    workgroupBarrier();
    // Inclusive prefix within the run plus the run's start; exclusive is that minus the value.
    return lane[t] + run_start[t / SCAN_RUN] - value;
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

// Needs cell_count zeroed after the scan: it serves as the per-cell cursor.
@compute @workgroup_size(WG)
fn scatter(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i >= params.fluid_count || leaves(i) { return; }
    let c = cell_linear(params, cell_coords(params, x_new[i].xyz));
    let slot = scan[c] + atomicAdd(&cell_count[c], 1u);
    order[slot] = i;
}

// The scatter's order inside a cell depends on thread timing; sorting each cell's short range
// by particle id (insertion sort, one thread per cell) makes it the CPU's (cell, id) order.
@compute @workgroup_size(WG)
fn sort_cells(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
              @builtin(local_invocation_id) lid: vec3<u32>) {
    let c = invocation(wid, nwg, lid, WG);
    if c >= params.grid_dims.w { return; }
    let a = scan[c];
    let b = scan[c + 1u];
    for (var k = a + 1u; k < b; k++) {
        let moving = order[k];
        let key = id_tmp[moving];
        var j = k;
        loop {
            if j <= a { break; }
            let before = order[j - 1u];
            if id_tmp[before] <= key { break; }
            order[j] = before;
            j -= 1u;
        }
        order[j] = moving;
    }
}

// A particle's height offsets (u − lo, hi − u) along up = −ĝ, u = x·up, lo and hi the
// domain's lowest and highest along up, clamped at 0 (the twin of `step_rules::height_offsets`).
fn height_offsets(x: vec3<f32>) -> vec2<f32> {
    let g = params.gravity.xyz;
    var up = vec3<f32>(0.0);
    if length(g) > 0.0 { up = -g / length(g); }
    let a = params.domain_min.xyz * up;
    let b = params.domain_max.xyz * up;
    let lo = min(a, b);
    let hi = max(a, b);
    let u = x.x * up.x + x.y * up.y + x.z * up.z;
    return vec2<f32>(max(u - (lo.x + lo.y + lo.z), 0.0), max((hi.x + hi.y + hi.z) - u, 0.0));
}

// Gathers the state into sorted order and reduces the speeds the next Δt needs.
@compute @workgroup_size(WG)
fn reorder(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_id) lid: vec3<u32>) {
    let k = invocation(wid, nwg, lid, WG);
    if k < params.fluid_count {
        let j = order[k];
        let xk = x_new[j];
        x[k] = xk;
        let vk = v_new[j];
        v[k] = vk;
        p[k] = p_tmp[j];
        id[k] = id_tmp[j];
        fold_max(0u, bitcast<u32>(length(vk.xyz)));
        fold_max(1u, bitcast<u32>(length(vk.xyz + step_u.dt * params.gravity.xyz)));
        let h = height_offsets(xk.xyz);
        fold_max(2u, bitcast<u32>(h.x));
        fold_max(3u, bitcast<u32>(h.y));
    }
    folds_done();
    flush_max(lid.x, 0u, INFO_SPEED);
    flush_max(lid.x, 1u, INFO_CFL_SPEED);
    flush_max(lid.x, 2u, INFO_HEIGHT_TOP);
    flush_max(lid.x, 3u, INFO_HEIGHT_BOTTOM);
}
