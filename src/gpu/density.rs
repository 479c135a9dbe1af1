//! Density on the GPU and the state's sums over it, the twin of `cpu/density.rs`.

use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// ρ_i, the lists and the interior's gradient moments (`density.wgsl`).
    DENSITY,
    DensityKernels,
    "density",
    files: ["helpers/spans.wgsl", "helpers/wall_spans.wgsl", "helpers/lists.wgsl", "helpers/workgroup_fold.wgsl", "density.wgsl", "density_entry.wgsl"],
    uniform: [params],
    read: [x, scan, b_x, b_start],
    write: [rho, grad_moment, list_ff, list_fw, b_active, active_samples, active_count, info],
    scan_levels: false,
    entries: [density],
);

family!(
    /// The same, the subgroup's lanes walking their cells together (`density_tiled.wgsl`).
    DENSITY_TILED,
    DensityTiledKernels,
    "density_tiled",
    files: ["helpers/spans.wgsl", "helpers/wall_spans.wgsl", "helpers/lists.wgsl", "helpers/workgroup_fold.wgsl", "density.wgsl", "density_tiled.wgsl"],
    uniform: [params],
    read: [x, scan, b_x, b_start],
    write: [rho, grad_moment, list_ff, list_fw, b_active, active_samples, active_count, info],
    scan_levels: false,
    entries: [density],
    tiled: true,
);

impl GpuIisph {
    /// ρ_i (`CpuIisph::compute_density`) with the lists and the interior particles' gradient
    /// moments; `encode_state_sums` reduces them.
    pub(super) fn encode_density(&self, pass: &mut wgpu::ComputePass<'_>) {
        match (&self.kernels.density_tiled, &self.groups.density_tiled) {
            (Some(k), Some(g)) => self.particles(pass, g, &k.density),
            _ => {
                let (k, g) = (&self.kernels.density, &self.groups.density);
                self.particles(pass, g, &k.density);
            }
        }
    }
}
