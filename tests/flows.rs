//! Water that comes in and goes out (`[[emitter]]`, `[[sink]]`, `domain.open`):
//! the emitted volume against u A t, a sink that swallows a block, a stream through an open
//! face, Torricelli's law through an orifice, and exact resumes while an emitter runs; the GPU
//! path held to the CPU's counts and positions, and to itself.
//! `cargo test --release --test flows -- --nocapture` prints the figures.

mod common;

use common::{outcome, resume_command, scene, Case};
use glam::Vec3;
use wgsph::Solver;

/// A 0.2 × 0.3 × 0.1 m tank, empty at the start, filled from a 4 × 4 cm nozzle 5 cm under its
/// top pointing down at 1 m/s, then `rest` (TOML appended).
fn filling(rest: &str) -> String {
    format!(
        r#"
name = "fill"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.3, 0.1]
[[emitter]]
name = "tap"
center = [0.1, 0.25, 0.05]
normal = [0.0, -1.0, 0.0]
size = [0.04, 0.04]
speed = 1.0
end = 0.45
[physics]
particle_radius = 0.005
viscosity = 0.001
[time]
end = 0.8
[output]
fps = 10
formats = ["ply"]
{rest}
"#
    )
}

/// An emitter of area A at speed u runs for t seconds with nothing removed: the fluid's
/// volume N d³ is u A t within 2 %, its mean compression over the run stays within η, and no
/// density spike forms under the nozzle (largest ρ/ρ0 − 1 within 3 d of it printed and held
/// below 3 %).
#[test]
fn an_emitter_pours_u_a_t() {
    let sc = scene(&filling(""));
    for on_gpu in [false, true] {
        let Some((s, params)) = common::solver(&sc, on_gpu) else {
            continue;
        };
        pours_u_a_t(&sc, s, params);
    }
}

fn pours_u_a_t(sc: &wgsph::Scene, mut s: Box<dyn Solver>, params: wgsph::Params) {
    let d = params.spacing();
    let (mut compression, mut steps, mut emitted, mut near_max) = (0.0, 0u32, 0u64, 0.0f32);
    let nozzle = Vec3::new(0.1, 0.25, 0.05);
    while s.time() < 0.8 - 1e-9 {
        let st = s.step(0.8 - s.time()).unwrap();
        compression += st.compression_mean;
        steps += 1;
        emitted += st.emitted as u64;
        assert_eq!(st.removed, 0);
        let snap = s.snapshot().unwrap();
        for (x, rho) in snap.positions.iter().zip(&snap.densities) {
            if (*x - nozzle).length() < 3.0 * d {
                near_max = near_max.max(rho / params.rest_density - 1.0);
            }
        }
    }
    let snap = s.snapshot().unwrap();
    let n = snap.positions.len();
    let volume = n as f64 * (d as f64).powi(3);
    let expected = 1.0 * 0.04 * 0.04 * 0.45;
    let mean = compression / steps as f64;
    eprintln!(
        "{}: emitted {emitted} particles: N d³ = {volume:.3e} m³ against u A t = {expected:.3e} ({:+.2} %), mean compression {:.4} %, largest ρ/ρ0 − 1 within 3 d of the nozzle {:.3} %",
        s.backend(),
        100.0 * (volume / expected - 1.0),
        100.0 * mean,
        100.0 * near_max
    );
    assert_eq!(n as u64, emitted);
    assert!(
        (volume / expected - 1.0).abs() < 0.02,
        "{volume} against {expected}"
    );
    assert!(
        mean <= sc.solver.max_density_error,
        "mean compression {mean}"
    );
    assert!(
        near_max < 0.03,
        "density spike under the nozzle: {near_max}"
    );
    // Ids are unique, ascending, and the emitted ones are new.
    assert!(snap.ids.windows(2).all(|w| w[0] < w[1]));
}

