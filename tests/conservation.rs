//! Conservation and analytic flows: the momentum and angular momentum of two blocks colliding
//! without gravity or walls, and the viscosity against Stokes' first problem. Both paths.
//! `cargo test --release --test conservation -- --nocapture` prints the figures.

mod common;

use common::{run_to, scene, solver};
use glam::{DVec3, Vec3};

/// Two blocks of 1,500 particles each, 0.1 m apart, closing at 2 m/s with their centres
/// 5 cm apart across the line of approach (so the collision has angular momentum about z), in
/// a 1 m box without gravity: no particle comes within a support of a wall in 0.15 s.
fn collision() -> wgsph::Scene {
    scene(
        r#"
name = "collision"
[domain]
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]
[[fluid]]
min = [0.30, 0.40, 0.45]
max = [0.45, 0.50, 0.55]
velocity = [1.0, 0.0, 0.0]
[[fluid]]
min = [0.55, 0.45, 0.45]
max = [0.70, 0.55, 0.55]
velocity = [-1.0, 0.0, 0.0]
[physics]
particle_radius = 0.005
gravity = [0.0, 0.0, 0.0]
viscosity = 0.01
[time]
end = 0.15
"#,
    )
}

/// (momentum, angular momentum about the domain's centre, Σ m|v|, Σ m|x − c||v|) in f64.
fn moments(s: &wgsph::Snapshot, m: f64) -> (DVec3, DVec3, f64, f64) {
    let c = DVec3::splat(0.5);
    let (mut p, mut l, mut sp, mut sl) = (DVec3::ZERO, DVec3::ZERO, 0.0, 0.0);
    for (x, v) in s.positions.iter().zip(&s.velocities) {
        let (x, v) = (x.as_dvec3() - c, v.as_dvec3());
        p += m * v;
        l += m * x.cross(v);
        sp += m * v.length();
        sl += m * x.length() * v.length();
    }
    (p, l, sp, sl)
}

/// Pressure and viscous forces act in equal and opposite pairs along x_ij, so symplectic Euler
/// keeps Σ m v and Σ m x × v exactly, but for f32 rounding: each step rounds every velocity to
/// 2⁻²⁴ of itself, which over the run's ~10² steps and 3,000 particles summed in random
/// directions is ~10⁻⁶ of Σ m|v|. Bound: 10⁻⁵ of Σ m|v| (Σ m|x − c||v| for L). The collision
/// must also change the blocks' own momenta by far more than that.
fn conserves_momentum(gpu: bool) {
    let sc = collision();
    let Some((mut s, params)) = solver(&sc, gpu) else {
        return;
    };
    let m = params.particle_mass as f64;
    let start = s.snapshot().unwrap();
    let half = start.positions.len() / 2;
    let (p0, l0, sp0, sl0) = moments(&start, m);
    let steps = run_to(s.as_mut(), sc.time.end).len();
    let end = s.snapshot().unwrap();
    let (p1, l1, _, _) = moments(&end, m);
    // Block A (the first 1,500 ids) lost most of its x-momentum to the collision.
    let block_a = |snap: &wgsph::Snapshot| {
        snap.velocities[..half]
            .iter()
            .map(|v| v.x as f64)
            .sum::<f64>()
            * m
    };
    let (a0, a1) = (block_a(&start), block_a(&end));
    let (dp, dl) = ((p1 - p0).length() / sp0, (l1 - l0).length() / sl0);
    let walls = end
        .positions
        .iter()
        .map(|x| x.min_element().min((Vec3::ONE - *x).min_element()))
        .fold(f32::INFINITY, f32::min);
    eprintln!(
        "{}: {steps} steps; |ΔP| / Σm|v| = {dp:.2e}, |ΔL| / Σm|x−c||v| = {dl:.2e}; block A's \
         x-momentum {a0:.4} → {a1:.4} kg m/s; nearest wall {walls:.3} m",
        if gpu { "GPU" } else { "CPU" }
    );
    assert!(
        walls > 2.0 * params.support_radius,
        "a wall came within reach: {walls} m"
    );
    assert!(a1 < 0.5 * a0, "the blocks did not collide: {a0} → {a1}");
    assert!(dp < 1e-5, "momentum changed by {dp:e} of Σ m|v|");
    assert!(
        dl < 1e-5,
        "angular momentum changed by {dl:e} of Σ m|x − c||v|"
    );
}

#[test]
fn momentum_and_angular_momentum_are_conserved_on_the_cpu() {
    conserves_momentum(false);
}

#[test]
fn momentum_and_angular_momentum_are_conserved_on_the_gpu() {
    conserves_momentum(true);
}

/// Stokes' first problem: a layer moving at U over a no-slip floor, without gravity, has
/// u(y, t) = U erf(y / (2 √(ν t))). A 0.4 m long, 0.1 m deep, 0.24 m wide layer at U = 0.1 m/s
/// and ν = 0.01 m²/s, read at t = 0.1 s (√(ν t) = 3.2 spacings) in bins one spacing deep over
/// the middle 0.2 × 0.04 m, away from the ends and the no-slip side walls. The bins resolve the
/// boundary layer to about a tenth, so: every bin up to 0.06 m within 0.1 U of erf, and the
/// displacement thickness over those bins, Σ (1 − u/U) d, which grows as √ν, within 10 % of
/// erf's (a viscosity at half of ν, as before the lattice's Laplacian factor, gives −26 %).
fn stokes(gpu: bool) {
    let Some((worst, off)) = stokes_layer(gpu, 0.005, 0.24) else {
        return;
    };
    assert!(worst < 0.1, "the profile is {worst} U off Stokes' solution");
    assert!(
        off.abs() < 0.1,
        "the displacement thickness is {off:+.3} off Stokes' solution"
    );
}

