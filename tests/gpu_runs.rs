//! The GPU path against the CPU path over whole runs: a short dam break by statistics, WCSPH,
//! the wall and obstacle contacts, the fewest iterations by depth, the probes' sums; and two GPU
//! runs, or a run and its restored copy, bit for bit. Stage by stage: `gpu_parity.rs`. Skips
//! without an adapter unless `WGSPH_REQUIRE_GPU=1`.

mod common;

use common::{both_on, disordered, gpu_on, max_difference, sampled_params, scene};
use wgsph::Solver;

/// A small dam break with viscosity, so every pass runs: 1,800 particles.
const SMALL: &str = include_str!("scenes/parity-small.toml");

/// The default solver settings on a small dam break (1,800 particles, ν = 0) in a domain
/// long enough that the surge is still running after 200 steps of a fixed 2 ms (so both
/// paths reach the same times).
fn dam_break() -> wgsph::Scene {
    scene(&dam_break_text())
}

/// The text of `dam_break`.
fn dam_break_text() -> String {
    SMALL
        .replace("min_iterations = 5\nmax_iterations = 5", "")
        .replace("viscosity = 0.01", "")
        .replace("max = [0.6, 0.3, 0.04]", "max = [1.2, 0.3, 0.04]")
        .replace("end = 1.0", "end = 1.0\ndt = 0.002")
}

/// Mean iterations, mean density error, and the surge front (largest x) after `steps`.
fn run_steps(solver: &mut dyn Solver, steps: usize) -> (f64, f64, f32) {
    let (mut it, mut err) = (0.0, 0.0);
    for _ in 0..steps {
        let s = solver.step(1.0).unwrap();
        it += s.iterations as f64;
        err += s.density_error_mean;
    }
    let snap = solver.snapshot().unwrap();
    let front = snap.positions.iter().map(|x| x.x).fold(f32::MIN, f32::max);
    (it / steps as f64, err / steps as f64, front)
}

