//! Water at rest stays at rest at the default settings: still columns 30 layers deep (r = 5 mm,
//! ν = 0 and 0.01 m²/s) of 4 × 4 and 10 × 10 particles across keep the hydrostatic pressure,
//! stop moving and keep their surface, with no step at the iteration cap; and the
//! `hydrostatic` preset (10 × 4 across, 3 s) does too, with its energy falling and η met every
//! step. With `physics.kernel = "cubic"` the viscous columns do, the inviscid ones do not.

mod common;

use wgsph::scene::KernelShape;
use wgsph::{Scene, Snapshot, Solver};

/// What a still column measured at its end.
struct Column {
    /// Largest particle speed (m/s).
    vmax: f32,
    /// Largest departure of a layer's mean pressure from ρ0 g (H − y) over the layers at least
    /// one support radius from the floor and the surface, as a fraction of ρ0 g H.
    layer_error: f64,
    /// Mean iterations per step after 0.5 s, and steps at the cap after 0.5 s.
    iterations: f64,
    capped: u32,
    /// Mean height change of the top layer (spacings).
    surface: f64,
}

/// Layer-averaged pressure against ρ0 g (H − y) for the layers of `snap` whose mean height is
/// at least `margin` from the floor and from the surface at `height`: the largest departure as
/// a fraction of ρ0 g H.
fn layer_error(snap: &Snapshot, height: f64, d: f64, margin: f64, rho_g: f64) -> f64 {
    let layers = (height / d).round() as usize;
    let mut worst = 0.0f64;
    for l in 0..layers {
        let (lo, hi) = (l as f64 * d, (l + 1) as f64 * d);
        let ids: Vec<usize> = (0..snap.positions.len())
            .filter(|&i| (lo..hi).contains(&(snap.positions[i].y as f64)))
            .collect();
        if ids.is_empty() {
            continue;
        }
        let y = ids.iter().map(|&i| snap.positions[i].y as f64).sum::<f64>() / ids.len() as f64;
        if y < margin || y > height - margin {
            continue;
        }
        let p = ids.iter().map(|&i| snap.pressures[i] as f64).sum::<f64>() / ids.len() as f64;
        worst = worst.max((p - rho_g * (height - y)).abs() / (rho_g * height));
    }
    worst
}

/// A column `across` × `across` particles wide and 30 layers deep with viscosity `nu`, the
/// kernel `kernel` and the default solver and time settings, run for 2 s with frames every
/// 1/30 s bounding the steps as a run does.
fn still_column(across: usize, nu: f64, kernel: KernelShape) -> Column {
    still_column_of(across, 30, nu, kernel)
}

/// The same with `layers` layers.
fn still_column_of(across: usize, layers: usize, nu: f64, kernel: KernelShape) -> Column {
    let mut scene = common::column_scene(across, layers, nu, 2.0);
    scene.physics.kernel = kernel;
    still_column_in(scene, across, layers)
}

/// The same for a column scene of `across` × `across` × `layers` set up by the caller.
fn still_column_in(scene: Scene, across: usize, layers: usize) -> Column {
    let (nu, kernel) = (scene.physics.viscosity, scene.physics.kernel);
    let d = 0.01f64;
    let h = layers as f64 * d;
    let (mut s, params) = common::cpu_solver(&scene);
    let start = s.snapshot().unwrap();
    let top: Vec<usize> = (0..start.positions.len())
        .filter(|&i| start.positions[i].y as f64 > h - d)
        .collect();
    let mean_top =
        |s: &Snapshot| top.iter().map(|&i| s.positions[i].y as f64).sum::<f64>() / top.len() as f64;
    let (mut frame, mut steps, mut it, mut capped) = (1u32, 0u32, 0u64, 0u32);
    while s.time() < 2.0 - 1e-9 {
        let target = (frame as f64 / 30.0).min(2.0);
        let st = s.step(target - s.time()).unwrap();
        if s.time() >= target - 1e-9 {
            frame += 1;
        }
        if s.time() > 0.5 {
            steps += 1;
            it += st.iterations as u64;
            capped += st.hit_iteration_cap as u32;
        }
    }
    let end = s.snapshot().unwrap();
    let rho_g = params.rest_density as f64 * params.gravity().length() as f64;
    let c = Column {
        vmax: end
            .velocities
            .iter()
            .map(|v| v.length())
            .fold(0.0, f32::max),
        layer_error: layer_error(&end, h, d, params.support_radius as f64, rho_g),
        iterations: it as f64 / steps as f64,
        capped,
        surface: (mean_top(&end) - mean_top(&start)) / d,
    };
    eprintln!(
        "{across} × {across} × {layers}, ν = {nu}, {kernel:?}, 2 s: max speed {:.4} m/s, layer pressure within {:.2} % of ρ0 g H, {:.2} iterations/step after 0.5 s ({} at the cap), surface {:+.3} d",
        c.vmax,
        100.0 * c.layer_error,
        c.iterations,
        c.capped,
        c.surface
    );
    c
}

