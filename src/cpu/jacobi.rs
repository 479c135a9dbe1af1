//! The Jacobi stage: relaxed Jacobi on A p = s with p ≥ 0, its stopping rule and the pressure
//! acceleration (and WCSPH's state equation, which replaces the solve). The GPU twin is
//! `gpu/jacobi.rs` with `shaders/jacobi.wgsl`; the wall pressures it updates before every (Ap)
//! are `boundary.rs`'s.

use glam::Vec3;
use rayon::prelude::*;

use super::iisph::CpuIisph;
use super::neighbours::{Csr, FluidPair};
use super::reduce::{chunk_error, combine_errors, ERROR_CHUNK};
use crate::scene::ErrorMeasure;
use crate::step_rules::ISOLATED_DIAGONAL;

impl CpuIisph {
    /// The relaxed Jacobi solve. Returns (iterations, mean compression, max compression).
    pub(super) fn solve_pressure(&mut self, dt: f32) -> (u32, f64, f64, bool) {
        self.scale_pressure(self.params.warm_start);
        let tiny = ISOLATED_DIAGONAL * self.diagonal_scale * dt * dt;
        let bounds = self.rules.solve_bounds(self.steps, self.depth);
        let (eta, cap) = (bounds.eta as f64, bounds.cap);
        let mut iterations = 0;
        let mut mean = 0.0;
        let mut max = 0.0;
        let mut converged = false;
        let signed = self.params.error_measure == ErrorMeasure::Signed as u32;
        while iterations < cap {
            (mean, max) = self.jacobi_iteration(dt, tiny, signed);
            iterations += 1;
            if iterations >= bounds.min && mean <= eta {
                converged = true;
                break;
            }
        }
        self.active.update_pressure(&self.p);
        self.pressure_accel();
        (iterations, mean, max, !converged)
    }

    /// One relaxed Jacobi iteration: wall pressures and a^p from p (and `p_over_rho2`, which
    /// must be current), then in one pass per particle (Ap)_i,
    /// p_i ← max(p_i + ω (s_i − (Ap)_i)/a_ii, 0) (0 where |a_ii| ≤ `tiny`), its density error
    /// and its new p_i/ρ_i². Returns the stopping quantity and the largest error (see
    /// `density_error`; the same chunks, so the same sums).
    pub(super) fn jacobi_iteration(&mut self, dt: f32, tiny: f32, signed: bool) -> (f64, f64) {
        self.active.update_pressure(&self.p);
        self.pressure_accel();
        let n = self.x.len();
        let m = self.params.particle_mass;
        let (omega, rho0) = (self.params.omega, self.params.rest_density);
        let (s, aii, fluid_nbrs, gs, ap, rho) = (
            &self.s,
            &self.aii,
            &self.fluid_nbrs,
            &self.grad_sum,
            &self.a_p,
            &self.rho,
        );
        self.err.resize(n, 0.0);
        self.partial.resize(n.div_ceil(ERROR_CHUNK), (0.0, 0.0));
        self.p
            .par_chunks_mut(ERROR_CHUNK)
            .zip(self.err.par_chunks_mut(ERROR_CHUNK))
            .zip(self.p_over_rho2.par_chunks_mut(ERROR_CHUNK))
            .zip(self.partial.par_iter_mut())
            .enumerate()
            .for_each(|(c, (((p, err), q), partial))| {
                for k in 0..p.len() {
                    let i = c * ERROR_CHUNK + k;
                    let residual = s[i] - operator_row(i, dt, m, fluid_nbrs, gs, ap);
                    let before = p[k];
                    p[k] = if aii[i].abs() > tiny {
                        (p[k] + omega * residual / aii[i]).max(0.0)
                    } else {
                        0.0
                    };
                    err[k] = if !signed {
                        -residual / rho0
                    } else if p[k] != 0.0 {
                        (aii[i] * (p[k] - before) - residual) / rho0
                    } else {
                        0.0
                    };
                    q[k] = p[k] / (rho[i] * rho[i]);
                }
                *partial = chunk_error(err, signed);
            });
        combine_errors(&self.partial, n)
    }

    /// p_i/ρ_i² for every particle from the current p.
    pub(super) fn update_p_over_rho2(&mut self) {
        self.scale_pressure(1.0);
    }

    /// p_i ← `scale` p_i (the warm start; exact for 1) and p_i/ρ_i², in one pass.
    pub(super) fn scale_pressure(&mut self, scale: f32) {
        let rho = &self.rho;
        self.p_over_rho2.resize(self.p.len(), 0.0);
        self.p
            .par_iter_mut()
            .zip(self.p_over_rho2.par_iter_mut())
            .enumerate()
            .for_each(|(i, (p, q))| {
                *p *= scale;
                *q = *p / (rho[i] * rho[i]);
            });
    }

    /// a^p_i from the current p/ρ² (`p_over_rho2`, kept current by whoever changes p) and p_b.
    pub(super) fn pressure_accel(&mut self) {
        let m = self.params.particle_mass;
        let inv_rho0_2 = 1.0 / (self.params.rest_density * self.params.rest_density);
        let psi = self.psi;
        let (fluid_nbrs, wall_nbrs, q, pb) = (
            &self.fluid_nbrs,
            &self.wall_nbrs,
            &self.p_over_rho2,
            &self.active.pressure,
        );
        self.a_p.par_iter_mut().enumerate().for_each(|(i, a)| {
            let pi = q[i];
            let mut acc = Vec3::ZERO;
            for pair in fluid_nbrs.of(i) {
                acc -= m * (pi + q[pair.k as usize]) * pair.grad;
            }
            for pair in wall_nbrs.of(i) {
                acc -= psi * (pi + pb[pair.k as usize] * inv_rho0_2) * pair.grad;
            }
            *a = acc;
        });
    }

    /// (Ap)_i into `out` for the current a^p.
    pub(super) fn apply_operator(&self, dt: f32, out: &mut Vec<f32>) {
        let m = self.params.particle_mass;
        let (fluid_nbrs, gs, ap) = (&self.fluid_nbrs, &self.grad_sum, &self.a_p);
        out.clear();
        out.par_extend(
            (0..self.x.len())
                .into_par_iter()
                .map(|i| operator_row(i, dt, m, fluid_nbrs, gs, ap)),
        );
    }

    /// WCSPH: p_i = max(0, EOS(ρ_i)), wall pressures extrapolated from it, and a^p. Returns the
    /// solve's tuple with no iterations and the current compression as its error.
    pub(super) fn state_equation_pressure(&mut self) -> (u32, f64, f64, bool) {
        let params = self.params;
        let rho = &self.rho;
        self.p
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, p)| *p = params.eos(rho[i]));
        self.active.update_pressure(&self.p);
        self.update_p_over_rho2();
        self.pressure_accel();
        let (mean, max) = self.compression();
        (0, mean, max, false)
    }
}

/// (Ap)_i = Δt² [a^p_i·(G_i + B_i) − Σ_j m a^p_j·∇W_ij]: one row of the operator, shared by
/// the Jacobi iteration and `apply_operator` (which the a_ii test probes).
#[inline]
pub(super) fn operator_row(
    i: usize,
    dt: f32,
    m: f32,
    fluid_nbrs: &Csr<FluidPair>,
    grad_sum: &[Vec3],
    a_p: &[Vec3],
) -> f32 {
    let mut sum = a_p[i].dot(grad_sum[i]);
    for pair in fluid_nbrs.of(i) {
        sum -= m * a_p[pair.k as usize].dot(pair.grad);
    }
    dt * dt * sum
}