/// Stokes' layer (above) at particle radius `r` in a domain `width` deep in z, read in bins one
/// spacing deep up to 6 cm over the middle 0.2 m × 4 cm: (the worst bin's |u − U erf| / U, the
/// relative error of the displacement thickness over the bins), or `None` without an adapter.
fn stokes_layer(gpu: bool, r: f64, width: f64) -> Option<(f64, f64)> {
    let sc = scene(&format!(
        r#"
name = "stokes"
[domain]
min = [0.0, 0.0, 0.0]
max = [1.0, 0.2, {width:?}]
[[fluid]]
min = [0.3, 0.0, 0.0]
max = [0.7, 0.1, {width:?}]
velocity = [0.1, 0.0, 0.0]
[physics]
particle_radius = {r:?}
gravity = [0.0, 0.0, 0.0]
viscosity = 0.01
[time]
end = 0.1
"#
    ));
    let (mut s, params) = solver(&sc, gpu)?;
    run_to(s.as_mut(), sc.time.end);
    let snap = s.snapshot().unwrap();
    let (u, nu, t, d) = (0.1f64, 0.01f64, sc.time.end, params.spacing() as f64);
    let bins = (0.06 / d).round() as usize;
    let mut sum = vec![0.0f64; bins];
    let mut count = vec![0usize; bins];
    let xs = snap.positions.iter().map(|x| x.x as f64);
    let mid = 0.5 * (xs.clone().fold(f64::INFINITY, f64::min) + xs.fold(0.0, f64::max));
    for (x, v) in snap.positions.iter().zip(&snap.velocities) {
        let k = (x.y as f64 / d) as usize;
        if (x.x as f64 - mid).abs() < 0.1 && (x.z as f64 - 0.5 * width).abs() < 0.02 && k < bins {
            sum[k] += v.x as f64;
            count[k] += 1;
        }
    }
    let mut worst = 0.0f64;
    let (mut displacement, mut exact_displacement) = (0.0, 0.0);
    for k in 0..bins {
        let y = (k as f64 + 0.5) * d;
        let measured = sum[k] / count[k] as f64;
        let exact = u * libm_erf(y / (2.0 * (nu * t).sqrt()));
        eprintln!("  y = {y:.4} m: u = {measured:.4} m/s, erf gives {exact:.4}");
        worst = worst.max((measured - exact).abs() / u);
        displacement += (1.0 - measured / u) * d;
        exact_displacement += (1.0 - exact / u) * d;
    }
    let off = displacement / exact_displacement - 1.0;
    eprintln!(
        "{}, r = {r} m: worst |u − U erf| = {worst:.3} U over y ≤ {:.3} m; displacement thickness over the bins {displacement:.4} m, erf's {exact_displacement:.4} m ({off:+.3})",
        if gpu { "GPU" } else { "CPU" },
        bins as f64 * d
    );
    Some((worst, off))
}

/// Resolution convergence: the same layer at r = 10, 6.25 and 5 mm (a spacing of 1/3.2,
/// 1/5.1 and 1/6.3 of √(νt)), in a domain 0.4 m deep in z that every lattice fills: the
/// displacement thickness's error shrinks at each refinement, and halving the spacing takes
/// off at least 40 % of it (first order in the spacing would take off half; measured 19.6 /
/// 11.1 / 8.1 %).
fn converges(gpu: bool) {
    let Some(errors) = [0.01, 0.00625, 0.005]
        .iter()
        .map(|&r| stokes_layer(gpu, r, 0.4).map(|e| e.1.abs()))
        .collect::<Option<Vec<f64>>>()
    else {
        return;
    };
    eprintln!("displacement thickness errors at r = 10 / 6.25 / 5 mm: {errors:.3?}");
    assert!(
        errors[0] > errors[1] && errors[1] > errors[2],
        "the error does not shrink with resolution: {errors:?}"
    );
    assert!(
        errors[2] < 0.6 * errors[0],
        "halving the spacing left {errors:?}"
    );
}

#[test]
fn stokes_layer_converges_with_resolution_on_the_cpu() {
    converges(false);
}

#[test]
fn stokes_layer_converges_with_resolution_on_the_gpu() {
    converges(true);
}

/// erf by Abramowitz and Stegun 7.1.26 (|error| < 1.5·10⁻⁷).
fn libm_erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let y = 1.0
        - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t
            + 0.254829592)
            * t
            * (-x * x).exp();
    y.copysign(x)
}

#[test]
fn viscosity_matches_stokes_first_problem_on_the_cpu() {
    stokes(false);
}

#[test]
fn viscosity_matches_stokes_first_problem_on_the_gpu() {
    stokes(true);
}