/// The bar of a column at rest: below 1 cm/s, every layer within `layer_bound` (of ρ0 g H) of
/// ρ0 g (H − y), no step at the cap after 0.5 s, the surface within 0.1 spacing.
fn assert_at_rest(c: &Column, across: usize, layer_bound: f64) {
    assert!(c.vmax < 0.01, "{across} across: max speed {} m/s", c.vmax);
    assert!(
        c.layer_error < layer_bound,
        "{across} across: a layer is {} of ρ0 g H off hydrostatic",
        c.layer_error
    );
    assert_eq!(c.capped, 0, "{across} across: steps at the iteration cap");
    assert!(
        c.surface.abs() < 0.1,
        "{across} across: surface moved {} d",
        c.surface
    );
}

/// Still water at the default settings (Wendland C2), with and without viscosity, at the
/// issue's bar and its 1 % goal: after 2 s the fastest particle below 1 cm/s, every layer's
/// mean pressure within 1 % (of ρ0 g H) of ρ0 g (H − y), no step at the cap after 0.5 s, the
/// surface within 0.1 spacing of where it started (the test prints its figures; the README
/// and `docs/validation.md` keep them). Before, the 10 × 10 column with ν = 0.01 ended 47 %
/// off and at 0.73 m/s, with 60 iterations per step.
#[test]
fn still_columns_stay_at_rest_at_the_default_settings() {
    for nu in [0.0, 0.01] {
        for across in [4, 10] {
            let c = still_column(across, nu, KernelShape::default());
            assert_at_rest(&c, across, 0.01);
            assert!(
                c.iterations < 5.0,
                "{across} across, ν = {nu}: {} iterations",
                c.iterations
            );
        }
    }
}

/// The cubic spline (`physics.kernel = "cubic"`) with viscosity, at the 2 % bar.
/// Without viscosity it does not stay at rest (`docs/known-problems.md`): its cubic lattice is
/// unstable under pressure.
#[test]
fn a_viscous_column_stays_at_rest_with_the_cubic_spline() {
    assert_at_rest(&still_column(4, 0.01, KernelShape::Cubic), 4, 0.02);
}

/// The Smagorinsky eddy viscosity (`physics.smagorinsky = 0.12`) leaves still water at rest
/// at the default bar: water at rest does not shear, so its eddy viscosity is next to 0.
#[test]
fn still_columns_stay_at_rest_with_the_eddy_viscosity() {
    for across in [4, 10] {
        let mut scene = common::column_scene(across, 30, 0.0, 2.0);
        scene.physics.smagorinsky = 0.12;
        assert_at_rest(&still_column_in(scene, across, 30), across, 0.01);
    }
}

/// A deep column (80 layers, 4 × 4 across, ν = 0.01) at the default settings: at the same bar
/// and the 1 % goal, in a few iterations per step (the issue asks for at most 40). The fewest
/// iterations grow with depth (`solve_bounds`: 5 here); with 2 per step the same column ended
/// 3.2 % off ρ0 g (H − y), its lattice collapsed.
#[test]
fn a_deep_column_stays_at_rest_in_a_few_iterations() {
    let c = still_column_of(4, 80, 0.01, KernelShape::default());
    assert_at_rest(&c, 4, 0.01);
    assert!(c.iterations <= 6.0, "{} iterations per step", c.iterations);
}

