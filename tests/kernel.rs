//! Invariants of the smoothing kernels: Wendland C2 (the default) and the cubic spline.

use glam::Vec3;
use wgsph::kernel::Kernel;

/// Both kernels at support radius h, with a name for the messages.
fn kernels(h: f32) -> [(&'static str, Kernel); 2] {
    [("wendland", Kernel::wendland(h)), ("cubic", Kernel::new(h))]
}

/// Lattice sums over the sites within the support of the origin, at spacing d and h = 2d.
fn lattice(d: f32) -> Vec<Vec3> {
    let mut v = Vec::new();
    for z in -3i32..=3 {
        for y in -3i32..=3 {
            for x in -3i32..=3 {
                v.push(Vec3::new(x as f32, y as f32, z as f32) * d);
            }
        }
    }
    v
}

#[test]
fn partition_of_unity_on_the_lattice() {
    let d = 0.01f32;
    // Lattice quadrature of ∫ W = 1 at h = 2d, computed in f64: the cubic spline's is exact to
    // ~1e-5 (1.000004); Wendland C2's support holds fewer sites and over-counts by 3.4 %
    // (1.033843), which is why the mass comes from the lattice sum (`sampling`), not from d³.
    for ((name, k), expected) in kernels(2.0 * d).into_iter().zip([1.033843, 1.000004]) {
        let sum: f64 = lattice(d)
            .iter()
            .map(|x| (d * d * d * k.w(x.length())) as f64)
            .sum();
        // The rest is f32 rounding of 27 terms.
        assert!((sum - expected).abs() < 1e-4, "{name}: Σ V W = {sum}");
    }
}

#[test]
fn gradients_cancel_on_the_lattice() {
    let d = 0.01f32;
    for (name, k) in kernels(2.0 * d) {
        let mut sum = Vec3::ZERO;
        let mut scale = 0.0f32;
        for x in lattice(d) {
            let g = k.grad_w(x);
            sum += g;
            scale += g.length();
        }
        // Exact cancellation by symmetry; f32 rounding of terms of size `scale` remains.
        assert!(
            sum.length() <= 1e-6 * scale,
            "{name}: Σ ∇W = {sum:?} against Σ|∇W| = {scale}"
        );
        assert!(scale > 0.0);
    }
}

#[test]
fn kernel_is_nonnegative_compact_and_normalised() {
    let h = 0.02f32;
    for (name, k) in kernels(h) {
        let n = 20_000;
        let mut integral = 0.0f64;
        for s in 0..n {
            let r = (s as f32 + 0.5) / n as f32 * 1.2 * h;
            let w = k.w(r);
            assert!(w >= 0.0, "{name}: W({r}) = {w}");
            assert!(k.grad_factor(r) <= 0.0, "{name}: F({r}) > 0");
            if r >= h {
                assert_eq!(w, 0.0, "{name}: W must vanish beyond the support");
                assert_eq!(k.grad_factor(r), 0.0);
            }
            integral += 4.0
                * std::f64::consts::PI
                * (r as f64).powi(2)
                * w as f64
                * (1.2 * h as f64 / n as f64);
        }
        // Midpoint quadrature with 20k radial cells: error far below 1e-4.
        assert!((integral - 1.0).abs() < 1e-4, "{name}: ∫ W dV = {integral}");
        // Continuous at q = ½ (the cubic spline's knot) and vanishing at the edge.
        let a = k.w(0.5 * h * (1.0 - 1e-6));
        let b = k.w(0.5 * h * (1.0 + 1e-6));
        assert!((a - b).abs() <= 1e-4 * a, "{name}");
        assert!(k.w(h * (1.0 - 1e-3)) <= 1e-6 * k.w_zero(), "{name}");
    }
}

#[test]
fn gradient_matches_finite_differences() {
    let h = 0.02f32;
    for (name, k) in kernels(h) {
        for &(x, y, z) in &[
            (0.003, 0.001, -0.002),
            (0.008, -0.006, 0.004),
            (0.012, 0.004, 0.001),
            (-0.002, 0.015, 0.003),
        ] {
            let p = Vec3::new(x, y, z);
            let g = k.grad_w(p);
            let e = 1e-5f32;
            for a in 0..3 {
                let mut dp = Vec3::ZERO;
                dp[a] = e;
                let fd = (k.w((p + dp).length()) - k.w((p - dp).length())) / (2.0 * e);
                // Central differences in f32 with step 1e-5 m: relative error ~1e-3 of the
                // gradient's magnitude (W ~ 1e5, so rounding of W alone is ~1e-2 / 2e-5).
                assert!(
                    (fd - g[a]).abs() <= 2e-3 * g.length(),
                    "{name}, axis {a}: fd {fd} vs {}",
                    g[a]
                );
            }
        }
    }
}

/// The lattice correction c is computed from the x–x moment alone; that one scalar must make
/// the whole moment tensor −Σ V x ⊗ ∇W the identity (isotropy of the cubic lattice: equal
/// diagonal, vanishing off-diagonal terms), so the corrected gradient of any linear field is
/// exact, not only of f = x. The raw kernels' own errors are pinned to their f64 values.
#[test]
fn corrected_gradient_is_exact_for_linear_fields_on_the_lattice() {
    let d = 0.01f32;
    // Uncorrected at h = 2d (f64): Wendland C2 under-estimates gradients by 5.0 % (1/c =
    // 0.95016), the cubic spline over-estimates them by 2.0 % (1.0201).
    for ((name, raw), expected) in kernels(2.0 * d).into_iter().zip([0.95016, 1.0201]) {
        let c = wgsph::kernel::lattice_gradient_correction(&raw, d);
        assert!(
            (1.0 / c - expected).abs() < 1e-3,
            "{name}: 1/c = {}",
            1.0 / c
        );
        let k = raw.with_gradient_scale(c);
        let v = 1.0 / lattice(d).iter().map(|x| k.w(x.length())).sum::<f32>();
        // The moment tensor M_ab = −Σ V x_a ∂W/∂x_b.
        let mut m = [[0.0f64; 3]; 3];
        for x in lattice(d) {
            let g = k.grad_w(x);
            for a in 0..3 {
                for b in 0..3 {
                    m[a][b] -= (v * x[a] * g[b]) as f64;
                }
            }
        }
        for a in 0..3 {
            for b in 0..3 {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!(
                    (m[a][b] - want).abs() < 1e-5,
                    "{name}: M[{a}][{b}] = {}",
                    m[a][b]
                );
            }
        }
        // So a generic linear field's gradient comes out exact in every component.
        let grad = [2.0f64, -3.0, 0.5];
        let field =
            |x: glam::Vec3| grad[0] * x.x as f64 + grad[1] * x.y as f64 + grad[2] * x.z as f64;
        for b in 0..3 {
            let g: f64 = lattice(d)
                .iter()
                .map(|&x| -(v as f64) * field(x) * k.grad_w(x)[b] as f64)
                .sum();
            assert!(
                (g - grad[b]).abs() < 1e-4,
                "{name}: ∂f/∂x_{b} = {g}, not {}",
                grad[b]
            );
        }
    }
}

/// The list build's fused evaluation is `w` and `grad_factor` bit for bit, across the support
/// (both branches, r = 0, the edge and beyond).
#[test]
fn fused_w_and_gradient_equal_the_separate_ones_exactly() {
    for (name, k) in kernels(0.02) {
        let k = k.with_gradient_scale(1.0201);
        for i in 0..=20_000 {
            let r = 0.02 * 1.1 * i as f32 / 20_000.0;
            let (w, g) = k.w_and_grad_factor(r);
            assert_eq!(w.to_bits(), k.w(r).to_bits(), "{name}: W at r = {r}");
            assert_eq!(
                g.to_bits(),
                k.grad_factor(r).to_bits(),
                "{name}: F at r = {r}"
            );
        }
    }
}

/// The list build's lane evaluation (`Kernel::wendland_lanes`) is the scalar `w_and_grad_factor`
/// of √r² bit for bit in every lane, across the support (r = 0, the edge and beyond), and the
/// cubic spline has none (its lists take the scalar path).
#[test]
fn lane_kernel_equals_the_scalar_one_exactly() {
    let k = Kernel::wendland(0.02).with_gradient_scale(1.0201);
    for i in (0..=20_000).step_by(4) {
        let r2: [f32; 4] = std::array::from_fn(|l| {
            let r = 0.02 * 1.1 * (i + l) as f32 / 20_000.0;
            r * r
        });
        let (w, g) = k.wendland_lanes(wide::f32x4::from(r2)).unwrap();
        let (w, g) = (w.to_array(), g.to_array());
        for l in 0..4 {
            let (ws, gs) = k.w_and_grad_factor(r2[l].sqrt());
            assert_eq!(w[l].to_bits(), ws.to_bits(), "W at r² = {}", r2[l]);
            assert_eq!(g[l].to_bits(), gs.to_bits(), "F at r² = {}", r2[l]);
        }
    }
    assert!(Kernel::new(0.02)
        .wendland_lanes(wide::f32x4::splat(0.0))
        .is_none());
}

/// The lattice the fluid starts on, held by a uniform pressure p, is a stable rest state for
/// the default kernel and support, and not for the cubic spline or a wider Wendland support.
///
/// A displacement δ_j = ε e^{ik·x_j} with k on the Brillouin zone's boundary changes no density
/// to first order (Σ_j ∇W_ij sin(k·x_ij) = 0 there), so the pressure solve cannot resist it:
/// only the uniform pressure's term acts, m δẍ = −(2 p m / ρ0²) D(k) δ with
/// D(k) = Σ_j H_W(x_j) (1 − cos k·x_j), H_W the Hessian of W. The lattice is stable where D is
/// positive definite. Over k ∈ {0, π/2, π}³/d (26 modes) the least eigenvalue of D over its
/// largest is +0.008 for Wendland C2 at 2 d (the default) and +0.007 at 2.1 d, but −0.055 at
/// 2.4 d, and −0.032 for the cubic spline at 2 d: the growth `docs/wall-pressure.md` measures
/// in still columns at 2.2–2.6 d and with the cubic spline. Its e-folding time at the foot of a
/// 30-layer column is printed.
#[test]
fn the_lattice_under_pressure_is_stable_at_the_default_support_only() {
    let d = 0.01f32;
    let (wendland, wide, cubic) = (
        stiffness(&Kernel::wendland(2.0 * d), d),
        stiffness(&Kernel::wendland(2.4 * d), d),
        stiffness(&Kernel::new(2.0 * d), d),
    );
    let nearly = stiffness(&Kernel::wendland(2.1 * d), d);
    // Growth rate of the worst mode at 2.4 d: σ² = 2 p m |λ| / ρ0², p = ρ0 g · 0.3 m.
    let (rho0, p) = (1000.0f64, 1000.0 * 9.81 * 0.3);
    let mass = wgsph::kernel::lattice_mass(&Kernel::wendland(2.4 * d), d, rho0 as f32) as f64;
    let sigma = (2.0 * p * mass * -wide.0 / (rho0 * rho0)).sqrt();
    eprintln!(
        "least / largest eigenvalue of D: Wendland 2 d {:+.4}, 2.1 d {:+.4}, 2.4 d {:+.4}, \
         cubic spline 2 d {:+.4}; at 2.4 d the worst mode grows e-fold in {:.1} ms at {p:.0} Pa",
        wendland.0 / wendland.1,
        nearly.0 / nearly.1,
        wide.0 / wide.1,
        cubic.0 / cubic.1,
        1e3 / sigma
    );
    assert!(wendland.0 / wendland.1 > 0.003 && nearly.0 / nearly.1 > 0.003);
    assert!(wide.0 / wide.1 < -0.03 && cubic.0 / cubic.1 < -0.01);
}

/// (least, largest) eigenvalue of D(k) = Σ_j H_W(x_j)(1 − cos k·x_j) over the simple cubic
/// lattice of spacing d and k ∈ {0, π/2, π}³/d less the origin (1/m⁵).
fn stiffness(kernel: &Kernel, d: f32) -> (f64, f64) {
    let reach = (kernel.h / d).ceil() as i32;
    let mut sites = Vec::new();
    for x in -reach..=reach {
        for y in -reach..=reach {
            for z in -reach..=reach {
                let s = glam::DVec3::new(x as f64, y as f64, z as f64) * d as f64;
                if s.length() > 0.0 && s.length() < kernel.h as f64 {
                    sites.push((s, hessian(kernel, s)));
                }
            }
        }
    }
    let (mut least, mut largest) = (f64::INFINITY, f64::NEG_INFINITY);
    for m in 1..27 {
        let k = glam::DVec3::new((m % 3) as f64, (m / 3 % 3) as f64, (m / 9) as f64)
            * (std::f64::consts::FRAC_PI_2 / d as f64);
        let mut dk = glam::DMat3::ZERO;
        for (s, h) in &sites {
            dk += *h * (1.0 - k.dot(*s).cos());
        }
        let (lo, hi) = eigen_range(dk);
        least = least.min(lo);
        largest = largest.max(hi);
    }
    (least, largest)
}

/// The Hessian of W at the offset x: ∇W = F(r) x, so H = F I + (F'(r)/r) x xᵀ, with F' by a
/// central difference of ±10⁻³ h.
fn hessian(kernel: &Kernel, x: glam::DVec3) -> glam::DMat3 {
    let r = x.length();
    let e = 1e-3 * kernel.h as f64;
    let f = |r: f64| kernel.grad_factor(r as f32) as f64;
    let df = (f(r + e) - f(r - e)) / (2.0 * e);
    let outer = glam::DMat3::from_cols(x * x.x, x * x.y, x * x.z);
    glam::DMat3::from_diagonal(glam::DVec3::splat(f(r))) + outer * (df / r)
}

/// The least and largest eigenvalue of a symmetric 3 × 3 matrix (the characteristic cubic's
/// trigonometric roots).
fn eigen_range(m: glam::DMat3) -> (f64, f64) {
    let a = m.to_cols_array_2d();
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    let p = ((0..3).map(|i| (a[i][i] - q).powi(2)).sum::<f64>() + 2.0 * off) / 6.0;
    let p = p.sqrt();
    if p < 1e-300 {
        return (q, q);
    }
    let b = glam::DMat3::from_cols_array_2d(&a) - glam::DMat3::from_diagonal(glam::DVec3::splat(q));
    let r = ((b * (1.0 / p)).determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let hi = q + 2.0 * p * phi.cos();
    let lo = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    (lo, hi)
}

/// The BCC crystal (`physics.lattice = "bcc"`) at its support of 2.4 d is stable under
/// pressure where the simple cubic lattice is not: over k on a 9³ grid of its cubic cell's
/// reciprocal (the modes that change nothing skipped), D(k) has no negative eigenvalue, nor
/// with the crystal stretched 3 % along an axis (the most `lattice::MAX_STRETCH` lets a
/// domain's crystal stretch) or squeezed 5 % along two; stretched 6 % along two it has.
#[test]
fn the_bcc_crystal_under_pressure_is_stable_at_its_support() {
    let d = 0.01f64;
    let kernel = Kernel::wendland((wgsph::lattice::Lattice::Bcc.support() * d) as f32);
    let s = wgsph::lattice::Crystal::unstretched_step(d);
    let least = |stretch: [f64; 3]| {
        let step = std::array::from_fn(|a| s * stretch[a]);
        let c = wgsph::lattice::Crystal {
            origin: [0.0; 3],
            step,
            layers: [1; 3],
        };
        least_over_largest(&kernel, &c.offsets(kernel.h as f64), step)
    };
    let rows = [
        ("unstretched", [1.0, 1.0, 1.0]),
        ("x +3 %", [1.03, 1.0, 1.0]),
        ("x, z −5 %", [0.95, 1.0, 0.95]),
        ("x, z +6 %", [1.06, 1.0, 1.06]),
    ]
    .map(|(name, st)| (name, least(st)));
    eprintln!("least / largest eigenvalue of D on the BCC crystal at 2.4 d: {rows:?}");
    for (name, e) in &rows[..3] {
        assert!(*e > -1e-6, "{name}: {e}");
    }
    assert!(rows[3].1 < -0.005, "stretched 6 %: {}", rows[3].1);
}

/// The simple cubic lattice stretched or squeezed along an axis, as a domain whose length is
/// not a whole number of spacings has it (`lattice::cubic_steps`).
fn stretched_cubic_least(kernel: &Kernel, d: f64, stretch: [f64; 3]) -> f64 {
    let step: [f64; 3] = std::array::from_fn(|a| d * stretch[a]);
    least_over_largest(
        kernel,
        &wgsph::lattice::cubic_offsets(step, kernel.h as f64),
        step,
    )
}

/// Least over largest eigenvalue of D(k) for the lattice of `offsets` (cells of `step`), over
/// k on a 9³ grid of the positive octant of the cell's reciprocal, the modes that change
/// nothing skipped.
fn least_over_largest(kernel: &Kernel, offsets: &[glam::Vec3], step: [f64; 3]) -> f64 {
    let sites: Vec<(glam::DVec3, glam::DMat3)> = offsets
        .iter()
        .filter(|p| p.length() > 0.0)
        .map(|p| {
            let x = p.as_dvec3();
            (x, hessian(kernel, x))
        })
        .collect();
    let (mut least, mut largest) = (f64::INFINITY, 0.0f64);
    let n = 8;
    for m in 1..(n + 1) * (n + 1) * (n + 1) {
        let i = [m % (n + 1), m / (n + 1) % (n + 1), m / (n + 1) / (n + 1)];
        let k = glam::DVec3::from_array(std::array::from_fn(|a| {
            i[a] as f64 / n as f64 * std::f64::consts::PI / step[a]
        }));
        let mut dk = glam::DMat3::ZERO;
        for (x, h) in &sites {
            dk += *h * (1.0 - k.dot(*x).cos());
        }
        let (lo, hi) = eigen_range(dk);
        largest = largest.max(hi);
        if hi > 1e-9 * largest {
            least = least.min(lo);
        }
    }
    least / largest
}

/// A domain whose length is not a whole number of spacings stretches the simple cubic lattice
/// (`lattice::cubic_steps`) by at most 1/(2n) for n layers. At Wendland C2's 2 d the lattice
/// stays stable under pressure for squeezes to 8 % and stretches to 6 % (a domain 9 spacings
/// across or more), and is not at a squeeze of 10 % or a stretch of 7 %. On this finer scan the
/// unstretched lattice's least eigenvalue is +0.0006 of the largest (the 3³ scan above: +0.008).
#[test]
fn the_stretched_simple_cubic_lattice_under_pressure() {
    let d = 0.01f64;
    let kernel = Kernel::wendland((2.0 * d) as f32);
    let least = |s: f64| (s, stretched_cubic_least(&kernel, d, [s, 1.0, 1.0]));
    let stable = [1.0, 1.013, 0.987, 1.03, 0.97, 1.06, 0.95, 0.92].map(least);
    let unstable = [1.07, 1.1, 0.9].map(least);
    eprintln!(
        "least / largest eigenvalue of D, simple cubic stretched along x: {stable:?}, {unstable:?}"
    );
    for (s, e) in &stable {
        assert!(*e > 0.0, "stretched ×{s}: {e}");
    }
    for (s, e) in &unstable {
        assert!(*e < -0.002, "stretched ×{s}: {e}");
    }
}
