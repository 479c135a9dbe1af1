//! Density on the GPU and the state's sums over it, the twin of `cpu/density.rs`.

use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// ρ_i, the compression and the interior's gradient moment (`density.wgsl`).
    DENSITY,
    DensityKernels,
    "density",
    files: ["spans.wgsl", "wall_spans.wgsl", "lists.wgsl", "workgroup_sum.wgsl", "workgroup_fold.wgsl", "density.wgsl"],
    uniform: [params],
    read: [x, scan, b_x, b_start],
    write: [rho, grad_moment, list_ff, list_fw, b_active, active_samples, active_count, partials, info],
    scan_levels: false,
    entries: [density, gradient_moment, reduce_moment, compression, reduce_compression],
);

impl GpuIisph {
    /// ρ_i (`CpuIisph::compute_density`), then the sum of the interior particles' gradient
    /// moments (`CpuIisph::gradient_moment`) and the compression (`CpuIisph::compression`).
    pub(super) fn encode_density(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.density, &self.groups.density);
        self.particles(pass, g, &k.density);
        self.reduction(pass, g, &k.gradient_moment);
        self.fold(pass, g, &k.reduce_moment);
        self.reduction(pass, g, &k.compression);
        self.fold(pass, g, &k.reduce_compression);
    }
}
