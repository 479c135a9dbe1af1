//! Reductions of the state for the host's choices, the twin of `cpu/reduce.rs`.

use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// Σ p_i for the pressure time-step limit's mean (`reduce.wgsl`).
    REDUCE,
    ReduceKernels,
    "reduce",
    files: ["workgroup_sum.wgsl", "reduce.wgsl"],
    uniform: [params],
    read: [p],
    write: [partials, info],
    scan_levels: false,
    entries: [pressure_sum, reduce_pressure],
);

impl GpuIisph {
    /// The mean pressure p̄ into `info` (`CpuIisph::mean_pressure`).
    pub(super) fn encode_mean_pressure(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.reduce, &self.groups.reduce);
        self.reduction(pass, g, &k.pressure_sum);
        self.fold(pass, g, &k.reduce_pressure);
    }
}
