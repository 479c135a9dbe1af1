//! The smoothing kernels, support radius h (W = 0 for r ≥ h), q = r / h.
//!
//! Wendland's C2 kernel (the default, `physics.kernel = "wendland"`), whose
//! ∇W = −20 k (1 − q)³ x / h² has no pairing mode: a cubic lattice under pressure stays put
//! (with the cubic spline an inviscid column at rest does not, see the README):
//!
//! ```text
//! W(q) = k (1 − q)⁴ (1 + 4q)  for q ≤ 1,       with k = 21 / (2π h³).
//! ```
//!
//! The cubic spline in the normalisation SPlisHSPlasH uses (`physics.kernel = "cubic"`):
//!
//! ```text
//! W(q) = k (6q³ − 6q² + 1)    for q ≤ ½,
//! W(q) = 2k (1 − q)³          for ½ < q ≤ 1,   with k = 8 / (π h³).
//! ```
//!
//! The WGSL twin lives in `shaders/helpers/common.wgsl`; keep both in step.

use glam::Vec3;

/// A smoothing kernel with precomputed constants for one support radius.
#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    /// Support radius h (m).
    pub h: f32,
    k: f32,
    l: f32,
    /// Wendland C2 instead of the cubic spline.
    wendland: bool,
}

impl Kernel {
    /// The same kernel with ∇W multiplied by `scale` (a constant kernel-gradient correction,
    /// see `lattice_gradient_correction`).
    pub fn with_gradient_scale(mut self, scale: f32) -> Self {
        self.l *= scale;
        self
    }

    /// (k, l): W = k·w(q) and ∇W = l·g(q) x / (r h), as the GPU twin takes them.
    pub fn constants(&self) -> (f32, f32) {
        (self.k, self.l)
    }

    /// The cubic spline.
    pub fn new(support_radius: f32) -> Self {
        let h = support_radius;
        let h3 = h * h * h;
        Kernel {
            h,
            k: 8.0 / (std::f32::consts::PI * h3),
            l: 48.0 / (std::f32::consts::PI * h3),
            wendland: false,
        }
    }

    /// Wendland's C2 kernel (l = 20 k: ∇W = −l (1 − q)³ x / h²).
    pub fn wendland(support_radius: f32) -> Self {
        let h = support_radius;
        let k = 21.0 / (2.0 * std::f32::consts::PI * h * h * h);
        Kernel {
            h,
            k,
            l: 20.0 * k,
            wendland: true,
        }
    }

    /// The kernel of `shape`.
    pub fn of_shape(shape: crate::scene::KernelShape, support_radius: f32) -> Self {
        match shape {
            crate::scene::KernelShape::Cubic => Kernel::new(support_radius),
            crate::scene::KernelShape::Wendland => Kernel::wendland(support_radius),
        }
    }

    /// Whether this is Wendland's C2 kernel.
    pub fn is_wendland(&self) -> bool {
        self.wendland
    }

    /// W(r) for a distance r (1/m³).
    #[inline]
    pub fn w(&self, r: f32) -> f32 {
        let q = r / self.h;
        if self.wendland {
            if q > 1.0 {
                return 0.0;
            }
            let f = 1.0 - q;
            return self.k * f * f * f * f * (1.0 + 4.0 * q);
        }
        if q <= 0.5 {
            let q2 = q * q;
            self.k * (6.0 * q2 * q - 6.0 * q2 + 1.0)
        } else if q <= 1.0 {
            let f = 1.0 - q;
            self.k * 2.0 * f * f * f
        } else {
            0.0
        }
    }

    /// (W(r), F(r)) together: the same arithmetic as `w` and `grad_factor`, bit for bit, with
    /// q = r/h computed once (the list build evaluates both for every pair).
    #[inline]
    pub fn w_and_grad_factor(&self, r: f32) -> (f32, f32) {
        if self.wendland {
            return (self.w(r), self.grad_factor(r));
        }
        let q = r / self.h;
        if q > 1.0 {
            return (0.0, 0.0);
        }
        let per_x = self.l / (r * self.h);
        let near = r <= 1.0e-9;
        if q <= 0.5 {
            let q2 = q * q;
            let w = self.k * (6.0 * q2 * q - 6.0 * q2 + 1.0);
            (
                w,
                if near {
                    0.0
                } else {
                    per_x * q * (3.0 * q - 2.0)
                },
            )
        } else {
            let f = 1.0 - q;
            let w = self.k * 2.0 * f * f * f;
            (w, if near { 0.0 } else { -per_x * f * f })
        }
    }

