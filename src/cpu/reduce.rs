//! Reductions in fixed chunks, so a sum does not depend on how rayon split the work: the
//! density error of the stopping rule, the compression, the mean pressure. The GPU twins are
//! the fixed-order reductions of `shaders/workgroup_sum.wgsl`, used by `gpu/reduce.rs` and the
//! families that reduce.

use rayon::prelude::*;

use super::iisph::CpuIisph;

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

/// The upward direction −ĝ (zero without gravity) and the lowest and highest the domain
/// reaches along it. Both paths reduce each particle's height u = x·up as the two
/// non-negative offsets u − lo and hi − u (maxima; the GPU's `atomicMax` on their bits), and
/// `fluid_height` turns the two maxima into the fluid's height.
pub fn up_range(params: &crate::params::Params) -> (glam::Vec3, f32, f32) {
    let g = params.gravity();
    let up = if g.length() > 0.0 {
        -g / g.length()
    } else {
        glam::Vec3::ZERO
    };
    let (a, b) = (
        params.domain_min.truncate() * up,
        params.domain_max.truncate() * up,
    );
    let (lo, hi) = (a.min(b), a.max(b));
    (up, lo.x + lo.y + lo.z, hi.x + hi.y + hi.z)
}

/// One particle's height offsets (u − lo, hi − u), clamped at 0, as both paths compute them.
#[inline]
pub fn height_offsets(x: glam::Vec3, up: glam::Vec3, lo: f32, hi: f32) -> (f32, f32) {
    let u = x.x * up.x + x.y * up.y + x.z * up.z;
    ((u - lo).max(0.0), (hi - u).max(0.0))
}

/// The fluid's height along gravity from the largest offsets `top` = max (u − lo) and
/// `bottom` = max (hi − u): max u − min u.
pub fn fluid_height(params: &crate::params::Params, top: f32, bottom: f32) -> f32 {
    let (_, lo, hi) = up_range(params);
    (top + bottom - (hi - lo)).max(0.0)
}

impl CpuIisph {
    /// The mean pressure p̄ (for the pressure time-step limit), summed in fixed chunks (in the
    /// error sums' scratch, which no solve is using).
    pub(super) fn mean_pressure(&mut self) -> f32 {
        let n = self.p.len();
        if n == 0 {
            return 0.0;
        }
        self.p
            .par_chunks(ERROR_CHUNK)
            .map(|c| (c.iter().map(|&p| p as f64).sum::<f64>(), 0.0f32))
            .collect_into_vec(&mut self.partial);
        let sum: f64 = self.partial.iter().map(|c| c.0).sum();
        (sum / n as f64) as f32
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