/// A block that falls into a sink is gone: `removed` sums to its count, nothing is left in
/// the sink, and the run goes on with no fluid.
#[test]
fn a_sink_swallows_a_falling_block() {
    let sc = scene(
        r#"
name = "sink"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.3, 0.1]
[[fluid]]
min = [0.05, 0.2, 0.03]
max = [0.1, 0.25, 0.08]
[[sink]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.08, 0.1]
[physics]
particle_radius = 0.005
[time]
end = 0.6
"#,
    );
    for on_gpu in [false, true] {
        let Some((mut s, _)) = common::solver(&sc, on_gpu) else {
            continue;
        };
        let n0 = s.fluid_count();
        assert_eq!(n0, 125);
        let mut removed = 0u64;
        while s.time() < 0.6 - 1e-9 {
            removed += s.step(0.6 - s.time()).unwrap().removed as u64;
        }
        eprintln!("{}: sink: {removed} of {n0} removed", s.backend());
        assert_eq!(removed, n0 as u64);
        assert_eq!(s.fluid_count(), 0);
        assert!(s.snapshot().unwrap().positions.is_empty());
    }
}

/// A stream aimed at an open face flows out through it: no particle is ever beyond the face,
/// none is put back, and the outflow is counted as removed.
#[test]
fn a_stream_leaves_through_an_open_face() {
    let case = Case::new("flows-open", OPEN_FACE);
    for backend in ["cpu", "gpu"] {
        if backend == "gpu" && common::gpu().is_none() {
            continue;
        }
        leaves_through_the_face(&case, backend);
    }
}

fn leaves_through_the_face(case: &Case, backend: &str) {
    let (out, _) = case.run_on(backend, backend, &[]);
    let summary = common::summary(&out);
    assert_eq!(summary.backend, backend);
    eprintln!(
        "{backend}: open face: {} emitted, {} removed, {} left, {} escaped",
        summary.emitted_particles,
        summary.removed_particles,
        summary.fluid_particles,
        summary.escaped_particles
    );
    assert!(
        summary.removed_particles > 200,
        "{}",
        summary.removed_particles
    );
    assert_eq!(
        summary.emitted_particles - summary.removed_particles,
        summary.fluid_particles as u64
    );
    assert_eq!(summary.escaped_particles, 0);
    for k in 0..=6 {
        let bytes = std::fs::read(out.join(format!("frames/frame_{k:05}.ply"))).unwrap();
        let xs = wgsph::export::ply::positions(&bytes).unwrap();
        assert!(
            xs.iter().all(|x| x.x <= 0.3),
            "frame {k}: a particle beyond the open face"
        );
    }
}

/// A run split while the emitter pours (and the sink drains) and resumed ends with the bytes of
/// a run made in one go; two runs are bit-identical.
#[test]
fn a_pour_resumes_exactly() {
    let text = filling("[[sink]]\nmin = [0.15, 0.0, 0.0]\nmax = [0.2, 0.02, 0.1]");
    let case = Case::new("flows-resume", &text);
    let (whole, _) = case.run("whole", &[]);
    let (again, _) = case.run("again", &[]);
    let (part, _) = case.run("part", &["--end-time", "0.3"]);
    let (ok, stderr) = outcome(resume_command(
        &part,
        "cpu",
        &["--quiet", "--end-time", "0.8"],
    ));
    assert!(ok, "{stderr}");
    for k in [3, 8] {
        let frame = |dir: &std::path::Path| {
            std::fs::read(dir.join(format!("frames/frame_{k:05}.ply"))).unwrap()
        };
        assert!(frame(&whole) == frame(&again), "frame {k}: two runs differ");
        assert!(
            frame(&whole) == frame(&part),
            "frame {k}: the resumed run differs"
        );
    }
    let (a, b) = (common::summary(&whole), common::summary(&part));
    assert_eq!(
        (a.emitted_particles, a.removed_particles),
        (b.emitted_particles, b.removed_particles)
    );
    assert!(a.removed_particles > 0 && a.emitted_particles > 0);
}