    /// Wendland's (W, F) for four squared distances at once: the arithmetic of
    /// `w_and_grad_factor(r2.sqrt())` lane by lane, bit for bit (IEEE square roots and
    /// quotients are correctly rounded in lanes as in scalars, and every product keeps its
    /// order). The list build evaluates its hits four at a time with it. `None` for the cubic
    /// spline.
    #[inline]
    pub fn wendland_lanes(&self, r2: wide::f32x4) -> Option<(wide::f32x4, wide::f32x4)> {
        use wide::{f32x4, CmpGt, CmpLe};
        if !self.wendland {
            return None;
        }
        let r = r2.sqrt();
        let h = f32x4::splat(self.h);
        let q = r / h;
        let f = f32x4::splat(1.0) - q;
        let outside = q.cmp_gt(f32x4::splat(1.0));
        let zero = f32x4::splat(0.0);
        let w = f32x4::splat(self.k) * f * f * f * f * (f32x4::splat(1.0) + f32x4::splat(4.0) * q);
        let g = f32x4::splat(-self.l) * f * f * f / f32x4::splat(self.h * self.h);
        let no_grad = outside | r.cmp_le(f32x4::splat(1.0e-9));
        Some((outside.blend(zero, w), no_grad.blend(zero, g)))
    }

    /// W(0): the self contribution.
    #[inline]
    pub fn w_zero(&self) -> f32 {
        self.k
    }

    /// ∇W evaluated at the offset x = x_i − x_j (1/m⁴); zero at r = 0 and beyond the support.
    #[inline]
    pub fn grad_w(&self, x: Vec3) -> Vec3 {
        let r = x.length();
        x * self.grad_factor(r)
    }

    /// The scalar F(r) with ∇W(x) = F(r) x. F ≤ 0 everywhere.
    #[inline]
    pub fn grad_factor(&self, r: f32) -> f32 {
        let q = r / self.h;
        if r <= 1.0e-9 || q > 1.0 {
            return 0.0;
        }
        if self.wendland {
            let f = 1.0 - q;
            return -self.l * f * f * f / (self.h * self.h);
        }
        let per_x = self.l / (r * self.h);
        if q <= 0.5 {
            per_x * q * (3.0 * q - 2.0)
        } else {
            let f = 1.0 - q;
            -per_x * f * f
        }
    }
}

/// The constant that makes the SPH gradient exact for linear fields on the particle lattice:
/// c = Σ_k W(x_k) / Σ_k (−x_k,x ∂W/∂x(x_k)), summed over a cubic lattice of spacing d.
/// The discrete operators −Σ_j V_j (x_j − x_i) ⊗ ∇W_ij equal c⁻¹ I there instead of I; for the
/// cubic spline at h = 2d, c⁻¹ = 1.0201, so an uncorrected hydrostatic column settles with
/// pressures 2 % low; for Wendland C2, c⁻¹ = 0.9502 (5 % high). Scaling ∇W by c (Bonet and
/// Lok's gradient correction with the matrix of the ideal lattice, a scalar by symmetry) keeps
/// ∇W antisymmetric, so momentum is conserved and the PPE keeps its structure.
pub fn lattice_gradient_correction(kernel: &Kernel, spacing: f32) -> f32 {
    let reach = (kernel.h / spacing).ceil() as i32 + 1;
    let (mut w, mut xg) = (0.0f64, 0.0f64);
    for z in -reach..=reach {
        for y in -reach..=reach {
            for x in -reach..=reach {
                let p = Vec3::new(x as f32, y as f32, z as f32) * spacing;
                w += kernel.w(p.length()) as f64;
                xg -= (p.x * kernel.grad_w(p).x) as f64;
            }
        }
    }
    (w / xg) as f32
}

/// The factor F of the viscosity's pair sum F Σ_j V (v_ij·x_ij)/(|x_ij|² + 0.01h²) ∇W_ij that
/// makes it the exact Laplacian on the particle lattice: for u = y² e_x at a lattice site, with
/// V = 1/Σ W (the lattice's m/ρ0) and ∇W as `kernel` scales it. The continuum's 2(d + 2) = 10
/// holds for a continuum of neighbours; on the lattice at h = 2d Wendland C2's sum with 10 is
/// 0.59 of ∇²u, and the viscosity was that much weaker than ν (`docs/method.md#viscosity`).
pub fn lattice_laplacian_factor(kernel: &Kernel, spacing: f32) -> f32 {
    let reach = (kernel.h / spacing).ceil() as i32 + 1;
    let eps = 0.01 * kernel.h as f64 * kernel.h as f64;
    let (mut w, mut sum) = (0.0f64, 0.0f64);
    for z in -reach..=reach {
        for y in -reach..=reach {
            for x in -reach..=reach {
                // Neighbour j at p of the site i at the origin: x_ij = −p, v_ij = −p_y² e_x.
                let p = Vec3::new(x as f32, y as f32, z as f32) * spacing;
                w += kernel.w(p.length()) as f64;
                let (px, py) = (p.x as f64, p.y as f64);
                let vx = py * py * px;
                sum += vx / (p.length_squared() as f64 + eps) * kernel.grad_w(-p).x as f64;
            }
        }
    }
    (2.0 * w / sum) as f32
}

