//! Volume through a splash (docs/method.md, "Volume through a splash"): a block dropped into
//! a pool, left to settle; the settled level against the one its particle count gives.
//! `cargo test --release --test volume -- --nocapture` prints the figures.

mod common;

use common::{run_to, scene, solver};

/// A 6 cm block dropped 4 cm onto a pool 6 cm deep (0.3 × 0.1 m, r = 5 mm, ν = 0.01, 2,016
/// particles), settled for `end` s, with `[solver] expansion_time = tau`. Returns the
/// settled pool's level over the one its particle count gives (N d³ / A), as a fraction, the
/// level taken from positions alone: the mean over the pool's 1 cm columns of the top
/// particle's height plus d/2, which on the lattice is the number of layers times d. And the
/// settled speed (m/s). `None` on the GPU path without an adapter.
fn settled_pool(tau: f64, end: f64, on_gpu: bool) -> Option<(f64, f32)> {
    let sc = scene(&format!(
        r#"
name = "pool"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.3, 0.1]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.06, 0.1]
[[fluid]]
min = [0.12, 0.1, 0.02]
max = [0.18, 0.16, 0.08]
[physics]
particle_radius = 0.005
viscosity = 0.01
[solver]
expansion_time = {tau}
[time]
end = {end}
"#
    ));
    let (mut s, params) = solver(&sc, on_gpu)?;
    let stats = run_to(s.as_mut(), end);
    let snap = s.snapshot().unwrap();
    let d = params.spacing() as f64;
    let n = snap.positions.len() as f64;
    let expected = n * d.powi(3) / (0.3 * 0.1);
    let (nx, nz) = (30usize, 10usize);
    let mut top = vec![f64::MIN; nx * nz];
    for x in &snap.positions {
        let (i, k) = ((x.x as f64 / d) as usize, (x.z as f64 / d) as usize);
        let c = &mut top[i.min(nx - 1) * nz + k.min(nz - 1)];
        *c = c.max(x.y as f64);
    }
    let level = top.iter().map(|t| t + 0.5 * d).sum::<f64>() / top.len() as f64;
    let speed = stats.last().unwrap().max_speed as f32;
    Some((level / expected - 1.0, speed))
}

/// The expansion term brings a splashed pool's volume back: settled (below 1 cm/s), it stands
/// within 2 % of the level its particles give on the lattice, and at less than half the
/// excess it has without the term (expansion_time = 0).
#[test]
fn a_splashed_pool_settles_to_its_volume() {
    let (with, v_with) = settled_pool(1.0, 4.0, false).unwrap();
    let (without, v_without) = settled_pool(0.0, 4.0, false).unwrap();
    eprintln!(
        "settled level over N d³/A: {:+.2} % with the expansion term (max |v| {:.1} mm/s), {:+.2} % without ({:.1} mm/s)",
        100.0 * with,
        1e3 * v_with,
        100.0 * without,
        1e3 * v_without
    );
    assert!(
        v_with < 0.01 && v_without < 0.01,
        "not settled: {v_with}, {v_without} m/s"
    );
    assert!(
        with.abs() < 0.02,
        "level {:+.2} % with the expansion term",
        100.0 * with
    );
    assert!(
        with.abs() < 0.5 * without.abs(),
        "the expansion term leaves {:+.2} % against {:+.2} % without",
        100.0 * with,
        100.0 * without
    );
}

/// The same on the GPU path, with the expansion term (the default).
#[test]
fn a_splashed_pool_settles_to_its_volume_on_the_gpu() {
    let Some((level, v)) = settled_pool(1.0, 4.0, true) else {
        return;
    };
    eprintln!(
        "GPU: settled level {:+.2} % of N d³/A, max |v| {:.1} mm/s",
        100.0 * level,
        1e3 * v
    );
    assert!(v < 0.01, "not settled: {v} m/s");
    assert!(
        level.abs() < 0.02,
        "level {:+.2} % on the GPU path",
        100.0 * level
    );
}