#[test]
fn the_hydrostatic_preset_comes_to_rest_with_hydrostatic_pressure() {
    let scene = Scene::preset("hydrostatic").unwrap();
    let (mut solver, params) = common::cpu_solver(&scene);
    let eta = scene.solver.max_density_error;
    let d = params.spacing();
    let rho0 = params.rest_density;
    let g = params.gravity().length();
    let height = 0.3f32;
    let start = solver.snapshot().unwrap();
    let top: Vec<usize> = (0..start.positions.len())
        .filter(|&i| start.positions[i].y > height - d)
        .collect();
    assert_eq!(top.len(), 10 * 4, "the top layer of a 10 x 30 x 4 column");
    let mean_y = |s: &wgsph::Snapshot, ids: &[usize]| {
        ids.iter().map(|&i| s.positions[i].y).sum::<f32>() / ids.len() as f32
    };
    let surface0 = mean_y(&start, &top);
    let energy = |s: &wgsph::Snapshot| {
        let m = params.particle_mass as f64;
        s.positions
            .iter()
            .zip(&s.velocities)
            .map(|(x, v)| m * (0.5 * v.length_squared() as f64 + g as f64 * x.y as f64))
            .sum::<f64>()
    };
    let total_mass = params.particle_mass as f64 * start.positions.len() as f64;
    let mut energy_at_1s = None;
    let mut escaped = 0;
    let mut last_energy = f64::INFINITY;
    let mut next_check = 0.1;
    while solver.time() < scene.time.end - 1e-9 {
        let st = solver.step(next_check - solver.time()).unwrap();
        escaped += st.escaped;
        let t = solver.time();
        // The first solve starts from the hydrostatic guess: every step meets η, none is capped.
        assert!(
            st.density_error_mean <= eta && !st.hit_iteration_cap,
            "t = {t}: mean density error {} against η = {eta}, capped {}",
            st.density_error_mean,
            st.hit_iteration_cap
        );
        if t >= next_check - 1e-9 {
            next_check += 0.1;
            let e = energy(&solver.snapshot().unwrap());
            // After 1 s the column only dissipates (viscosity) apart from particles settling
            // into place. The bound is a rise of the centre of mass by 1/1000 of a spacing
            // (10 µm) between checks; over the whole time it must fall.
            let tolerance = total_mass * g as f64 * 1e-3 * d as f64;
            if t > 1.0 {
                assert!(
                    e <= last_energy + tolerance,
                    "t = {t}: energy rose from {last_energy} to {e} J"
                );
                energy_at_1s.get_or_insert(e);
            }
            last_energy = e;
        }
    }
    assert_eq!(escaped, 0, "no particle may pass a wall");
    assert!(
        last_energy < energy_at_1s.unwrap(),
        "energy must fall from 1 s to the end"
    );
    let end = solver.snapshot().unwrap();
    let vmax = end
        .velocities
        .iter()
        .map(|v| v.length())
        .fold(0.0f32, f32::max);
    assert!(vmax < 0.01, "max speed after 3 s: {vmax} m/s");
    let drift = mean_y(&end, &top) - surface0;
    assert!(drift.abs() < 0.1 * d, "surface moved by {drift} m");
    let rho_g = (rho0 * g) as f64;
    let err = layer_error(
        &end,
        height as f64,
        d as f64,
        params.support_radius as f64,
        rho_g,
    );
    assert!(err < 0.02, "a layer is {err} of ρ0 g H off hydrostatic");
    // Bottom layer pressure, reported for the README (not part of the band: the boundary
    // layer is where SPH's wall treatment lives).
    let bottom: Vec<usize> = (0..end.positions.len())
        .filter(|&i| end.positions[i].y < d)
        .collect();
    let pb = bottom.iter().map(|&i| end.pressures[i]).sum::<f32>() / bottom.len() as f32;
    eprintln!(
        "hydrostatic preset, 3 s: layers within {:.2} % of ρ0 g H, bottom layer p / (ρ0 g H) = {:.4}, surface drift {drift:.5} m, max speed {vmax:.4} m/s",
        100.0 * err,
        pb / (rho0 * g * height)
    );
}

/// What a still-water run measured.
struct StillWater {
    steps: u32,
    /// Surface height change (m).
    drift: f32,
    /// Largest rise of the mechanical energy above E0, and its change at the end, as a rise of
    /// the centre of mass in spacings (ΔE / (M g d)).
    rise_max: f64,
    rise_end: f64,
    /// Largest kinetic energy over E0.
    kinetic_max: f64,
    /// Worst mean density error after the first 100 steps.
    worst_err: f64,
    /// Mean density over ρ0 after the first 1,000 steps (settled), and the largest departure of
    /// the mean density from it over the rest of the run (fractions of ρ0).
    density_settled: f64,
    density_creep: f64,
    escaped: u32,
}

