//! The IISPH operator and simple exact cases.

mod common;

use wgsph::Solver;

/// A small tank with no gravity (so the wall pressure extrapolation has no hydrostatic
/// offset and the operator is linear), fluid touching floor, walls and corners.
fn tank_no_gravity() -> String {
    common::tank(
        [0.08, 0.1, 0.06],
        [[0.0, 0.0, 0.0], [0.08, 0.06, 0.06]],
        "gravity = [0.0, 0.0, 0.0]",
    )
}

#[test]
fn diagonal_equals_the_operator_column() {
    let scene = common::scene(&tank_no_gravity());
    let (mut solver, _) = common::cpu_solver(&scene);
    let n = solver.fluid_count() as u32;
    // Ids run x fastest, then y, then z: id 0 is the corner, others sit at faces and inside.
    let probes = [
        0,
        1,
        3,
        8 * 2 + 3,
        8 * 6 * 2 + 8 * 3 + 4,
        8 * 6 * 3 + 8 * 5 + 7,
        n - 1,
    ];
    for dt in [1e-3f32, 4e-3] {
        for &id in &probes {
            let (aii, column) = solver.diagonal_probe(dt, id);
            assert!(aii < 0.0, "particle {id}: a_ii = {aii} must be negative");
            // Same sums in a different grouping: f32 rounding only.
            let rel = ((aii - column) / column).abs();
            assert!(
                rel < 1e-4,
                "particle {id}, dt {dt}: a_ii = {aii}, (A e_i)_i = {column}"
            );
        }
    }
}

#[test]
fn a_free_falling_block_has_no_pressure() {
    let scene = common::scene(&common::tank(
        [0.3, 0.3, 0.3],
        [[0.1, 0.15, 0.1], [0.2, 0.25, 0.2]],
        "[time]\ndt = 0.002",
    ));
    let (mut solver, params) = common::cpu_solver(&scene);
    let g = params.gravity();
    let mut t = 0.0f32;
    for _ in 0..25 {
        let st = solver.step(1.0).unwrap();
        t += st.dt as f32;
        let snap = solver.snapshot().unwrap();
        let pmax = snap.pressures.iter().copied().fold(0.0f32, f32::max);
        // The block's interior sits at ρ0 up to f32 rounding (~1e-6 relative), which may
        // ask for a pressure of order 1e-3 Pa; a real contact would need ρ0 g d ≈ 100 Pa.
        let noise = 1e-3 * params.rest_density * g.length() * params.spacing();
        assert!(pmax <= noise, "step {}: max p = {pmax} Pa", solver.steps());
        for v in &snap.velocities {
            // A pressure below `noise` accelerates by at most noise / (ρ0 d) = 1e-3 g.
            assert!(
                (*v - g * t).length() <= 1e-3 * (g * t).length(),
                "v = {v:?} after {t} s"
            );
        }
    }
    // 50 ms of fall: 12 mm, and no wall is within reach yet.
    assert!(solver
        .snapshot()
        .unwrap()
        .positions
        .iter()
        .all(|x| x.y > 0.1));
}

#[test]
fn an_isolated_particle_gets_zero_pressure_and_falls_freely() {
    let scene = common::scene(&common::tank(
        [0.2, 0.2, 0.2],
        [[0.1, 0.1, 0.1], [0.11, 0.11, 0.11]],
        "[time]\ndt = 0.002",
    ));
    let (mut solver, params) = common::cpu_solver(&scene);
    assert_eq!(solver.fluid_count(), 1);
    for _ in 0..10 {
        solver.step(1.0).unwrap();
        let s = solver.snapshot().unwrap();
        assert_eq!(s.pressures[0], 0.0);
        assert!((s.velocities[0] - params.gravity() * solver.time() as f32).length() < 1e-5);
    }
}

#[test]
fn runs_are_deterministic() {
    let text = &common::tank([0.2, 0.15, 0.03], [[0.0, 0.0, 0.0], [0.06, 0.1, 0.03]], "");
    let run = || {
        let (mut s, _) = common::cpu_solver(&common::scene(text));
        for _ in 0..40 {
            s.step(1.0).unwrap();
        }
        wgsph::export::ply::encode(&s.snapshot().unwrap())
    };
    assert!(
        run() == run(),
        "two runs of the same scene must give identical frames"
    );
}

