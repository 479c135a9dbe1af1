//! Integration on the GPU, the twin of `cpu/integrate.rs`.

use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// Symplectic Euler stopped at the walls, with the host's checks; confinement
    /// (`integrate.wgsl`).
    INTEGRATE,
    IntegrateKernels,
    "integrate",
    files: ["helpers/solve_flags.wgsl", "helpers/obstacles.wgsl", "helpers/poses.wgsl", "helpers/workgroup_fold.wgsl", "helpers/flows.wgsl", "integrate.wgsl"],
    uniform: [params, step_u],
    read: [x, p, id, rho, v_star, a_p, obstacles, poses, sdf, flows],
    write: [x_new, v_new, p_tmp, id_tmp, info],
    scan_levels: false,
    entries: [integrate, confine],
);

family!(
    /// Particle shifting of the accepted step: each particle's δ_i, then its own share of it
    /// (`shift.wgsl`).
    SHIFT,
    ShiftKernels,
    "shift",
    files: ["helpers/spans.wgsl", "helpers/lists.wgsl", "helpers/obstacles.wgsl", "helpers/poses.wgsl", "shift.wgsl"],
    uniform: [params, step_u],
    read: [x, rho, v_new, grad_sum, scan, list_ff, obstacles, poses, sdf],
    write: [x_new, x_pi],
    scan_levels: false,
    entries: [shift_deltas, shift_particles],
);

impl GpuIisph {
    /// x_new, v_new from v* + Δt a^p (`CpuIisph::integrate`); runs only in the batch that
    /// ends the solve, whose read-back then carries the largest new speed for the retry test.
    pub(super) fn encode_integrate(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.integrate, &self.groups.integrate);
        self.particles(pass, g, &k.integrate);
    }

    /// Puts escaped particles back inside the domain (`CpuIisph::confine`).
    pub(super) fn encode_confine(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.integrate, &self.groups.integrate);
        self.particles(pass, g, &k.confine);
    }

    /// Particle shifting of the accepted step (`CpuIisph::shift`).
    pub(super) fn encode_shift(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.shift, &self.groups.shift);
        self.particles(pass, g, &k.shift_deltas);
        self.particles(pass, g, &k.shift_particles);
    }
}