/// Still water for 10⁴ steps (10³ on the GPU, lavapipe is slow), energy every 100 steps.
fn still_water(gpu: bool) -> Option<StillWater> {
    {
        let steps = if gpu { 1_000 } else { 10_000 };
        let sc = common::scene(&common::tank(
            [0.06, 0.1, 0.06],
            [[0.0, 0.0, 0.0], [0.06, 0.04, 0.06]],
            "viscosity = 0.01\n[solver]\nmax_density_error = 1e-4\n[time]\nend = 100.0\ndt = 0.001",
        ));
        let (mut s, params) = common::solver(&sc, gpu)?;
        let start = s.snapshot().unwrap();
        let e0 = common::energy(&start, &params);
        let mgd =
            s.fluid_count() as f64 * params.particle_mass as f64 * 9.81 * params.spacing() as f64;
        let surface = |snap: &Snapshot| snap.positions.iter().map(|x| x.y).fold(f32::MIN, f32::max);
        let top0 = surface(&start);
        let (mut worst_err, mut rise_max, mut kinetic_max) = (0.0f64, f64::MIN, 0.0f64);
        let mean_density = |snap: &Snapshot| {
            snap.densities.iter().map(|&r| r as f64).sum::<f64>()
                / (snap.densities.len() as f64 * params.rest_density as f64)
        };
        let (mut density_settled, mut density_creep) = (0.0f64, 0.0f64);
        let mut escaped = 0;
        let mut end = start.clone();
        for k in 0..steps {
            let st = s.step(1.0).unwrap();
            escaped += st.escaped;
            if k >= 100 {
                worst_err = worst_err.max(st.density_error_mean);
            }
            if k % 100 == 99 {
                end = s.snapshot().unwrap();
                rise_max = rise_max.max((common::energy(&end, &params) - e0) / mgd);
                let m = params.particle_mass as f64;
                let ke: f64 = end
                    .velocities
                    .iter()
                    .map(|v| 0.5 * m * v.length_squared() as f64)
                    .sum();
                kinetic_max = kinetic_max.max(ke / e0);
                let rho = mean_density(&end);
                if k + 1 == steps.min(1_000) {
                    density_settled = rho;
                } else if k + 1 > 1_000 {
                    density_creep = density_creep.max((rho - density_settled).abs());
                }
            }
        }
        let r = StillWater {
            steps,
            drift: surface(&end) - top0,
            rise_max,
            rise_end: (common::energy(&end, &params) - e0) / mgd,
            kinetic_max,
            worst_err,
            density_settled,
            density_creep,
            escaped,
        };
        eprintln!(
            "still water ({}), {steps} steps: surface drift {:+.2e} m (d = 0.01), centre of mass at most {:+.4} d above its start (energy), {:+.4} d at the end, kinetic energy ≤ {:.1e} E0, worst mean density error {:.2e}, mean density {:.5} ρ0 after 10³ steps and within {:.1e} of it after, {} put back",
            if gpu { "gpu" } else { "cpu" },
            r.drift,
            r.rise_max,
            r.rise_end,
            r.kinetic_max,
            r.worst_err,
            r.density_settled,
            r.density_creep,
            r.escaped
        );
        Some(r)
    }
}

/// Still water: no drift, no leaks, η held, no creep of the mean density (the test prints
/// its figures; `docs/validation.md` keeps them). The lattice relaxes once and its centre of
/// mass rises by a fraction of a spacing. The bounds: surface within 0.1 d,
/// the one-time rise under 0.005 d, kinetic energy (the sign of any instability) below
/// 1e-5 E0, the mean density within 1e-4 of where it settled.
#[test]
fn still_water_does_not_drift_leak_or_creep_for_ten_thousand_steps() {
    for gpu in [false, true] {
        let Some(r) = still_water(gpu) else {
            continue;
        };
        assert!(r.drift.abs() < 0.1 * 0.01, "surface drifted {}", r.drift);
        assert!(
            r.worst_err <= 1e-4 + 1e-9,
            "density error {} above η",
            r.worst_err
        );
        assert_eq!(r.escaped, 0);
        assert!(r.rise_max < 0.005, "centre of mass rose {} d", r.rise_max);
        assert!(r.kinetic_max < 1e-5, "kinetic energy {} E0", r.kinetic_max);
        if r.steps >= 10_000 {
            // No creep: the mean density stays where it settled (measured within 1.3e-5 of
            // it; the solve once accepted every compression of deficient surface particles,
            // and the mean density rose 1.7 % in 4,000 steps).
            assert!(
                r.density_creep < 1e-4,
                "the mean density crept by {} of ρ0 after settling",
                r.density_creep
            );
        }
    }
}
