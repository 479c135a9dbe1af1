//! Sampling: fluid lattice, boundary shell and the initial density at faces, edges, corners.

mod common;

use std::collections::HashSet;
use wgsph::sampling::sample;
use wgsph::scene::WALL_LAYERS;
use wgsph::{Scene, Solver};

/// A box filled with fluid: 480 particles.
fn full_box() -> String {
    common::tank(
        [0.08, 0.06, 0.05],
        [[0.0, 0.0, 0.0], [0.08, 0.06, 0.05]],
        "",
    )
}

#[test]
fn a_full_box_starts_at_rest_density_everywhere() {
    let scene = common::scene(&full_box());
    let (solver, params) = common::cpu_solver(&scene);
    let snap = solver.snapshot().unwrap();
    assert_eq!(snap.densities.len(), 8 * 6 * 5);
    // Walls continue the lattice with Ψ = m: every particle, at a face, an edge or a corner,
    // sees an interior neighbourhood.
    every_particle_at_rest_density(&snap, params.rest_density);
}

/// Every particle of `snap` within 10⁻⁵ of ρ0: what is left over is the f32 rounding of ~60
/// terms.
fn every_particle_at_rest_density(snap: &wgsph::Snapshot, rho0: f32) {
    for (i, &rho) in snap.densities.iter().enumerate() {
        let dev = (rho / rho0 - 1.0).abs();
        assert!(
            dev < 1e-5,
            "particle {i} at {:?}: ρ/ρ0 − 1 = {dev}",
            snap.positions[i]
        );
    }
}

#[test]
fn an_aligned_obstacle_keeps_the_density_exact_and_removes_fluid_inside() {
    let scene = common::scene(&format!(
        "{}\n[[obstacle]]\nmin = [0.03, 0.0, 0.0]\nmax = [0.05, 0.02, 0.05]\n",
        full_box()
    ));
    let sampled = sample(&scene);
    // The obstacle covers 2 × 2 × 5 lattice sites.
    assert_eq!(sampled.removed_in_obstacles, 20);
    assert_eq!(sampled.removed_per_obstacle, vec![20]);
    assert_eq!(sampled.fluid_positions.len(), 8 * 6 * 5 - 20);
    let (solver, params) = common::cpu_solver(&scene);
    every_particle_at_rest_density(&solver.snapshot().unwrap(), params.rest_density);
}

#[test]
fn boundary_samples_are_unique_and_never_on_or_inside_the_walls() {
    let scene = common::scene(&full_box());
    let sampled = sample(&scene);
    let d = scene.spacing() as f32;
    let mut seen = HashSet::new();
    for b in &sampled.boundary_positions {
        let key = [b.x, b.y, b.z].map(|c| (c / (0.5 * d)).round() as i64);
        assert!(seen.insert(key), "duplicate boundary sample at {b:?}");
        let outside =
            (0..3).any(|a| b[a] < scene.domain.min[a] as f32 || b[a] > scene.domain.max[a] as f32);
        assert!(outside, "sample {b:?} lies inside the domain");
        for a in 0..3 {
            for plane in [scene.domain.min[a] as f32, scene.domain.max[a] as f32] {
                assert!(
                    (b[a] - plane).abs() >= 0.5 * d - 1e-6,
                    "sample {b:?} closer than d/2 to a wall plane"
                );
            }
        }
    }
    // A shell WALL_LAYERS deep around an 8 × 6 × 5 box of sites.
    let l = 2 * WALL_LAYERS;
    assert_eq!(
        sampled.boundary_positions.len(),
        (8 + l) * (6 + l) * (5 + l) - 8 * 6 * 5
    );
}

#[test]
fn fluid_fully_inside_an_obstacle_is_an_error() {
    let text = format!(
        "{}\n[[obstacle]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.08, 0.06, 0.05]\n",
        full_box()
    );
    let scene = common::scene(&text);
    let err = match wgsph::Simulation::new(scene, wgsph::Backend::Cpu) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a scene whose fluid lies inside an obstacle must be refused"),
    };
    assert!(err.contains("no fluid particle is left"), "{err}");
}

