//! Hard cases (VALIDATION.md's table), each with its measured symptom printed and asserted.
//! Small scenes, release mode; the cheapest also run on the GPU path when an adapter exists.
//! `cargo test --release --test hard_cases -- --nocapture` prints the figures the README keeps.

mod common;

use common::scene;
use glam::Vec3;
use wgsph::cpu::CpuIisph;
use wgsph::gpu::GpuIisph;
use wgsph::sampling::sample;
use wgsph::{Params, Snapshot, Solver};

fn solver(sc: &wgsph::Scene, gpu: bool) -> Option<(Box<dyn Solver>, Params)> {
    let sampled = sample(sc);
    let params = Params::new(
        sc,
        sampled.fluid_positions.len(),
        sampled.boundary_positions.len(),
    );
    if gpu {
        let ctx = common::gpu()?;
        Some((
            Box::new(GpuIisph::new(ctx, params, sc.time.clone(), &sampled).unwrap()),
            params,
        ))
    } else {
        Some((
            Box::new(CpuIisph::new(params, sc.time.clone(), &sampled)),
            params,
        ))
    }
}

fn energy(s: &Snapshot, p: &Params) -> f64 {
    let m = p.particle_mass as f64;
    let g = p.gravity();
    s.positions
        .iter()
        .zip(&s.velocities)
        .map(|(x, v)| 0.5 * m * v.length_squared() as f64 - m * g.dot(*x) as f64)
        .sum()
}

fn dam_break(cfl: f64) -> wgsph::Scene {
    scene(&format!(
        r#"
name = "cfl"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.6, 0.3, 0.04]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.15, 0.04]
[physics]
particle_radius = 0.005
[time]
end = 0.6
cfl = {cfl}
dt_max = 0.02
"#
    ))
}

/// Large time steps: CFL 0.1 → 1.0 on a small dam break that hits the far wall. Symptoms:
/// iterations, particles put back from the walls, max speed, NaN. Returns the largest speed
/// and escapes per CFL.
fn large_time_steps() -> Vec<(f64, f32, u32)> {
    let mut out = Vec::new();
    for cfl in [0.1, 0.4, 1.0] {
        let sc = dam_break(cfl);
        let (mut s, _) = solver(&sc, false).unwrap();
        let (mut steps, mut it, mut escaped, mut vmax, mut capped) =
            (0u32, 0u64, 0u32, 0.0f32, 0u32);
        while s.time() < sc.time.end - 1e-9 {
            let st = s.step(sc.time.end - s.time()).expect("no NaN");
            steps += 1;
            it += st.iterations as u64;
            escaped += st.escaped;
            capped += st.hit_iteration_cap as u32;
            vmax = vmax.max(st.max_speed as f32);
        }
        let n = s.fluid_count();
        eprintln!(
            "CFL {cfl}: {steps} steps, {:.2} iterations/step, {capped} at the cap, max |v| {vmax:.3} m/s, {escaped} of {n} put back from walls",
            it as f64 / steps as f64
        );
        let snap = s.snapshot().unwrap();
        // Never lost: every particle is still there, finite and inside the domain.
        assert_eq!(snap.positions.len(), n);
        assert!(snap.positions.iter().all(|x| x.is_finite()
            && x.cmpge(Vec3::ZERO).all()
            && x.cmple(Vec3::new(0.6, 0.3, 0.04)).all()));
        out.push((cfl, vmax, escaped));
    }
    out
}

#[test]
fn large_time_steps_run_without_nan_and_lose_nothing() {
    // `large_time_steps` asserts the absence of NaN and that every particle is inside the
    // domain; escapes are counted (the ignored test below holds them to zero).
    assert_eq!(large_time_steps().len(), 3);
}

/// VALIDATION.md's symptom: no particle faster than 1.1 × the fastest the flow can be. For a
/// dam break that is the Ritter front speed 2 √(g h0) = 2.43 m/s here. Known problem (issue 6):
/// single particles squeezed against the walls reach 3.6 m/s, and some pass them.
#[test]
#[ignore = "known problem, issue 6: wall-squeezed particles exceed the Ritter speed and pass walls"]
fn large_time_steps_keep_speeds_below_the_ritter_bound_and_nothing_passes_walls() {
    let bound = 1.1 * 2.0 * (9.81f32 * 0.15).sqrt();
    for (cfl, vmax, escaped) in large_time_steps() {
        assert!(
            vmax <= bound,
            "CFL {cfl}: max speed {vmax} exceeds 1.1 · 2√(g h0) = {bound}"
        );
        assert_eq!(escaped, 0, "CFL {cfl}: particles passed the walls");
    }
}

