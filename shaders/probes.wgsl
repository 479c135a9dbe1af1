// Probes: the sums at each probe point over the fluid within the support on its side (the
// twin of `probes::point_sums`). One invocation per point, walking the 3 × 3 × 3 cells around
// it in sorted order (`spans.wgsl`), so two runs add the same terms in the same order.
// point_sums[2k] = (Σ w (p_f + ρ_f g·(q − x_f)), Σ w, Σ V_f w, Σ (m/ρ0) w) and
// point_sums[2k + 1] = (Σ V_f w v_f, 0), with w = W(q − x_f) > 0, V_f = m/ρ_f, for fluid on the
// side of the point's normal (all of it for a zero normal).
@compute @workgroup_size(WG)
fn sum_at_points(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                 @builtin(local_invocation_id) lid: vec3<u32>) {
    let k = invocation(wid, nwg, lid, WG);
    if k >= arrayLength(&probe_points) / 2u { return; }
    let kernel = kernel_of(params);
    let q = probe_points[2u * k].xyz;
    let normal = probe_points[2u * k + 1u].xyz;
    let g = params.gravity.xyz;
    let block = block_near(params, q);
    var pressure = 0.0;
    var weight = 0.0;
    var volume = 0.0;
    var fraction = 0.0;
    var momentum = vec3<f32>(0.0);
    for (var row = 0u; row < block_rows(block); row++) {
        let span = fluid_span(block, row);
        for (var j = span.x; j < span.y; j++) {
            let xj = x[j].xyz;
            if dot(normal, xj - q) < 0.0 { continue; }
            let w = kernel_w(kernel, length(q - xj));
            if w > 0.0 {
                let rho_j = rho[j];
                let vw = params.particle_mass / rho_j * w;
                pressure += w * (p[j] + rho_j * dot(g, q - xj));
                weight += w;
                volume += vw;
                fraction += params.particle_mass / params.rest_density * w;
                momentum += vw * v[j].xyz;
            }
        }
    }
    point_sums[2u * k] = vec4<f32>(pressure, weight, volume, fraction);
    point_sums[2u * k + 1u] = vec4<f32>(momentum, 0.0);
}
