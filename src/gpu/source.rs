//! What the pressure solve needs from v* on the GPU, the twin of `cpu/source.rs`.

use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// s_i, G_i + B_i and the exact a_ii (`source.wgsl`).
    SOURCE,
    SourceKernels,
    "source",
    files: ["helpers/spans.wgsl", "helpers/wall_spans.wgsl", "helpers/lists.wgsl", "helpers/wall_lists.wgsl", "helpers/wall_velocity.wgsl", "source.wgsl"],
    uniform: [params, step_u],
    read: [x, rho, v_star, scan, b_x, b_start, b_v, b_sums, list_ff, list_fw, list_wf],
    write: [grad_sum, ppe_rows],
    scan_levels: false,
    entries: [source_diagonal, source_diagonal_lists],
);

impl GpuIisph {
    /// s_i and a_ii for the step in the step uniform (`CpuIisph::source_and_diagonal`): from
    /// the lists alone unless the last commit found a list that overflowed.
    pub(super) fn encode_source_diagonal(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.source, &self.groups.source);
        let entry = if self.lists_overflowed() > 0 {
            &k.source_diagonal
        } else {
            &k.source_diagonal_lists
        };
        self.particles(pass, g, entry);
    }
}