/// The first guess: hydrostatic for fluid walled in at rest (a tank, the drop's pool), zero for
/// fluid that falls (the drop's cube) or has a free side (a dam-break column).
#[test]
fn resting_pressure_is_hydrostatic_only_for_fluid_walled_in_at_rest() {
    let tank = common::scene(&common::tank(
        [0.05, 0.2, 0.03],
        [[0.0, 0.0, 0.0], [0.05, 0.1, 0.03]],
        "",
    ));
    let s = sample(&tank);
    let rho_g = 1000.0 * 9.81;
    for (x, &p) in s.fluid_positions.iter().zip(&s.fluid_pressures) {
        let exact = rho_g * (0.1 - x.y as f64);
        assert!(
            (p as f64 - exact).abs() < 1e-3,
            "y = {}: p = {p}, ρ0 g (H − y) = {exact}",
            x.y
        );
    }
    // The dam-break column has a free side: no guess anywhere.
    let dam = Scene::preset("dam-break").unwrap();
    assert!(sample(&dam).fluid_pressures.iter().all(|&p| p == 0.0));
    // The drop: the pool (walled in, on the floor) is hydrostatic, the falling cube is not.
    let drop = Scene::preset("drop").unwrap();
    let s = sample(&drop);
    for (x, &p) in s.fluid_positions.iter().zip(&s.fluid_pressures) {
        if x.y < 0.08 {
            let exact = rho_g * (0.08 - x.y as f64);
            assert!(
                (p as f64 - exact).abs() < 1e-3,
                "pool at y = {}: p = {p}",
                x.y
            );
        } else {
            assert_eq!(p, 0.0, "cube at y = {}", x.y);
        }
    }
    // Moving fluid gets no guess.
    let mut moving = tank.clone();
    moving.fluid[0].velocity = [0.1, 0.0, 0.0];
    assert!(sample(&moving).fluid_pressures.iter().all(|&p| p == 0.0));
}

/// A box filled with fluid whose lengths are not whole numbers of spacings (7.5 × 6.3 × 5.5 at
/// r = 5 mm): the fluid lies on the walls' stretched lattice (`lattice::cubic_steps`), so every
/// particle starts at ρ0 as on a fitting box, and the walls stand half a step from the sites.
/// Before, the block kept its own lattice and ended a spacing short of the far walls, its last
/// layer at 0.89 ρ0.
#[test]
fn a_box_that_is_no_whole_number_of_spacings_starts_at_rest_density_everywhere() {
    let scene = common::scene(&common::tank(
        [0.075, 0.063, 0.055],
        [[0.0, 0.0, 0.0], [0.075, 0.063, 0.055]],
        "",
    ));
    let steps = scene.cubic_steps().expect("a stretched domain");
    let (solver, params) = common::cpu_solver(&scene);
    let snap = solver.snapshot().unwrap();
    // round(7.5, 6.3, 5.5) = 8, 6, 6 layers.
    assert_eq!(snap.densities.len(), 8 * 6 * 6);
    for a in 0..3 {
        let (lo, hi) = snap
            .positions
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
                (lo.min(p[a]), hi.max(p[a]))
            });
        let far = [0.075f32, 0.063, 0.055][a];
        let half = 0.5 * steps[a] as f32;
        assert!(
            (lo - half).abs() < 1e-6 && (far - hi - half).abs() < 1e-6,
            "axis {a}: {lo} … {hi}"
        );
    }
    every_particle_at_rest_density(&snap, params.rest_density);
}

/// A still pool 37.5 spacings long and 20 deep stays at rest: 0.5 s at the defaults, every
/// particle below 1 cm/s. Measured before the fluid lay on the walls' lattice: it burst into the
/// spacing left at its far wall at 4–19 m/s within 0.1 s; now below 6 mm/s.
#[test]
fn a_pool_that_is_no_whole_number_of_spacings_long_stays_at_rest() {
    let scene = common::scene(&format!(
        "{}[time]\nend = 0.5\n",
        common::tank(
            [0.375, 0.3, 0.02],
            [[0.0, 0.0, 0.0], [0.375, 0.2, 0.02]],
            ""
        )
    ));
    let (mut solver, _) = common::cpu_solver(&scene);
    let fastest = common::run_to(&mut solver, 0.5)
        .iter()
        .map(|st| st.max_speed)
        .fold(0.0f64, f64::max);
    eprintln!("pool 37.5 spacings long: fastest particle {fastest:.4} m/s in 0.5 s");
    assert!(fastest < 0.01, "{fastest} m/s");
}
