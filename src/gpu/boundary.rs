//! The wall samples on the GPU, the twin of `cpu/boundary.rs`: their constant sums for a step
//! and the pressure extrapolated to them from the fluid.

use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// Σ_f W_bf and Σ_f ρ_f g·(x_b − x_f) W_bf per sample, then p_b (`boundary.wgsl`).
    BOUNDARY,
    BoundaryKernels,
    "boundary",
    files: ["helpers/spans.wgsl", "helpers/wall_lists.wgsl", "helpers/solve_flags.wgsl", "boundary.wgsl"],
    uniform: [params, step_u],
    read: [x, p, rho, scan, b_x, active_samples],
    write: [b_sums, b_x_pressure, list_wf, active_count, info],
    scan_levels: false,
    entries: [boundary_weights, boundary_pressure, boundary_pressure_final],
);

family!(
    /// The indirect dispatch's workgroups over the active samples (`active_args.wgsl`).
    ACTIVE_ARGS,
    ActiveArgsKernels,
    "active_args",
    files: ["active_args.wgsl"],
    uniform: [],
    read: [],
    write: [active_count, active_args],
    scan_levels: false,
    entries: [active_dispatch],
);

impl GpuIisph {
    /// The size of the passes over the active samples (those `density` listed), then their
    /// sums over the fluid, constant within a step (`ActiveBoundary::rebuild`). Needs
    /// `b_active` and `active_count` cleared before `density`.
    pub(super) fn encode_boundary_weights(&self, pass: &mut wgpu::ComputePass<'_>) {
        let k = &self.kernels.boundary;
        let args = &self.kernels.active_args;
        self.dispatch(pass, &self.groups.active_args, &args.active_dispatch, 1, 1);
        self.active_samples(pass, &k.boundary_weights);
    }

    /// A pass over the active samples, sized on the device (indirect).
    fn active_samples(&self, pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline) {
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &self.groups.boundary, &[]);
        pass.dispatch_workgroups_indirect(&self.bufs.active_args, 0);
        self.dispatches.set(self.dispatches.get() + 1);
    }

    /// p_b from the fluid's pressures (`ActiveBoundary::update_pressure`): in an iteration
    /// while the solve runs, or (`finishing`) once in the batch that ends it.
    pub(super) fn encode_boundary_pressure(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        finishing: bool,
    ) {
        let k = &self.kernels.boundary;
        let entry = if finishing {
            &k.boundary_pressure_final
        } else {
            &k.boundary_pressure
        };
        self.active_samples(pass, entry);
    }
}
