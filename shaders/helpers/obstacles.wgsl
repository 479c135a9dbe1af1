// The obstacles' boxes for the wall contact (`obstacles`: lower and upper corner per box, in
// scene order; one empty box when the scene has none). Included by predict and integrate.

fn obstacle_count() -> u32 {
    return arrayLength(&obstacles) / 2u;
}

// Whether x lies inside box k (not on its surface), as `CpuIisph::shift` asks.
fn inside_box(k: u32, x: vec3<f32>) -> bool {
    return all(x > obstacles[2u * k].xyz) && all(x < obstacles[2u * k + 1u].xyz);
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

// The mesh obstacles' signed distance fields (`sdf`, the twin of `geometry::SdfGrid`), φ > 0 on
// the fluid's side: word 0 the count; 8 words per field (origin x, y, z and the cell as f32
// bits, the nodes nx, ny, nz, the word of its first value); then the values as f32 bits, x
// fastest.
fn sdf_count() -> u32 {
    return sdf[0];
}

fn sdf_node(base: u32, nx: u32, ny: u32, i: vec3<u32>, dx: u32, dy: u32, dz: u32) -> f32 {
    return bitcast<f32>(sdf[base + (i.x + dx) + nx * ((i.y + dy) + ny * (i.z + dz))]);
}

// φ at x (.x), trilinear between nodes (outside the grid, its nearest boundary point's), and
// the trilinear field's gradient (.yzw). The twin of `SdfGrid::sample`, in the same order.
fn sdf_sample(k: u32, x: vec3<f32>) -> vec4<f32> {
    let h = 1u + 8u * k;
    let origin = vec3<f32>(bitcast<f32>(sdf[h]), bitcast<f32>(sdf[h + 1u]), bitcast<f32>(sdf[h + 2u]));
    let cell = bitcast<f32>(sdf[h + 3u]);
    let nx = sdf[h + 4u];
    let ny = sdf[h + 5u];
    let nz = sdf[h + 6u];
    let base = sdf[h + 7u];
    let top = vec3<f32>(f32(nx - 1u), f32(ny - 1u), f32(nz - 1u));
    let q = clamp((x - origin) / cell, vec3<f32>(0.0), top);
    let fi = max(min(floor(q), top - vec3<f32>(1.0)), vec3<f32>(0.0));
    let f = q - fi;
    let i = vec3<u32>(fi);
    let c000 = sdf_node(base, nx, ny, i, 0u, 0u, 0u);
    let c100 = sdf_node(base, nx, ny, i, 1u, 0u, 0u);
    let c010 = sdf_node(base, nx, ny, i, 0u, 1u, 0u);
    let c110 = sdf_node(base, nx, ny, i, 1u, 1u, 0u);
    let c001 = sdf_node(base, nx, ny, i, 0u, 0u, 1u);
    let c101 = sdf_node(base, nx, ny, i, 1u, 0u, 1u);
    let c011 = sdf_node(base, nx, ny, i, 0u, 1u, 1u);
    let c111 = sdf_node(base, nx, ny, i, 1u, 1u, 1u);
    let c00 = c000 + f.x * (c100 - c000);
    let c10 = c010 + f.x * (c110 - c010);
    let c01 = c001 + f.x * (c101 - c001);
    let c11 = c011 + f.x * (c111 - c011);
    let c0 = c00 + f.y * (c10 - c00);
    let c1 = c01 + f.y * (c11 - c01);
    let phi = c0 + f.z * (c1 - c0);
    let dx0 = (c100 - c000) + f.y * ((c110 - c010) - (c100 - c000));
    let dx1 = (c101 - c001) + f.y * ((c111 - c011) - (c101 - c001));
    let gx = dx0 + f.z * (dx1 - dx0);
    let gy = (c10 - c00) + f.z * ((c11 - c01) - (c10 - c00));
    let gz = c1 - c0;
    return vec4<f32>(phi, vec3<f32>(gx, gy, gz) / cell);
}

// The v* contact with field k before the solve (the twin of `SdfGrid::contact_velocity`): a v*
// whose step from x would end in the solid keeps only the normal speed that brings it onto
// the surface.
fn sdf_contact_velocity(k: u32, v: vec3<f32>, x: vec3<f32>, dt: f32, inv_dt: f32) -> vec3<f32> {
    if sdf_sample(k, x + dt * v).x >= 0.0 { return v; }
    let s = sdf_sample(k, x);
    let len = length(s.yzw);
    if !(len > 0.0) { return v; }
    let n = s.yzw / len;
    let vn = dot(v, n);
    let limit = -max(s.x, 0.0) * inv_dt;
    if vn < limit { return v + (limit - vn) * n; }
    return v;
}

// After the solve (the twin of `SdfGrid::stop`): a step ending at xn in the solid of field k
// moves along ∇φ onto the surface. Returns the new end (.xyz) and how deep it was (.w, 0
// when it was not in the solid).
fn sdf_stop(k: u32, xn: vec3<f32>) -> vec4<f32> {
    let s = sdf_sample(k, xn);
    let len = length(s.yzw);
    if s.x >= 0.0 || !(len > 0.0) { return vec4<f32>(xn, 0.0); }
    return vec4<f32>(xn - (s.x / len) * s.yzw, -s.x);
}
