// Emitters, sinks and open faces (`flows`: the rows of `Flows::device_rows`): whether the sort
// drops a particle at the end of a step, and which nozzle's inflow region holds a position.
// The twins of `Flows::removes` and `Flows::inflow`, in the same arithmetic. Included by
// neighbours and integrate.

const NO_NOZZLE: u32 = 0xffffffffu;

fn sink_count() -> u32 { return bitcast<u32>(flows[0].x); }
fn nozzle_count() -> u32 { return bitcast<u32>(flows[0].y); }
fn open_face(k: u32) -> bool { return ((bitcast<u32>(flows[0].z) >> k) & 1u) != 0u; }
fn flow_spacing() -> f32 { return flows[0].w; }

// Row r of nozzle k (0: centre and speed, 1: normal and 1 for a disc, 2 and 3: an in-plane
// axis and the half extent along it).
fn nozzle_row(k: u32, r: u32) -> vec4<f32> {
    return flows[1u + 2u * sink_count() + 4u * k + r];
}

// Whether fluid at x leaves the run: beyond an open face's plane, or inside a sink.
fn removed(x: vec3<f32>) -> bool {
    let lo = params.domain_min.xyz;
    let hi = params.domain_max.xyz;
    for (var a = 0u; a < 3u; a++) {
        if (open_face(2u * a) && x[a] < lo[a]) || (open_face(2u * a + 1u) && x[a] > hi[a]) {
            return true;
        }
    }
    for (var k = 0u; k < sink_count(); k++) {
        if all(x >= flows[1u + 2u * k].xyz) && all(x <= flows[2u + 2u * k].xyz) { return true; }
    }
    return false;
}

fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

// The first nozzle whose inflow region holds x (within its face, half a spacing to spare, and
// from half a spacing behind its plane to INFLOW_LAYERS spacings ahead), or NO_NOZZLE.
fn inflow(x: vec3<f32>) -> u32 {
    let d = flow_spacing();
    let m = 0.5 * d;
    for (var k = 0u; k < nozzle_count(); k++) {
        let r = x - nozzle_row(k, 0u).xyz;
        let along = dot3(r, nozzle_row(k, 1u).xyz);
        if !(along >= -0.5 * d && along < INFLOW_LAYERS * d) { continue; }
        let u = nozzle_row(k, 2u);
        let w = nozzle_row(k, 3u);
        let a = dot3(r, u.xyz);
        let b = dot3(r, w.xyz);
        var inside = false;
        if nozzle_row(k, 1u).w > 0.0 {
            inside = a * a + b * b <= (u.w + m) * (u.w + m);
        } else {
            inside = abs(a) <= u.w + m && abs(b) <= w.w + m;
        }
        if inside { return k; }
    }
    return NO_NOZZLE;
}

// The prescribed velocity u n of nozzle k.
fn nozzle_velocity(k: u32) -> vec3<f32> {
    return nozzle_row(k, 0u).w * nozzle_row(k, 1u).xyz;
}