/// A column of `layers` (4 × 4 particles across, ν = 0.01) settled for 1 s: iterations per
/// step and the bottom layer's mean pressure over t ∈ [0.8, 1] s against ρ0 g (H − d/2).
fn column(layers: usize) -> (f64, f64) {
    {
        let d = 0.01;
        let h = layers as f64 * d;
        let sc = scene(&format!(
            r#"
name = "column"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.04, {top}, 0.04]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.04, {h}, 0.04]
[physics]
particle_radius = 0.005
viscosity = 0.01
[solver]
max_density_error = 1e-5
max_iterations = 1000
[time]
end = 1.0
dt_max = 0.0005
"#,
            top = h + 0.05
        ));
        let (mut s, params) = solver(&sc, false).unwrap();
        let (mut steps, mut it) = (0u32, 0u64);
        let mut bottom = Vec::new();
        while s.time() < 1.0 - 1e-9 {
            let st = s.step(1.0 - s.time()).unwrap();
            steps += 1;
            it += st.iterations as u64;
            if s.time() > 0.8 {
                let snap = s.snapshot().unwrap();
                let (sum, count) = snap
                    .positions
                    .iter()
                    .zip(&snap.pressures)
                    .filter(|(x, _)| x.y < d as f32)
                    .fold((0.0f64, 0usize), |(a, c), (_, p)| (a + *p as f64, c + 1));
                bottom.push(sum / count as f64);
            }
        }
        let p_ref = params.rest_density as f64 * 9.81 * h;
        // The bottom layer sits at y = d/2: its hydrostatic pressure is ρ0 g (H − d/2).
        let ratio =
            bottom.iter().sum::<f64>() / bottom.len() as f64 / (p_ref * (1.0 - 0.5 * d / h));
        let iterations = it as f64 / steps as f64;
        eprintln!(
            "{layers} layers: {iterations:.1} iterations/step, bottom-layer pressure {ratio:.3} ρ0 g (H − d/2) over t ∈ [0.8, 1] s"
        );
        (iterations, ratio)
    }
}

#[test]
fn deep_columns_of_10_and_20_layers_hold_the_hydrostatic_bottom_pressure() {
    let (i10, r10) = column(10);
    let (i20, r20) = column(20);
    for (layers, r) in [(10, r10), (20, r20)] {
        assert!(
            (r - 1.0).abs() < 0.05,
            "{layers} layers: bottom pressure ratio {r}"
        );
    }
    // Jacobi's smooth mode: iterations grow with depth.
    assert!(i20 > 1.5 * i10, "iterations {i10} → {i20}");
}

/// 40 layers settle more slowly (Jacobi's smooth mode): after 1 s the bottom is 5.3 % low
/// (the 30-layer column of tests/hydrostatic.rs reaches 2.7 % after 3 s). Known problem.
#[test]
#[ignore = "known problem, issue 6: a 40-layer column is 5.3 % low after 1 s of settling"]
fn a_deep_column_of_40_layers_holds_the_hydrostatic_bottom_pressure() {
    let (_, r) = column(40);
    assert!(
        (r - 1.0).abs() < 0.05,
        "40 layers: bottom pressure ratio {r}"
    );
}

/// A block thrown at 4 m/s against a wall: (escapes, largest compression, front x).
fn impact() -> (u32, f64, f32, usize) {
    let sc = scene(
        r#"
name = "impact"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.2, 0.04]
[[fluid]]
min = [0.2, 0.0, 0.0]
max = [0.3, 0.1, 0.04]
velocity = [4.0, 0.0, 0.0]
[physics]
particle_radius = 0.005
[time]
end = 0.15
"#,
    );
    let (mut s, params) = solver(&sc, false).unwrap();
    let (mut escaped, mut worst) = (0u32, 0.0f64);
    while s.time() < sc.time.end - 1e-9 {
        let st = s.step(sc.time.end - s.time()).expect("no NaN");
        escaped += st.escaped;
        worst = worst.max(st.compression_max);
    }
    let snap = s.snapshot().unwrap();
    let xmax = snap.positions.iter().map(|x| x.x).fold(f32::MIN, f32::max);
    eprintln!(
        "impact at 4 m/s: {escaped} of {} put back from walls, largest compression {:.2} %, front x {xmax:.4} (wall 0.4)",
        s.fluid_count(),
        100.0 * worst
    );
    let _ = params;
    (escaped, worst, xmax, s.fluid_count())
}