/// Both paths lay the same layers, drop the same particles and move the rest alike: a tank
/// filled from the tap while a sink in its floor corner drains it, stepped side by side for
/// 0.5 s. Every step emits and removes the same counts and takes the same Δt; the ids are the
/// same set, and the positions agree to 10⁻³ d (the paths add in the same order, so they are
/// bit-identical where the driver rounds like the CPU). The tap outgrows the GPU's first
/// buffers on the way.
#[test]
fn cpu_and_gpu_agree_while_fluid_comes_and_goes() {
    let tap = filling("[[sink]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.03, 0.1]");
    let open = OPEN_FACE.to_string();
    for (text, end, least) in [
        (tap, 0.5, 50),
        (open, 0.3, 50),
        (TORRICELLI.into(), 0.25, 100),
    ] {
        let sc = scene(&text);
        let (sampled, params) = common::sampled_params(&sc);
        let Some((mut cpu, mut gpu)) = common::both_on(&sc, &sampled, params) else {
            return;
        };
        let d = params.spacing();
        let (mut emitted, mut removed, mut apart) = (0u64, 0u64, 0.0f32);
        let room = gpu.capacity();
        while cpu.time() < end - 1e-9 {
            let (a, b) = (
                cpu.step(end - cpu.time()).unwrap(),
                gpu.step(end - gpu.time()).unwrap(),
            );
            let step = cpu.steps();
            assert_eq!(
                (a.dt, a.emitted, a.removed, a.escaped),
                (b.dt, b.emitted, b.removed, b.escaped),
                "{}, step {step}",
                sc.name
            );
            emitted += a.emitted as u64;
            removed += a.removed as u64;
            let (c, g) = (cpu.snapshot().unwrap(), gpu.snapshot().unwrap());
            assert_eq!(c.ids, g.ids, "{}, step {step}", sc.name);
            apart = apart.max(common::max_difference(&c.positions, &g.positions) / d);
        }
        eprintln!(
            "{}: CPU and GPU side by side to {end} s: {emitted} emitted, {removed} removed, at most {apart:.2e} d apart; GPU room for {room}, then {}",
            sc.name,
            gpu.capacity()
        );
        // The tap's early room (a quarter of its run's emission) is outgrown, and the run
        // goes on unchanged through the new buffers.
        if sc.name == "fill" {
            assert!(gpu.capacity() > room, "the GPU buffers did not grow");
        }
        assert!(removed >= least, "{}: {removed} removed", sc.name);
        assert!(apart <= 1e-3, "{}: CPU and GPU {apart} d apart", sc.name);
    }
}

/// The GPU path's pour: u A t on the device as on the CPU, two GPU runs are bit-identical, and
/// a GPU run split while the emitter runs and resumed ends with the bytes of the whole run.
#[test]
fn the_gpu_path_pours_deterministically_and_resumes_exactly() {
    if common::gpu().is_none() {
        return;
    }
    let text = filling("[[sink]]\nmin = [0.15, 0.0, 0.0]\nmax = [0.2, 0.02, 0.1]");
    let case = Case::new("flows-gpu", &text);
    let (whole, _) = case.run_on("gpu", "whole", &[]);
    let (again, _) = case.run_on("gpu", "again", &[]);
    let (part, _) = case.run_on("gpu", "part", &["--end-time", "0.3"]);
    let (ok, stderr) = outcome(resume_command(
        &part,
        "gpu",
        &["--quiet", "--end-time", "0.8"],
    ));
    assert!(ok, "{stderr}");
    for k in [3, 8] {
        let frame = |dir: &std::path::Path| {
            std::fs::read(dir.join(format!("frames/frame_{k:05}.ply"))).unwrap()
        };
        assert!(
            frame(&whole) == frame(&again),
            "frame {k}: two GPU runs differ"
        );
        assert!(
            frame(&whole) == frame(&part),
            "frame {k}: the resumed GPU run differs"
        );
    }
    let (a, b) = (common::summary(&whole), common::summary(&part));
    assert_eq!(a.backend, "gpu");
    assert_eq!(
        (a.emitted_particles, a.removed_particles),
        (b.emitted_particles, b.removed_particles)
    );
    assert!(a.removed_particles > 0 && a.emitted_particles > 0);
}

/// Torricelli (`TORRICELLI`): a tank 0.24 × 0.24 m holding 0.2 m of water drains through a square orifice
/// 8 d wide in its floor (a 2 cm slab of four boxes) into a sink. Its level follows
/// dh/dt = −C_d (A_o/A_t) √(2 g h) with one C_d, fitted over the run, in [0.55, 0.75], and the
/// fit stays within 5 % of h(t) until h is 5 d.
#[test]
fn a_tank_drains_through_an_orifice_by_torricelli() {
    let sc = scene(TORRICELLI);
    for on_gpu in [false, true] {
        let Some((s, params)) = common::solver(&sc, on_gpu) else {
            continue;
        };
        drains_by_torricelli(s, params);
    }
}

