//! Reductions in fixed chunks, so a sum does not depend on how rayon split the work: the
//! density error of the stopping rule, the compression, the mean pressure. The GPU twins are
//! the fixed-order reductions of `shaders/helpers/workgroup_sum.wgsl`, used by `gpu/reduce.rs` and the
//! families that reduce.

use rayon::prelude::*;

use super::iisph::CpuIisph;
use crate::step_rules::{fluid_height, height_offsets, up_range};

/// Particles per chunk of the error sums (fixed, so the sums do not depend on how rayon split
/// the work).
pub(super) const ERROR_CHUNK: usize = 512;

/// One chunk's (Σ term, max e) of `density_error`.
pub(super) fn chunk_error(c: &[f32], signed: bool) -> (f64, f32) {
    c.iter().fold((0.0f64, 0.0f32), |(s, m), &e| {
        let term = if signed { e } else { e.max(0.0) };
        (s + term as f64, m.max(e))
    })
}

/// (Σ over chunks / n, max over chunks).
pub(super) fn combine_errors(partial: &[(f64, f32)], n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 0.0);
    }
    let sum: f64 = partial.iter().map(|p| p.0).sum();
    let max = partial.iter().map(|p| p.1).fold(0.0f32, f32::max);
    (sum / n as f64, max as f64)
}

/// The stopping quantity and the largest single-particle error, summed in fixed chunks so the
/// result does not depend on how rayon split the work. `compression`: (1/N) Σ max(e_i, 0).
/// `signed`: (1/N) Σ e_i over the entries given (zero for particles without pressure).
pub(super) fn density_error(
    err: &[f32],
    n: usize,
    signed: bool,
    partial: &mut Vec<(f64, f32)>,
) -> (f64, f64) {
    err.par_chunks(ERROR_CHUNK)
        .map(|c| chunk_error(c, signed))
        .collect_into_vec(partial);
    combine_errors(partial, n)
}

impl CpuIisph {
    /// The mean pressure p̄ (for the pressure time-step limit), summed in the GPU's order
    /// (`reduction::sum`), so that both paths take the same steps.
    pub(super) fn mean_pressure(&mut self) -> f32 {
        let n = self.p.len();
        if n == 0 {
            return 0.0;
        }
        crate::reduction::sum(&self.p) / n as f32
    }

    /// The fluid's height along gravity (`fluid_height`, from the same offsets the GPU
    /// reduces).
    pub(super) fn fluid_height(&self) -> f32 {
        let (up, lo, hi) = up_range(&self.params);
        let (top, bottom) = self
            .x
            .par_iter()
            .map(|&x| height_offsets(x, up, lo, hi))
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        fluid_height(&self.params, top, bottom)
    }
}

#[cfg(test)]
mod tests {
    use super::density_error;

    #[test]
    fn error_measures_on_a_hand_made_field() {
        // Two compressed, one expanded, one without pressure (its entry is 0 for `signed`).
        let err = [0.004f32, 0.002, -0.003, 0.0];
        let mut partial = Vec::new();
        let (mean, max) = density_error(&err, 4, false, &mut partial);
        assert!((mean - 0.0015).abs() < 1e-9 && (max - 0.004).abs() < 1e-9);
        let (mean, _) = density_error(&err, 4, true, &mut partial);
        assert!(
            (mean - 0.00075).abs() < 1e-9,
            "signed errors cancel: {mean}"
        );
    }
}
