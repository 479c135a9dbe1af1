//! The pressure solve on the GPU, the twin of `cpu/jacobi.rs`: the warm start, the relaxed
//! Jacobi iterations in batches, the passes that end a solve, and WCSPH's state equation.

use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// p ← warm start · p; a^p, the Jacobi update with its error, the reduction that decides
    /// convergence; p from the state equation (`jacobi.wgsl`).
    JACOBI,
    JacobiKernels,
    "jacobi",
    files: ["helpers/spans.wgsl", "helpers/wall_spans.wgsl", "helpers/lists.wgsl", "helpers/workgroup_sum.wgsl", "helpers/solve_flags.wgsl", "jacobi.wgsl"],
    uniform: [params, step_u],
    read: [x, rho, grad_sum, ppe_rows, scan, b_x, b_start, b_x_pressure, list_ff, list_fw],
    write: [p, a_p, x_pi, partials, info],
    scan_levels: false,
    entries: [
        warm_start,
        pressure_accel,
        jacobi,
        reduce_error,
        pressure_accel_final,
        state_equation,
    ],
);

impl GpuIisph {
    /// The solve's initial guess: the last step's pressure times `warm_start`
    /// (`CpuIisph::scale_pressure`).
    pub(super) fn encode_warm_start(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.jacobi, &self.groups.jacobi);
        self.particles(pass, g, &k.warm_start);
    }

    /// `iterations` Jacobi iterations (each returns at once after convergence), then the
    /// passes that end a solve (they run only if it ended in this batch): the final p_b and
    /// a^p, and the integration.
    pub(super) fn encode_batch(&self, enc: &mut wgpu::CommandEncoder, iterations: u32) {
        let (k, g) = (&self.kernels.jacobi, &self.groups.jacobi);
        let mut pass = self.begin_pass(enc, "wgsph.jacobi.batch", "Jacobi and integrate");
        for _ in 0..iterations {
            self.encode_boundary_pressure(&mut pass, false);
            self.particles(&mut pass, g, &k.pressure_accel);
            self.reduction(&mut pass, g, &k.jacobi);
            self.fold(&mut pass, g, &k.reduce_error);
        }
        self.encode_final_pressure_accel(&mut pass);
        self.encode_integrate(&mut pass);
    }

    /// The final p_b and a^p of a solve (in the batch that ends it).
    pub(super) fn encode_final_pressure_accel(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.jacobi, &self.groups.jacobi);
        self.encode_boundary_pressure(pass, true);
        self.particles(pass, g, &k.pressure_accel_final);
    }

    /// WCSPH: p_i = max(0, EOS(ρ_i)) (`CpuIisph::state_equation_pressure`).
    pub(super) fn encode_state_equation(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.jacobi, &self.groups.jacobi);
        self.particles(pass, g, &k.state_equation);
    }
}
