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
