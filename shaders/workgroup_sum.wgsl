// Deterministic (sum, max) reductions in fixed trees, for the families that reduce (density,
// jacobi, reduce): each workgroup reduces its values into `partials`, then one workgroup folds
// the partials in a fixed order. Needs `params` and `partials` bound.

var<workgroup> red_sum: array<f32, RED_WG>;
var<workgroup> red_max: array<f32, RED_WG>;

// (Σ sum, max biggest) over the workgroup, returned to every invocation. Call from uniform
// control flow.
fn reduce_workgroup(t: u32, sum: f32, biggest: f32) -> vec2<f32> {
    red_sum[t] = sum;
    red_max[t] = biggest;
    for (var stride = RED_WG / 2u; stride > 0u; stride = stride >> 1u) {
        workgroupBarrier();
        if t < stride {
            red_sum[t] = red_sum[t] + red_sum[t + stride];
            red_max[t] = max(red_max[t], red_max[t + stride]);
        }
    }
    workgroupBarrier();
    return vec2<f32>(red_sum[0], red_max[0]);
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
