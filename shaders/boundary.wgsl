// The boundary samples (the twin of `cpu/boundary.rs`): their constant sums for a step with
// their wall → fluid lists, and the pressure extrapolated from the fluid over those lists, once
// per Jacobi iteration and once when the solve ends.

// The active sample of this invocation of an indirect dispatch, or none.
fn active_sample(wid: vec3<u32>, nwg: vec3<u32>, lid: vec3<u32>) -> u32 {
    let t = invocation(wid, nwg, lid, WG);
    if t >= atomicLoad(&active_count[0]) { return NO_SAMPLE; }
    return active_samples[t];
}

const NO_SAMPLE: u32 = 0xffffffffu;

// Per active sample: Σ_f W_bf and Σ_f ρ_f g·(x_b − x_f) W_bf (constant within a step). The other
// samples' sums, lists and p_b are never read: only samples in a fluid particle's wall list are.
@compute @workgroup_size(WG)
fn boundary_weights(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                    @builtin(local_invocation_id) lid: vec3<u32>) {
    let s = active_sample(wid, nwg, lid);
    if s == NO_SAMPLE { return; }
    let kernel = kernel_of(params);
    let h2 = kernel.h * kernel.h;
    let xb = b_x[s].xyz;
    let g = params.gravity.xyz;
    let block = block_near(params, xb);
    let nb = params.boundary_count;
    var weight = 0.0;
    var hydro = 0.0;
    var fluid_neighbours = 0u;
    var half = 0u;
    for (var row = 0u; row < block_rows(block); row++) {
        let span = fluid_span(block, row);
        for (var k = span.x; k < span.y; k++) {
            let d = xb - x[k].xyz;
            let r2 = dot(d, d);
            if r2 < h2 {
                let w = kernel_w(kernel, sqrt(r2));
                weight += w;
                hydro += rho[k] * dot(g, d) * w;
                fluid_neighbours += 1u;
                if fluid_neighbours <= LIST_WF {
                    // With HALVES an odd entry waits for the even one it shares a word with.
                    if !HALVES {
                        list_wf[fluid_neighbours * nb + s] = k;
                    } else if fluid_neighbours % 2u == 1u {
                        half = k;
                    } else {
                        list_wf[fluid_neighbours / 2u * nb + s] = half | (k << 16u);
                    }
                }
            }
        }
    }
    if HALVES && fluid_neighbours % 2u == 1u && fluid_neighbours <= LIST_WF { list_wf[(fluid_neighbours + 1u) / 2u * nb + s] = half; }
    list_wf[s] = select(LIST_OVERFLOW, fluid_neighbours, fluid_neighbours <= LIST_WF);
    if fluid_neighbours > LIST_WF { atomicAdd(&info[INFO_LIST_OVERFLOWS], 1u); }
    b_sums[s] = vec2<f32>(weight, hydro);
    // p_b stays 0 for a sample without fluid around it.
    b_x_pressure[s] = vec4<f32>(xb, 0.0);
}

// p_b = max(0, [Σ_f p_f W_bf + Σ_f ρ_f g·(x_b − x_f) W_bf] / Σ_f W_bf) for samples near fluid,
// into b_x_pressure beside x_b.
fn update_boundary_pressure(s: u32) {
    let sums = b_sums[s];
    if sums.x <= 0.0 { return; }
    let kernel = kernel_of(params);
    let h2 = kernel.h * kernel.h;
    let xb = b_x[s].xyz;
    let block = block_near(params, xb);
    var sum = sums.y;
    let count = list_wf[s];
    if count != LIST_OVERFLOW {
        for (var t = 1u; t <= count; t += 2u) {
            let k = sample_pair(s, t);
            sum += sample_term(kernel, xb, k.x);
            if t < count { sum += sample_term(kernel, xb, k.y); }
        }
    } else {
        for (var row = 0u; row < block_rows(block); row++) {
            let span = fluid_span(block, row);
            for (var k = span.x; k < span.y; k++) {
                let d = xb - x[k].xyz;
                let r2 = dot(d, d);
                if r2 < h2 { sum += p[k] * kernel_w(kernel, sqrt(r2)); }
            }
        }
    }
    b_x_pressure[s] = vec4<f32>(xb, max(sum / sums.x, 0.0));
}

// p_k W_bk for fluid neighbour k of the sample at xb.
fn sample_term(kernel: Kernel, xb: vec3<f32>, k: u32) -> f32 {
    let d = xb - x[k].xyz;
    return p[k] * kernel_w(kernel, sqrt(dot(d, d)));
}

@compute @workgroup_size(WG)
fn boundary_pressure(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                     @builtin(local_invocation_id) lid: vec3<u32>) {
    let s = active_sample(wid, nwg, lid);
    if s == NO_SAMPLE || !solving() { return; }
    update_boundary_pressure(s);
}

@compute @workgroup_size(WG)
fn boundary_pressure_final(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                           @builtin(local_invocation_id) lid: vec3<u32>) {
    let s = active_sample(wid, nwg, lid);
    if s == NO_SAMPLE || !finishing() { return; }
    update_boundary_pressure(s);
}
