// Density ρ_i = m (W(0) + Σ_j W_ij) + Ψ Σ_b W_ib and the interior's gradient moments (the twin
// of `cpu/density.rs`; `reduce.wgsl` sums the compression and the moments).
// Loops visit the 3 × 3 × 3 cells z outermost, one x-span per (y, z), slots in sorted order
// (`spans.wgsl`): the order of the CPU's neighbour lists, so sums are added in the same order.

// It also writes this step's fluid → fluid and fluid → wall lists (`lists.wgsl`) and lists the
// active wall samples, those within a fluid particle's support, for `boundary.wgsl`.
// Also, for an interior particle (ρ ≥ INTERIOR_DENSITY ρ0), its gradient moment
// tr(−Σ_j V_j x_ji ⊗ ∇W_ij)/3 with V = m/ρ0 over fluid and wall neighbours (the twin of
// `CpuIisph::gradient_moment`), into `grad_moment`; the interior
// particles are counted in `info`.
@compute @workgroup_size(WG)
fn density(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = invocation(wid, nwg, lid, WG);
    if i < params.fluid_count { fold_add(0u, density_at(i)); }
    folds_done();
    flush_add(lid.x, 0u, INFO_INTERIOR);
}

// ρ_i, the lists and the moment of particle i; 1 when it is interior.
fn density_at(i: u32) -> u32 {
    let kn = kernel_of(params);
    let h2 = kn.h * kn.h;
    let xi = x[i].xyz;
    let blk = block_near(params, xi);
    let n = params.fluid_count;
    var fluid = 0.0;
    var boundary = 0.0;
    var moment = 0.0;
    // The neighbour lists of this step, in the walk's order.
    var nf = 0u;
    var nw = 0u;
    for (var row = 0u; row < block_rows(blk); row++) {
        let span = fluid_span(blk, row);
        for (var k = span.x; k < span.y; k++) {
            let d = xi - x[k].xyz;
            let r2 = dot(d, d);
            if r2 < h2 && k != i {
                let r = sqrt(r2);
                fluid += kernel_w(kn, r);
                moment -= dot(d * kernel_grad_factor(kn, r), d);
                nf += 1u;
                if nf <= LIST_FF { list_ff[nf * n + i] = k; }
            }
        }
    }
    for (var row = 0u; row < block_rows(blk); row++) {
        let span = wall_span(blk, row);
        for (var k = span.x; k < span.y; k++) {
            let d = xi - b_x[k].xyz;
            let r2 = dot(d, d);
            if r2 < h2 {
                let r = sqrt(r2);
                boundary += kernel_w(kn, r);
                moment -= dot(d * kernel_grad_factor(kn, r), d);
                nw += 1u;
                if nw <= LIST_FW { list_fw[nw * n + i] = k; }
                // The first particle to reach a sample makes it active (in no particular
                // order: each sample's results are its own, so the order changes nothing).
                if atomicExchange(&b_active[k], 1u) == 0u {
                    active_samples[atomicAdd(&active_count[0], 1u)] = k;
                }
            }
        }
    }
    list_ff[i] = select(LIST_OVERFLOW, nf, nf <= LIST_FF);
    list_fw[i] = select(LIST_OVERFLOW, nw, nw <= LIST_FW);
    let m = params.particle_mass;
    let rho_i = m * (kn.k + fluid) + params.boundary_psi * boundary;
    var own = 0.0;
    var interior = 0u;
    if rho_i >= INTERIOR_DENSITY * params.rest_density {
        own = m / params.rest_density * moment / 3.0;
        interior = 1u;
    }
    rho[i] = rho_i;
    grad_moment[i] = own;
    return interior;
}
