// The obstacles' boxes for the wall contact (`obstacles`: lower and upper corner per box, in
// scene order; one empty box when the scene has none). Included by predict and integrate.

fn obstacle_count() -> u32 {
    return arrayLength(&obstacles) / 2u;
}

// Where a step from x (outside box k or on its surface) to xn enters the box's interior: the
// axis it crosses last (slab entry) in .x, or 3 when xn is not inside or x already was; the
// face's coordinate in .y. The crossing fractions |face − x| / |xn − x| are compared
// cross-multiplied, without a division. The twin of `cpu::integrate::box_entry`, in the same
// arithmetic.
fn box_entry(k: u32, x: vec3<f32>, xn: vec3<f32>) -> vec2<f32> {
    let lo = obstacles[2u * k].xyz;
    let hi = obstacles[2u * k + 1u].xyz;
    let xn_in = all(xn > lo) && all(xn < hi);
    let x_in = all(x > lo) && all(x < hi);
    var axis = 3u;
    var face = 0.0;
    if !xn_in || x_in { return vec2<f32>(3.0, 0.0); }
    var best_gap = 0.0;
    var best_step = 0.0;
    for (var a = 0u; a < 3u; a++) {
        var f = 0.0;
        if x[a] <= lo[a] { f = lo[a]; }
        else if x[a] >= hi[a] { f = hi[a]; }
        else { continue; }
        let gap = abs(f - x[a]);
        let step = abs(xn[a] - x[a]);
        if axis == 3u || gap * best_step > best_gap * step {
            axis = a;
            face = f;
            best_gap = gap;
            best_step = step;
        }
    }
    return vec2<f32>(f32(axis), face);
}