#[test]
fn a_fast_block_hits_a_wall_without_nan_or_loss() {
    let (_, worst, xmax, _) = impact();
    assert!(xmax <= 0.4, "every particle is inside the domain");
    assert!(worst < 0.5, "compression {worst}");
}

#[test]
#[ignore = "known problem, issue 6: 46 of 400 particles pass the wall in a 4 m/s impact"]
fn nothing_passes_the_wall_in_a_fast_impact() {
    let (escaped, ..) = impact();
    assert_eq!(escaped, 0);
}

/// The double dam break: two blocks in opposite corners, symmetric under a half turn about the
/// vertical axis, so horizontal momentum stays 0; with viscosity and no inflow the energy
/// never rises (beyond f32 noise).
#[test]
fn double_dam_break_keeps_symmetry_and_loses_energy() {
    for gpu in [false, true] {
        let mut sc = wgsph::Scene::load("double-dam-break").unwrap();
        sc.time.end = if gpu { 0.3 } else { 1.0 };
        let Some((mut s, params)) = solver(&sc, gpu) else {
            continue;
        };
        let mut e_prev = energy(&s.snapshot().unwrap(), &params);
        let e0 = e_prev;
        let (mut worst_p, mut worst_rise) = (0.0f64, 0.0f64);
        let mut next = 0.05;
        while s.time() < sc.time.end - 1e-9 {
            s.step(next - s.time()).unwrap();
            if s.time() >= next - 1e-9 {
                next += 0.05;
                let snap = s.snapshot().unwrap();
                let m = params.particle_mass as f64;
                let p: Vec3 = snap.velocities.iter().copied().sum();
                let scale: f64 = snap.velocities.iter().map(|v| v.length() as f64).sum();
                let horizontal = (p.x as f64).hypot(p.z as f64) / scale.max(1e-12);
                worst_p = worst_p.max(horizontal);
                let e = energy(&snap, &params);
                worst_rise = worst_rise.max((e - e_prev) / e0.abs());
                e_prev = e;
                let _ = m;
            }
        }
        eprintln!(
            "double dam break ({}): |horizontal momentum| ≤ {worst_p:.2e} of Σ m|v|, largest energy rise between frames {worst_rise:.2e} of E0",
            if gpu { "gpu" } else { "cpu" }
        );
        assert!(worst_p < 1e-2, "horizontal momentum {worst_p}");
        assert!(worst_rise < 1e-3, "energy rose by {worst_rise} of E0");
    }
}

/// A one-particle-thick sheet in free fall: no compression, so p = 0 and the speed is g t.
#[test]
fn a_thin_sheet_falls_without_pressure() {
    let sc = scene(
        r#"
name = "sheet"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.3, 1.0, 0.3]
[[fluid]]
min = [0.05, 0.9, 0.05]
max = [0.25, 0.91, 0.25]
[physics]
particle_radius = 0.005
[time]
end = 0.2
"#,
    );
    let (mut s, _) = solver(&sc, false).unwrap();
    let mut pmax = 0.0f32;
    while s.time() < sc.time.end - 1e-9 {
        let st = s.step(sc.time.end - s.time()).unwrap();
        let snap = s.snapshot().unwrap();
        pmax = pmax.max(snap.pressures.iter().copied().fold(0.0, f32::max));
        let expected = 9.81 * s.time() as f32;
        assert!(
            (st.max_speed as f32 - expected).abs() <= 1e-3 * expected + 1e-4,
            "speed {} vs g t {expected}",
            st.max_speed
        );
    }
    eprintln!(
        "thin sheet of {} particles: max pressure {pmax:.3e} Pa over 0.2 s of free fall",
        s.fluid_count()
    );
    assert!(pmax < 1.0, "a sheet in free fall got pressure {pmax}");
}