/// A fluid particle counts as interior for the gradient moment when its density is at least
/// this fraction of ρ0: free-surface particles, which lack part of their neighbourhood, fall
/// below it (walls continue the lattice, so wall-adjacent particles are interior).
pub const INTERIOR_DENSITY: f32 = 0.995;

/// Interior particles the moment must average over before it moves the scale.
pub const MIN_INTERIOR: u32 = 8;

/// How far the scale may move from the lattice's correction (a guard against a moment over a
/// few odd particles; rearranged lattices measured within 3 %).
pub const GRADIENT_SCALE_RANGE: f32 = 0.1;

/// One interior particle's gradient moment: tr(−Σ_j V_j (x_j − x_i) ⊗ ∇W_ij) / 3 with
/// V_j = m/ρ0 over its fluid and wall neighbours, given the sum Σ_j (−∇W_ij·x_ij): 1 where
/// gradients of linear fields are exact.
#[inline]
pub fn gradient_moment(volume: f32, minus_grad_dot_x: f32) -> f32 {
    volume * minus_grad_dot_x / 3.0
}

/// The gradient scale for the next step, from the current one and the mean moment of the
/// interior particles (`moment_sum` over `interior` of them): dividing by the mean moment keeps
/// the operators exact on average for whatever arrangement the fluid is in, and the scale stays
/// one number, so ∇W stays antisymmetric (`docs/method.md#kernel-gradient-correction`). Both
/// paths call this with their own sums.
pub fn next_gradient_scale(current: f32, moment_sum: f64, interior: u32, lattice: f32) -> f32 {
    if interior < MIN_INTERIOR || moment_sum.is_nan() || moment_sum <= 0.0 {
        return current;
    }
    let next = (current as f64 * interior as f64 / moment_sum) as f32;
    next.clamp(
        (1.0 - GRADIENT_SCALE_RANGE) * lattice,
        (1.0 + GRADIENT_SCALE_RANGE) * lattice,
    )
}

/// The particle mass m for which an interior particle of a lattice with spacing d has ρ = ρ0:
/// m = ρ0 / Σ_k W(k d) over the lattice sites within the support.
pub fn lattice_mass(kernel: &Kernel, spacing: f32, rest_density: f32) -> f32 {
    let reach = (kernel.h / spacing).ceil() as i32 + 1;
    let mut sum = 0.0f64;
    for z in -reach..=reach {
        for y in -reach..=reach {
            for x in -reach..=reach {
                let r = Vec3::new(x as f32, y as f32, z as f32).length() * spacing;
                sum += kernel.w(r) as f64;
            }
        }
    }
    (rest_density as f64 / sum) as f32
}

/// The lattice constants of a crystal whose sites lie at `offsets` (m) from each site, the site
/// itself included (`lattice::Crystal::offsets`): the particle mass m = ρ0 / Σ W, the gradient
/// correction Σ W / (−Σ x·∇W / 3), and the viscosity's factor averaged over the six fields
/// x_j² e_i (i ≠ j), each as the simple cubic lattice's function above gives it there.
pub fn crystal_constants(kernel: &Kernel, offsets: &[Vec3], rest_density: f32) -> [f32; 3] {
    let w: f64 = offsets.iter().map(|p| kernel.w(p.length()) as f64).sum();
    let xg: f64 = offsets
        .iter()
        .map(|&p| -(p.dot(kernel.grad_w(p)) as f64))
        .sum();
    let correction = (3.0 * w / xg) as f32;
    let scaled = kernel.with_gradient_scale(correction);
    let eps = 0.01 * kernel.h as f64 * kernel.h as f64;
    let mut sum = 0.0f64;
    for &p in offsets {
        let g = scaled.grad_w(-p);
        for i in 0..3 {
            for j in (0..3).filter(|&j| j != i) {
                let (pi, pj) = (p[i] as f64, p[j] as f64);
                sum += pj * pj * pi / (p.length_squared() as f64 + eps) * g[i] as f64;
            }
        }
    }
    [
        (rest_density as f64 / w) as f32,
        correction,
        (2.0 * w / (sum / 6.0)) as f32,
    ]
}
