//! The density stage: ρ_i = m (W(0) + Σ_j W_ij) + Ψ Σ_b W_ib from the list build's sums, the
//! gradient moment that sets the next lists' kernel-gradient scale, and the actual compression
//! of the state. The GPU twin is `gpu/density.rs` with `shaders/density.wgsl`.

use rayon::prelude::*;

use super::iisph::CpuIisph;
use super::reduce::{density_error, ERROR_CHUNK};

impl CpuIisph {
    /// ρ_i and m/ρ_i, then the next gradient scale from the interior's moment.
    pub(super) fn compute_density(&mut self) {
        let m = self.params.particle_mass;
        let w0 = self.kernel.w_zero();
        let psi = self.psi;
        let (w_fluid, wall_nbrs) = (&self.w_fluid, &self.wall_nbrs);
        (0..self.x.len())
            .into_par_iter()
            .map(|i| {
                let fluid = w_fluid[i];
                let boundary: f32 = wall_nbrs.of(i).iter().map(|p| p.w).sum();
                m * (w0 + fluid) + psi * boundary
            })
            .collect_into_vec(&mut self.rho);
        let (moment, interior) = if self.params.adapts_gradient_scale() {
            self.gradient_moment()
        } else {
            (0.0, 0)
        };
        self.next_gradient_scale =
            self.params
                .next_gradient_scale(self.gradient_scale, moment, interior);
    }

    /// Σ of the interior particles' gradient moments (`kernel::gradient_moment`, over their
    /// fluid and wall neighbours, V = m/ρ0) and how many they are, summed in fixed chunks.
    /// Reads the wall lists before `ActiveBoundary::rebuild` renumbers them.
    pub(super) fn gradient_moment(&mut self) -> (f64, u32) {
        let (x, xb, fluid_nbrs, wall_nbrs, rho) = (
            &self.x,
            &self.xb,
            &self.fluid_nbrs,
            &self.wall_nbrs,
            &self.rho,
        );
        let rho0 = self.params.rest_density;
        let volume = self.params.particle_mass / rho0;
        let interior = crate::kernel::INTERIOR_DENSITY * rho0;
        (0..x.len().div_ceil(ERROR_CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut acc = (0.0f64, 0u32);
                for i in c * ERROR_CHUNK..((c + 1) * ERROR_CHUNK).min(x.len()) {
                    if rho[i] < interior {
                        continue;
                    }
                    let mut sum = 0.0f32;
                    for pair in fluid_nbrs.of(i) {
                        sum -= pair.grad.dot(x[i] - x[pair.k as usize]);
                    }
                    for pair in wall_nbrs.of(i) {
                        sum -= pair.grad.dot(x[i] - xb[pair.k as usize]);
                    }
                    acc.0 += crate::kernel::gradient_moment(volume, sum) as f64;
                    acc.1 += 1;
                }
                acc
            })
            .collect_into_vec(&mut self.moment_partial);
        self.moment_partial
            .iter()
            .fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
    }

    /// Mean and max of max(ρ_i/ρ0 − 1, 0) over the fluid: the actual compression of the
    /// current state (deterministic chunked sums, as `density_error`).
    pub(super) fn compression(&mut self) -> (f64, f64) {
        let rho0 = self.params.rest_density;
        self.err.clear();
        self.err
            .par_extend(self.rho.par_iter().map(|&r| r / rho0 - 1.0));
        density_error(&self.err, self.x.len(), false, &mut self.partial)
    }
}