/// A block resting in a corner: corner particles keep ρ within 1 % of ρ0; none leaks.
#[test]
fn corner_particles_keep_their_density() {
    let sc = scene(
        r#"
name = "corner"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.2, 0.2]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.06, 0.06]
[physics]
particle_radius = 0.005
viscosity = 0.01
[solver]
max_density_error = 1e-4
[time]
end = 0.3
"#,
    );
    let (mut s, params) = solver(&sc, false).unwrap();
    let mut escaped = 0;
    while s.time() < sc.time.end - 1e-9 {
        escaped += s.step(sc.time.end - s.time()).unwrap().escaped;
    }
    let snap = s.snapshot().unwrap();
    let rho0 = params.rest_density;
    // The particle nearest the domain's corner.
    let (k, _) = snap
        .positions
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.length().total_cmp(&b.1.length()))
        .unwrap();
    let err = (snap.densities[k] / rho0 - 1.0).abs();
    eprintln!(
        "corner particle after 0.3 s: ρ/ρ0 − 1 = {:+.3e}, {escaped} put back",
        snap.densities[k] / rho0 - 1.0
    );
    assert!(err < 0.01);
    assert_eq!(escaped, 0);
}

/// Still water for 10⁴ steps (10³ on the GPU, lavapipe is slow): (surface drift, largest
/// energy rise, worst mean density error after 100 steps, escapes, E0).
fn still_water(gpu: bool) -> Option<(f32, f64, f64, u32, f64)> {
    {
        let steps = if gpu { 1_000 } else { 10_000 };
        let sc = scene(
            r#"
name = "pool"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.1, 0.06]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.04, 0.06]
[physics]
particle_radius = 0.005
viscosity = 0.01
[solver]
max_density_error = 1e-4
[time]
end = 100.0
dt = 0.001
"#,
        );
        let (mut s, params) = solver(&sc, gpu)?;
        let start = s.snapshot().unwrap();
        let e0 = energy(&start, &params);
        let surface = |snap: &Snapshot| snap.positions.iter().map(|x| x.y).fold(f32::MIN, f32::max);
        let top0 = surface(&start);
        let (mut worst_err, mut worst_e) = (0.0f64, f64::MIN);
        let mut escaped = 0;
        for k in 0..steps {
            let st = s.step(1.0).unwrap();
            escaped += st.escaped;
            if k >= 100 {
                worst_err = worst_err.max(st.density_error_mean);
            }
            if k % 500 == 499 {
                worst_e = worst_e.max(energy(&s.snapshot().unwrap(), &params) - e0);
            }
        }
        let end = s.snapshot().unwrap();
        let drift = surface(&end) - top0;
        let vmax = end
            .velocities
            .iter()
            .map(|v| v.length())
            .fold(0.0f32, f32::max);
        eprintln!(
            "still water ({}), {steps} steps: surface drift {drift:+.2e} m (d = 0.01), largest energy change {worst_e:+.3e} J (E0 = {e0:.4} J), max |v| {vmax:.2e} m/s, worst mean density error {worst_err:.2e}, {escaped} put back",
            if gpu { "gpu" } else { "cpu" }
        );
        Some((drift, worst_e, worst_err, escaped, e0))
    }
}

#[test]
fn still_water_does_not_drift_or_leak_for_ten_thousand_steps() {
    for gpu in [false, true] {
        let Some((drift, _, worst_err, escaped, _)) = still_water(gpu) else {
            continue;
        };
        assert!(drift.abs() < 0.1 * 0.01, "surface drifted {drift}");
        assert!(
            worst_err <= 1e-4 + 1e-9,
            "density error {worst_err} above η"
        );
        assert_eq!(escaped, 0);
    }
}

/// The solve only corrects compression (s_i = min(ρ0 − ρ_i, 0) − Δt ∇·v*), so resting water
/// may expand slightly: over 10⁴ steps its centre of mass rises by 40 µm (0.004 d), an energy
/// gain of 2e-3 of E0. Known problem.
#[test]
#[ignore = "known problem, issue 6: still water gains 2e-3 of its energy over 1e4 steps (slow expansion)"]
fn still_water_never_gains_energy() {
    let (_, rise, ..) = still_water(false).unwrap();
    let e0 = still_water(false).unwrap().4;
    // f32 positions allow ~1e-6 of E0.
    assert!(rise < 1e-6 * e0.abs(), "energy rose by {rise}");
}
