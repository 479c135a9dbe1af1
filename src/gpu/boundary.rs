//! The wall samples on the GPU, the twin of `cpu/boundary.rs`: their constant sums for a step
//! and the pressure extrapolated to them from the fluid.

use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// Σ_f W_bf and Σ_f ρ_f g·(x_b − x_f) W_bf per sample, then p_b (`boundary.wgsl`).
    BOUNDARY,
    BoundaryKernels,
    "boundary",
    files: ["spans.wgsl", "lists.wgsl", "solve_flags.wgsl", "boundary.wgsl"],
    uniform: [params, step_u],
    read: [x, p, rho, scan, b_x],
    write: [b_sums, b_p, list_wf, info],
    scan_levels: false,
    entries: [boundary_weights, boundary_pressure, boundary_pressure_final],
);

impl GpuIisph {
    /// The samples' sums over the fluid, constant within a step (`ActiveBoundary::rebuild`).
    pub(super) fn encode_boundary_weights(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.boundary, &self.groups.boundary);
        self.samples(pass, g, &k.boundary_weights);
    }

    /// p_b from the fluid's pressures (`ActiveBoundary::update_pressure`): in an iteration
    /// while the solve runs, or (`finishing`) once in the batch that ends it.
    pub(super) fn encode_boundary_pressure(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        finishing: bool,
    ) {
        let (k, g) = (&self.kernels.boundary, &self.groups.boundary);
        let entry = if finishing {
            &k.boundary_pressure_final
        } else {
            &k.boundary_pressure
        };
        self.samples(pass, g, entry);
    }
}