/// The fewest iterations of a solve grow with the fluid's depth in layers, one per 15,
/// rounded, never below `min_iterations` nor above the cap. The depth is the smaller of
/// 2 p̄ / (ρ0 |g| d) and height / d + 1, and 0 without gravity; the height comes from the two
/// offsets both paths reduce. The first solve keeps its tighter η and larger cap.
#[test]
fn the_fewest_iterations_follow_the_depth() {
    use wgsph::step_rules::{
        fluid_depth, fluid_height, height_offsets, up_range, StepRules, LAYERS_PER_ITERATION,
    };
    let scene = common::column_scene(4, 10, 0.0, 1.0);
    let (_, params) = common::cpu_solver(&scene);
    let rules = StepRules::of(&scene);
    assert_eq!(LAYERS_PER_ITERATION, 15.0);
    assert_eq!(rules.min_iterations, 2);
    for (layers, expected) in [
        (0.0, 2),
        (10.0, 2),
        (30.0, 2),
        (37.0, 2),
        (38.0, 3),
        (80.0, 5),
        (120.0, 8),
    ] {
        assert_eq!(
            rules.solve_bounds(5, layers).min,
            expected,
            "{layers} layers"
        );
    }
    let (first, later) = (rules.solve_bounds(0, 80.0), rules.solve_bounds(1, 80.0));
    assert_eq!((first.min, later.min), (5, 5));
    assert!(first.eta < later.eta && first.cap > later.cap);
    assert_eq!(later.cap, rules.max_iterations);
    assert_eq!(rules.solve_bounds(5, 1e6).min, rules.max_iterations);

    // Depth: a column at rest (p̄ = ρ0 g H / 2) of 80 layers, centres 79 d apart, reads 80;
    // the same mean pressure in fluid 10 layers high (an impact) reads 10.
    let d = params.spacing();
    let weight = params.rest_density * params.gravity().length() * d;
    let p80 = 0.5 * 80.0 * weight;
    assert!((fluid_depth(&params, p80, 79.0 * d) - 80.0).abs() < 1e-3);
    assert!((fluid_depth(&params, p80, 9.0 * d) - 10.0).abs() < 1e-3);
    assert!((fluid_depth(&params, 0.5 * 30.0 * weight, 79.0 * d) - 30.0).abs() < 1e-3);
    assert_eq!(fluid_depth(&params, 0.0, 79.0 * d), 0.0);
    // Height along gravity from the offsets: two particles 0.3 m apart vertically.
    let (up, lo, hi) = up_range(&params);
    assert_eq!(up, glam::Vec3::Y);
    let (a, b) = (
        height_offsets(glam::Vec3::new(0.01, 0.02, 0.03), up, lo, hi),
        height_offsets(glam::Vec3::new(0.02, 0.32, 0.01), up, lo, hi),
    );
    let height = fluid_height(&params, a.0.max(b.0), a.1.max(b.1));
    assert!((height - 0.3).abs() < 1e-6, "height {height}");
    // Without gravity there is no depth.
    let mut flat = scene.clone();
    flat.physics.gravity = [0.0; 3];
    let (_, p0) = common::cpu_solver(&flat);
    assert_eq!(fluid_depth(&p0, 1e4, 1.0), 0.0);
}

/// The non-finite guard (README: a NaN or Inf stops the run naming step, time, particle and
/// quantity, and keeps the last good state): a state with one NaN velocity injected fails its
/// next step with `Error::Numerical` naming that particle, and the solver still holds the
/// state it had before the step, on both paths.
#[test]
fn a_nan_stops_the_step_naming_the_particle_and_keeps_the_last_state() {
    let scene = common::scene(&common::tank(
        [0.1, 0.1, 0.04],
        [[0.0, 0.0, 0.0], [0.05, 0.05, 0.04]],
        "",
    ));
    for on_gpu in [false, true] {
        let Some((mut s, _)) = common::solver(&scene, on_gpu) else {
            continue;
        };
        s.step(1.0).unwrap();
        let mut state = s.state().unwrap();
        let victim = 17;
        state.velocities[victim].y = f32::NAN;
        s.restore(&state).unwrap();
        let before = s.snapshot().unwrap();
        let e = s.step(1.0).expect_err("a NaN velocity must stop the step");
        let text = e.to_string();
        eprintln!("{}: {text}", if on_gpu { "gpu" } else { "cpu" });
        assert!(matches!(e, wgsph::Error::Numerical { .. }), "{text}");
        assert!(
            text.contains(&format!("particle {victim} "))
                && text.contains("non-finite")
                && text.contains("step 2"),
            "{text}"
        );
        let after = s.snapshot().unwrap();
        let same = |a: &[glam::Vec3], b: &[glam::Vec3]| {
            a.iter()
                .zip(b)
                .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits))
        };
        assert!(
            same(&before.positions, &after.positions),
            "positions changed"
        );
        assert_eq!(s.steps(), 1, "the failed step must not count");
    }
}