/// The issue's splash (`tests/scenes/pool-drop.toml`: a 0.1 m cube dropped into a pool 6 cm
/// deep, 8,200 particles, ν = 0.01, 6 s): settled below 1 cm/s, each of its three height
/// gauges reads within 2 % of the level its volume gives (N d³ / A = 0.0683 m). Returns the
/// gauges' departures, or `None` on the GPU path without an adapter.
fn pool_drop_gauges(on_gpu: bool) -> Option<Vec<f64>> {
    let sc = wgsph::Scene::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenes/pool-drop.toml"
    ))
    .unwrap();
    let (mut s, params) = common::solver(&sc, on_gpu)?;
    let probes = wgsph::probes::ProbeSet::new(&sc, &params).unwrap();
    let stats = common::run_to(s.as_mut(), sc.time.end);
    let n = s.snapshot().unwrap().positions.len() as f64;
    let expected = n * sc.spacing().powi(3) / (0.4 * 0.3);
    let levels = probes.values(&s.probe_sums().unwrap(), s.time());
    let speed = stats.last().unwrap().max_speed;
    let off: Vec<f64> = levels.iter().map(|h| h / expected - 1.0).collect();
    eprintln!(
        "{} path: pool-drop after {} s, max speed {:.1} mm/s: gauges {:?} against {expected:.5} m ({:+.2?} %)",
        s.backend(),
        sc.time.end,
        1e3 * speed,
        levels,
        off.iter().map(|o| 100.0 * o).collect::<Vec<_>>()
    );
    assert!(speed < 0.01, "not settled: {speed} m/s");
    for (k, o) in off.iter().enumerate() {
        assert!(
            o.abs() < 0.02,
            "gauge G{}: {:+.2} % off its volume's level",
            k + 1,
            100.0 * o
        );
    }
    Some(off)
}

#[test]
fn the_pool_drop_scene_settles_to_its_volume_at_every_gauge() {
    pool_drop_gauges(false).unwrap();
}

/// The same on the GPU path, which reads the same gauges.
#[test]
fn the_pool_drop_scene_settles_to_its_volume_on_the_gpu() {
    let Some(gpu) = pool_drop_gauges(true) else {
        return;
    };
    assert_eq!(gpu.len(), 3);
}

/// The fluid keeps its volume to better than η = 0.1 % while it moves (README): the density of
/// every particle of a dam break is recomputed from the positions alone (m Σ_j W_ij over the
/// fluid plus Ψ Σ_b W_ib over the wall samples, brute force, independent of the solver's
/// stored densities and of its residual), every 0.1 s to 0.5 s, and the mean compression
/// (1/N) Σ max(ρ_i/ρ0 − 1, 0) is below η at every sample, as is the share of the fluid
/// compressed by more than 1 %.
#[test]
fn a_moving_fluid_keeps_its_volume_measured_from_positions() {
    let sc = common::scene(&common::tank(
        [0.6, 0.3, 0.04],
        [[0.0, 0.0, 0.0], [0.2, 0.15, 0.04]],
        "",
    ));
    let sampled = wgsph::sampling::sample(&sc);
    let walls = sampled.boundary_positions.clone();
    let (mut s, params) = common::solver(&sc, false).unwrap();
    let kernel = params.kernel();
    let (m, psi, rho0) = (
        params.particle_mass,
        params.boundary_psi,
        params.rest_density,
    );
    let eta = sc.solver.max_density_error;
    for k in 1..=5 {
        let t = 0.1 * k as f64;
        common::run_to(s.as_mut(), t);
        let x = s.snapshot().unwrap().positions;
        let rho: Vec<f32> = x
            .iter()
            .map(|&xi| {
                let fluid: f32 = x.iter().map(|&xj| kernel.w((xi - xj).length())).sum();
                let wall: f32 = walls.iter().map(|&xb| kernel.w((xi - xb).length())).sum();
                m * fluid + psi * wall
            })
            .collect();
        let n = rho.len() as f64;
        let mean = rho
            .iter()
            .map(|r| ((r / rho0 - 1.0) as f64).max(0.0))
            .sum::<f64>()
            / n;
        let over = rho.iter().filter(|r| **r > 1.01 * rho0).count() as f64 / n;
        eprintln!(
            "t = {t:.1} s: mean compression from positions {:.4} %, {:.2} % of the fluid over 1 %",
            100.0 * mean,
            100.0 * over
        );
        assert!(
            mean < eta,
            "t = {t}: mean compression {mean} from positions, η = {eta}"
        );
        assert!(
            over < 0.01,
            "t = {t}: {over} of the fluid compressed over 1 %"
        );
    }
}