fn drains_by_torricelli(mut s: Box<dyn Solver>, params: wgsph::Params) {
    let d = params.spacing() as f64;
    let (a_t, a_o, g) = (0.24 * 0.24, 0.08 * 0.08, 9.81);
    let level = |s: &dyn Solver| {
        let snap = s.snapshot().unwrap();
        let above = snap.positions.iter().filter(|x| x.y > 0.1).count();
        above as f64 * d.powi(3) / a_t
    };
    let mut samples = vec![(0.0, level(s.as_ref()))];
    let mut next = 0.05;
    while s.time() < 1.6 - 1e-9 {
        s.step(next - s.time()).unwrap();
        if s.time() >= next - 1e-9 {
            samples.push((s.time(), level(s.as_ref())));
            next += 0.05;
        }
    }
    let h0 = samples[0].1;
    let used: Vec<(f64, f64)> = samples
        .iter()
        .copied()
        .filter(|&(_, h)| h >= 5.0 * d)
        .collect();
    // √h = √h0 − k t with k = C_d (A_o/A_t) √(g/2): least squares for k through (0, √h0).
    let (num, den) = used.iter().fold((0.0, 0.0), |(n, m), &(t, h)| {
        (n + t * (h0.sqrt() - h.sqrt()), m + t * t)
    });
    let k = num / den;
    let cd = k / ((a_o / a_t) * (g / 2.0f64).sqrt());
    let fit = |t: f64| (h0.sqrt() - k * t).max(0.0).powi(2);
    let worst = used
        .iter()
        .map(|&(t, h)| (fit(t) / h - 1.0).abs())
        .fold(0.0, f64::max);
    for &(t, h) in &samples {
        eprintln!("t {t:.2} s: h {h:.4} m, fit {:.4}", fit(t));
    }
    eprintln!(
        "{}: Torricelli: C_d = {cd:.3} over {} samples down to h = 5 d; the fit within {:.1} % of h(t)",
        s.backend(),
        used.len(),
        100.0 * worst
    );
    assert!(used.len() >= 10, "the level fell below 5 d too soon");
    assert!((0.55..=0.75).contains(&cd), "C_d = {cd}");
    assert!(worst < 0.05, "the fit is {worst} off h(t)");
}

/// A tank 0.24 × 0.24 m holding 0.2 m of water over a 2 cm floor slab of four boxes that leave
/// a square orifice 8 d wide, with a sink under it.
const TORRICELLI: &str = r#"
name = "torricelli"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.24, 0.34, 0.24]
[[fluid]]
min = [0.0, 0.1, 0.0]
max = [0.24, 0.3, 0.24]
[[obstacle]]
min = [0.0, 0.08, 0.0]
max = [0.08, 0.1, 0.24]
[[obstacle]]
min = [0.16, 0.08, 0.0]
max = [0.24, 0.1, 0.24]
[[obstacle]]
min = [0.08, 0.08, 0.0]
max = [0.16, 0.1, 0.08]
[[obstacle]]
min = [0.08, 0.08, 0.16]
max = [0.16, 0.1, 0.24]
[[sink]]
min = [0.0, 0.0, 0.0]
max = [0.24, 0.05, 0.24]
[physics]
particle_radius = 0.005
viscosity = 0.001
[time]
end = 1.6
"#;

/// A 4 × 4 cm stream at 1.5 m/s along x towards the open face +x of a 0.3 m channel.
const OPEN_FACE: &str = r#"
name = "open"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.2, 0.06]
open = ["+x"]
[[emitter]]
center = [0.05, 0.05, 0.03]
normal = [1.0, 0.0, 0.0]
size = [0.04, 0.04]
speed = 1.5
[physics]
particle_radius = 0.005
[time]
end = 0.6
[output]
fps = 10
formats = ["ply"]
"#;