#[test]
fn a_200_step_dam_break_matches_the_cpu_by_statistics() {
    let sc = dam_break();
    let (sampled, params) = sampled_params(&sc);
    let Some((mut cpu, mut gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    let c = run_steps(&mut cpu, 200);
    let g = run_steps(&mut gpu, 200);
    eprintln!(
        "200 steps to t = {:.3} s: iterations {:.2} / {:.2}, density error {:.4} % / {:.4} %, front {:.4} / {:.4} m (cpu / gpu)",
        cpu.time(), c.0, g.0, 100.0 * c.1, 100.0 * g.1, c.2, g.2
    );
    assert_eq!(cpu.time(), gpu.time());
    assert!((c.0 - g.0).abs() <= 1.0, "iterations {} vs {}", c.0, g.0);
    assert!(
        (c.1 - g.1).abs() <= 0.2 * c.1,
        "density error {} vs {}",
        c.1,
        g.1
    );
    assert!(
        (c.2 - g.2).abs() <= params.spacing(),
        "front {} vs {}",
        c.2,
        g.2
    );
    // The front must have moved, or the comparison says nothing.
    assert!(
        c.2 > 0.3 + 2.0 * params.spacing(),
        "the surge has not started: {}",
        c.2
    );
}

#[test]
fn two_gpu_runs_are_bit_identical() {
    let sc = dam_break();
    let (sampled, params) = disordered(&sc, 0.1, 0.3);
    let options = wgsph::gpu::shaders::KernelOptions::default();
    let Some(mut first) = gpu_on(&sc, &sampled, params, options) else {
        return;
    };
    let mut second = gpu_on(&sc, &sampled, params, options).unwrap();
    for _ in 0..40 {
        let a = first.step(1.0).unwrap();
        let b = second.step(1.0).unwrap();
        assert_eq!(a, b, "step statistics differ");
    }
    let (a, b) = (first.snapshot().unwrap(), second.snapshot().unwrap());
    let bytes = |s: &wgsph::Snapshot| wgsph::export::ply::encode(s);
    assert!(bytes(&a) == bytes(&b), "frames differ");
}

/// A GPU run restored from a saved state continues bit for bit (checkpoints on the GPU path).
#[test]
fn a_restored_gpu_run_continues_bit_for_bit() {
    let sc = dam_break();
    let (sampled, params) = disordered(&sc, 0.1, 0.3);
    let options = wgsph::gpu::shaders::KernelOptions::default();
    let Some(mut first) = gpu_on(&sc, &sampled, params, options) else {
        return;
    };
    for _ in 0..10 {
        first.step(1.0).unwrap();
    }
    let saved = first.state().unwrap();
    let mut second = gpu_on(&sc, &sampled, params, options).unwrap();
    second.restore(&saved).unwrap();
    for _ in 0..10 {
        let (a, b) = (first.step(1.0).unwrap(), second.step(1.0).unwrap());
        assert_eq!(a.dt, b.dt);
        assert_eq!(a.iterations, b.iterations);
    }
    let bytes = |s: &wgsph::Snapshot| wgsph::export::ply::encode(s);
    assert!(bytes(&first.snapshot().unwrap()) == bytes(&second.snapshot().unwrap()));
}

/// WCSPH runs the same state equation and passes on both paths.
#[test]
fn wcsph_matches_the_cpu() {
    let sc = scene(&SMALL.replace(
        "min_iterations = 5\nmax_iterations = 5",
        "method = \"wcsph\"",
    ));
    let (sampled, params) = disordered(&sc, 0.05, 0.1);
    assert!(params.is_wcsph());
    let Some((mut cpu, mut gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    let (mut ec, mut eg) = (0.0, 0.0);
    for _ in 0..30 {
        let (a, b) = (cpu.step(1.0).unwrap(), gpu.step(1.0).unwrap());
        assert_eq!((a.iterations, b.iterations), (0, 0));
        assert!(!a.hit_iteration_cap && !b.hit_iteration_cap);
        assert!(
            (a.dt - b.dt).abs() <= 1e-5 * a.dt,
            "Δt {} vs {}",
            a.dt,
            b.dt
        );
        ec += a.compression_mean;
        eg += b.compression_mean;
    }
    let (sa, sb) = (cpu.snapshot().unwrap(), gpu.snapshot().unwrap());
    let dx = max_difference(&sa.positions, &sb.positions);
    let dp = sa
        .pressures
        .iter()
        .zip(&sb.pressures)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0f32, f32::max);
    let pmax = sa.pressures.iter().copied().fold(0.0f32, f32::max);
    eprintln!("WCSPH after 30 steps: max |Δx| = {dx:.3e} m, max |Δp| = {dp:.3e} Pa of {pmax:.3e}, compression {ec:.4e} / {eg:.4e}");
    assert!(dx <= 1e-4 * params.spacing(), "positions differ by {dx}");
    assert!(dp <= 1e-3 * pmax, "pressures differ by {dp}");
    assert!((ec - eg).abs() <= 1e-3 * ec);
}

/// A block thrown at 4 m/s along x, with 1 ms steps, in a domain `length` long with the scene
/// text `extra` added.
fn contact_scene(length: f64, extra: &str) -> String {
    format!(
        r#"
name = "impact"
[domain]
min = [0.0, 0.0, 0.0]
max = [{length}, 0.1, 0.04]
[[fluid]]
min = [0.1, 0.0, 0.0]
max = [0.18, 0.06, 0.04]
velocity = [4.0, 0.0, 0.0]
{extra}
[physics]
particle_radius = 0.005
[time]
end = 1.0
dt = 0.001
"#
    )
}

/// The wall contact, on both paths: a block thrown at 4 m/s against a wall, 40 steps of 1 ms.
/// The contacts happen in the same steps and the states agree.
#[test]
fn wall_contact_matches_the_cpu() {
    contact_matches_the_cpu(&contact_scene(0.2, ""), "impact", 40, None);
}

/// The same against an obstacle that stands off the floor (its face, top, bottom and edges): a
/// block thrown at 3 m/s, 100 steps of 2 ms.
#[test]
fn obstacle_contact_matches_the_cpu() {
    let (text, lo, hi) = common::obstacle_impact_scene("end = 1.0\ndt = 0.002");
    contact_matches_the_cpu(&text, "obstacle impact", 100, Some((lo, hi)));
}

/// The contact on both paths for the scene `text`: the same contacts in the same steps and the
/// same states; with an `obstacle` box, no particle inside it.
fn contact_matches_the_cpu(
    text: &str,
    label: &str,
    steps: usize,
    obstacle: Option<(glam::Vec3, glam::Vec3)>,
) {
    let sc = scene(text);
    let (sampled, params) = sampled_params(&sc);
    let Some((mut cpu, mut gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    let (mut cc, mut cg, mut oc, mut og) = (0u32, 0u32, 0.0f64, 0.0f64);
    for step in 0..steps {
        let (a, b) = (cpu.step(1.0).unwrap(), gpu.step(1.0).unwrap());
        if let Some((lo, hi)) = obstacle {
            let snap = gpu.snapshot().unwrap();
            for x in &snap.positions {
                let inside = (0..3).all(|k| x[k] > lo[k] && x[k] < hi[k]);
                assert!(
                    !inside,
                    "step {step}: a particle inside the obstacle at {x:?}"
                );
            }
        }
        cc += a.wall_contacts;
        cg += b.wall_contacts;
        oc = oc.max(a.wall_overshoot);
        og = og.max(b.wall_overshoot);
        assert_eq!((a.escaped, b.escaped), (0, 0));
    }
    let (sa, sb) = (cpu.snapshot().unwrap(), gpu.snapshot().unwrap());
    let dx = max_difference(&sa.positions, &sb.positions);
    eprintln!(
        "{label}, {steps} steps: wall contacts {cc} / {cg}, deepest overshoot stopped {oc:.3e} / {og:.3e} m (cpu / gpu), max |Δx| = {dx:.3e} m"
    );
    assert!(cc > 0, "the scene must exercise the contact");
    assert_eq!(cc, cg);
    assert!((oc - og).abs() <= 1e-3 * params.spacing() as f64);
    assert!(dx <= 1e-3 * params.spacing(), "positions differ by {dx}");
}

/// The depth rule for the fewest iterations (`solve_bounds`) on both paths: an 80-layer column
/// at rest takes 5 per step on each, the same count every step, with the same Δt.
#[test]
fn a_deep_column_takes_the_same_fewest_iterations_on_both_paths() {
    let sc = common::column_scene(4, 80, 0.01, 1.0);
    let (sampled, params) = sampled_params(&sc);
    let Some((mut cpu, mut gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    for step in 0..10 {
        let (x, y) = (cpu.step(1.0).unwrap(), gpu.step(1.0).unwrap());
        assert_eq!(x.iterations, y.iterations, "step {step}");
        assert!(
            (x.dt - y.dt).abs() <= 1e-6 * x.dt,
            "step {step}: Δt {} vs {}",
            x.dt,
            y.dt
        );
        if step > 0 {
            assert_eq!(x.iterations, 5, "step {step}");
        }
    }
}

/// The probes' sums on the device (`probes.wgsl`) are those of their CPU twin
/// (`probes::point_sums`) on the same state: a block thrown at an obstacle, with a pressure
/// sensor on the obstacle's face, a height gauge, a velocity probe and a force probe on the
/// obstacle, summed every step. The sums come back with the commit: asking for them then
/// records no dispatch of its own.
#[test]
fn probe_sums_on_the_device_match_their_cpu_twin() {
    let (text, _, _) = common::obstacle_impact_scene("end = 1.0\ndt = 0.002");
    let text = text.replace("[[obstacle]]", "[[obstacle]]\nname = \"box\"")
        + r#"
[[probe]]
name = "face"
kind = "pressure"
at = [0.25, 0.09, 0.02]
normal = [-1.0, 0.0, 0.0]
[[probe]]
name = "gauge"
kind = "height"
at = [0.2, 0.0, 0.02]
[[probe]]
name = "u"
kind = "velocity"
at = [0.2, 0.1, 0.02]
[[probe]]
name = "F"
kind = "force"
obstacle = "box"
"#;
    let sc = scene(&text);
    let (sampled, params) = sampled_params(&sc);
    let set = wgsph::probes::ProbeSet::new(&sc, &params).unwrap();
    assert_eq!(set.points(), &sampled.probe_points[..]);
    let Some(mut gpu) = gpu_on(
        &sc,
        &sampled,
        params,
        wgsph::gpu::shaders::KernelOptions::default(),
    ) else {
        return;
    };
    let mut wet = 0;
    for step in 0..60 {
        gpu.probes_due(0.0);
        gpu.step(1.0).unwrap();
        let before = gpu.dispatches();
        let device = gpu.probe_sums().unwrap();
        assert_eq!(
            gpu.dispatches(),
            before,
            "step {step}: the sums cost a dispatch"
        );
        let twin = wgsph::probes::point_sums(set.points(), &params, &gpu.snapshot().unwrap());
        common::assert_sums_agree(&device, &twin, &format!("step {step}"));
        wet += twin.iter().filter(|s| s.weight > 0.0).count();
        let (vd, vt) = (
            set.values(&device, gpu.time()),
            set.values(&twin, gpu.time()),
        );
        for (a, b) in vd.iter().zip(&vt) {
            assert!(
                (a - b).abs() <= 1e-4 * b.abs().max(1.0),
                "step {step}: {vd:?} vs {vt:?}"
            );
        }
    }
    assert!(
        wet > 1000,
        "the probes must read fluid ({wet} wet point sums)"
    );
}

/// Particle shifting (`solver.shifting`) moves the same particles by the same amounts on both
/// paths: after 60 steps of a dam break the two agree to 10⁻³ d, while the shift itself has
/// moved the fluid by more than 0.01 d from a run without it.
#[test]
fn particle_shifting_matches_the_cpu() {
    let shifted = scene(&dam_break_text().replace("[solver]", "[solver]\nshifting = 6.0"));
    let Some((apart, moved)) = against_the_plain_dam_break(&shifted) else {
        return;
    };
    eprintln!(
        "after 60 steps: CPU and GPU {apart:.2e} d apart; shifting moved the fluid {moved:.3} d"
    );
    assert!(apart <= 1e-3, "CPU and GPU shifted {apart} d apart");
    assert!(moved > 0.01, "shifting moved nothing: {moved} d");
}

/// The Smagorinsky eddy viscosity (`physics.smagorinsky`) acts the same on both paths: after
/// 60 steps of a dam break the two agree to 10⁻³ d (measured: to the bit on lavapipe), while
/// the eddy viscosity has moved the fluid by more than 10⁻³ d from an inviscid run (0.73 d).
#[test]
fn the_eddy_viscosity_matches_the_cpu() {
    let eddy = scene(&dam_break_text().replace("[physics]", "[physics]\nsmagorinsky = 0.12"));
    let params = disordered(&eddy, 0.05, 0.0).1;
    assert!(params.eddy_length2 > 0.0 && params.viscosity == 0.0);
    let Some((apart, moved)) = against_the_plain_dam_break(&eddy) else {
        return;
    };
    eprintln!(
        "after 60 steps: CPU and GPU {apart:.2e} d apart; the eddy viscosity moved the fluid {moved:.3} d"
    );
    assert!(apart <= 1e-3, "CPU and GPU {apart} d apart");
    assert!(moved > 1e-3, "the eddy viscosity moved nothing: {moved} d");
}

/// 60 steps of the dam break `sc` (a setting added to `dam_break()`) on both paths, from the
/// same disordered start as the plain dam break on the CPU path: how far apart the two paths'
/// positions end, and how far the CPU's are from the plain run's, in spacings. `None` without
/// an adapter.
fn against_the_plain_dam_break(sc: &wgsph::Scene) -> Option<(f32, f32)> {
    let plain = dam_break();
    let (sampled, params) = disordered(sc, 0.05, 0.0);
    let (mut cpu, mut gpu) = both_on(sc, &sampled, params)?;
    let (plain_sampled, plain_params) = disordered(&plain, 0.05, 0.0);
    assert_eq!(plain_sampled.fluid_positions, sampled.fluid_positions);
    let mut reference = common::cpu_on(&plain, &plain_sampled, plain_params);
    for _ in 0..60 {
        let (a, b) = (cpu.step(1.0).unwrap(), gpu.step(1.0).unwrap());
        assert_eq!(a.dt, b.dt);
        reference.step(1.0).unwrap();
    }
    let (c, g) = (cpu.snapshot().unwrap(), gpu.snapshot().unwrap());
    let d = params.spacing();
    let apart = max_difference(&c.positions, &g.positions) / d;
    let moved = max_difference(&c.positions, &reference.snapshot().unwrap().positions) / d;
    Some((apart, moved))
}
