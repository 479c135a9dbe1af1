//! Reductions of the state after density for the host's choices, the twin of `cpu/reduce.rs`
//! and of `CpuIisph::compression` and `CpuIisph::gradient_moment`.

use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// The compression's mean and maximum, the gradient moments' sum and the mean pressure, in
    /// one reduction (`reduce.wgsl`).
    REDUCE,
    ReduceKernels,
    "reduce",
    files: ["helpers/workgroup_sum.wgsl", "reduce.wgsl"],
    uniform: [params],
    read: [rho, grad_moment, p],
    write: [partials, info],
    scan_levels: false,
    entries: [state_sums, reduce_state],
);

impl GpuIisph {
    /// The compression (`CpuIisph::compression`), the moments' sum
    /// (`CpuIisph::gradient_moment`) and, for IISPH, the mean pressure p̄
    /// (`CpuIisph::mean_pressure`) into `info`.
    pub(super) fn encode_state_sums(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.reduce, &self.groups.reduce);
        self.reduction(pass, g, &k.state_sums);
        self.fold(pass, g, &k.reduce_state);
    }
}
