//! The deep column: 30 layers (0.3 m at r = 5 mm) with ν = 0.01 m²/s must come to rest with
//! the hydrostatic pressure. This is the slow test (~3 minutes on 2 cores in release).

mod common;

use wgsph::{Scene, Solver};

#[test]
fn a_deep_column_comes_to_rest_with_hydrostatic_pressure() {
    let scene = Scene::preset("hydrostatic").unwrap();
    let (mut solver, params) = common::cpu_solver(&scene);
    let eta = scene.solver.max_density_error;
    let d = params.spacing();
    let h = params.support_radius;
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
        // Settling: gravity acts on a lattice at p = 0 and the pressure builds over the first
        // few hundred steps; after 0.5 s every step must meet η.
        if t > 0.5 {
            assert!(
                st.density_error_mean <= eta,
                "t = {t}: mean density error {} > η",
                st.density_error_mean
            );
        }
        if t >= next_check - 1e-9 {
            next_check += 0.1;
            let e = energy(&solver.snapshot().unwrap());
            // After 1 s the column only dissipates (viscosity) apart from particles settling
            // into place: measured, the centre of mass then moves by about a micrometre
            // between checks (9e-6 J). The bound is a rise of the centre of mass by 1/1000
            // of a spacing (10 µm), ten times that; over the whole time it must fall.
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
    assert!(vmax < 0.05, "max speed after 3 s: {vmax} m/s");
    let drift = mean_y(&end, &top) - surface0;
    assert!(drift.abs() < 0.5 * d, "surface moved by {drift} m");
    // Layer-averaged pressure over the lower half, excluding the boundary layer within one
    // support radius of the floor (VALIDATION.md: compare away from the bottom boundary).
    let mut layer = h;
    while layer + d <= 0.5 * height + 1e-6 {
        let ids: Vec<usize> = (0..end.positions.len())
            .filter(|&i| (layer..layer + d).contains(&end.positions[i].y))
            .collect();
        assert!(!ids.is_empty());
        let y = ids.iter().map(|&i| end.positions[i].y).sum::<f32>() / ids.len() as f32;
        let p = ids.iter().map(|&i| end.pressures[i]).sum::<f32>() / ids.len() as f32;
        let exact = rho0 * g * (height - y);
        assert!(
            ((p - exact) / exact).abs() < 0.02,
            "layer at y = {y}: p = {p} Pa, ρ0 g (H − y) = {exact} Pa"
        );
        layer += d;
    }
    // Bottom layer pressure, reported for the README (not part of the 2 % band: the boundary
    // layer is where SPH's wall treatment lives).
    let bottom: Vec<usize> = (0..end.positions.len())
        .filter(|&i| end.positions[i].y < d)
        .collect();
    let pb = bottom.iter().map(|&i| end.pressures[i]).sum::<f32>() / bottom.len() as f32;
    println!(
        "bottom layer p / (ρ0 g H) = {:.4}, surface drift {drift:.5} m, max speed {vmax:.4} m/s",
        pb / (rho0 * g * height)
    );
}
