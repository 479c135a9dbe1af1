// Deterministic (sum, max) reductions in a fixed order, for the families that reduce (jacobi,
// reduce): each workgroup reduces its values into `partials`, then one workgroup folds the
// partials in a fixed order. Needs `params` and `partials` bound.

var<workgroup> red4: array<vec4<f32>, RED_WG>;

// Invocations that fold a run of RED_RUN consecutive values each, in the first of two levels.
const RED_LANES: u32 = 16u;
const RED_RUN: u32 = RED_WG / RED_LANES;

// The channels' fold: (Σ x, max y, Σ z, Σ w).
fn combine4(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(a.x + b.x, max(a.y, b.y), a.z + b.z, a.w + b.w);
}

// (Σ x, max y, Σ z, Σ w) over the workgroup, valid in invocation 0 (the only one that uses it).
// Two levels in a fixed order, so two barriers: RED_LANES invocations each fold a run of
// RED_RUN consecutive values in order, then invocation 0 folds the runs in order. A binary
// tree took log2(RED_WG) + 1 barriers, and a barrier is what a CPU driver such as lavapipe pays
// most for in a reduction (every SIMD chunk of the workgroup suspends and resumes). Each
// channel is added in the same order whatever the others hold. Call from uniform control flow.
fn reduce_workgroup4(t: u32, v: vec4<f32>) -> vec4<f32> {
    red4[t] = v;
    workgroupBarrier();
    if t < RED_LANES {
        let first = t * RED_RUN;
        var a = red4[first];
        for (var k = first + 1u; k < first + RED_RUN; k++) {
            a = combine4(a, red4[k]);
        }
        // Run t's result in slot t · RED_RUN, which only invocation t read.
        red4[first] = a;
    }
    workgroupBarrier();
    var total = vec4<f32>(0.0);
    if t == 0u {
        total = red4[0];
        for (var r = 1u; r < RED_LANES; r++) {
            total = combine4(total, red4[r * RED_RUN]);
        }
    }
    return total;
}

// (Σ sum, max biggest) over the workgroup, valid in invocation 0.
fn reduce_workgroup(t: u32, sum: f32, biggest: f32) -> vec2<f32> {
    return reduce_workgroup4(t, vec4<f32>(sum, biggest, 0.0, 0.0)).xy;
}

// Workgroups of a RED_WG-wide dispatch over the fluid.
fn fluid_groups() -> u32 {
    return (params.fluid_count + RED_WG - 1u) / RED_WG;
}

// Stores this workgroup's result (a split dispatch may launch a few workgroups more).
fn store_partial(t: u32, g: u32, total: vec2<f32>) {
    if t == 0u && g < fluid_groups() {
        partials[g] = total;
    }
}

// A four-channel workgroup result, as two partials (the buffer holds two per workgroup).
fn store_partial4(t: u32, g: u32, total: vec4<f32>) {
    if t == 0u && g < fluid_groups() {
        partials[2u * g] = total.xy;
        partials[2u * g + 1u] = total.zw;
    }
}

// Folds four-channel partials as `fold_partials` folds two.
fn fold_partials4(t: u32) -> vec4<f32> {
    var a = vec4<f32>(0.0);
    for (var g = t; g < fluid_groups(); g += RED_WG) {
        a = combine4(a, vec4<f32>(partials[2u * g], partials[2u * g + 1u]));
    }
    return reduce_workgroup4(t, a);
}

// Folds the partials: invocation t adds partials t, t + RED_WG, … in order, then the tree.
fn fold_partials(t: u32) -> vec2<f32> {
    var sum = 0.0;
    var biggest = 0.0;
    for (var g = t; g < fluid_groups(); g += RED_WG) {
        let part = partials[g];
        sum += part.x;
        biggest = max(biggest, part.y);
    }
    return reduce_workgroup(t, sum, biggest);
}
