//! Probes (`[[probe]]`): analytic checks on fluid at rest, `probes.csv` across a resume, bad
//! probe input, and the two paths against each other.

mod common;
use common::{outcome, resume_command, Case};

use std::path::Path;

/// `probes.csv` as (header, rows of numbers).
fn read_probes(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("probes.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap()
}

/// A 0.2 m column at rest, 10 × 10 across, with a floor sensor, a height gauge and a velocity
/// probe; and beside it (`obstacle`) the same tank with a box on the floor under 0.15 m of
/// water and a force probe on it.
const COLUMN: &str = include_str!("scenes/probe-column.toml");

const OBSTACLE: &str = include_str!("scenes/probe-obstacle.toml");

/// A 6 cm box lowered 4 cm into a pool, from 2 cm out of the water until its top is 2 cm under
/// it, then held there, with a force probe on it.
const MOVING_BOX: &str = include_str!("scenes/probe-moving-box.toml");

/// Runs `text` on `backend`: its folder (kept while the case lives) and the run's output.
fn run(text: &str, name: &str, backend: &str) -> (Case, std::path::PathBuf) {
    let case = Case::new(name, text);
    let (out, _) = case.run_on(backend, "out", &[]);
    (case, out)
}

/// VALIDATION: a floor sensor under a column at rest reads ρ0 g H within 0.5 % (what still
/// water holds every layer to, README), a height gauge reads H within d/8 (the step its line
/// is sampled at), the fluid's velocity is nil; a force probe on a box under 0.15 m of water
/// reads the weight of the water above its top within 1 % (the layers' 0.5 % and the face
/// grid's quadrature; the sides cancel, the bottom is flush with the floor and dry).
#[test]
fn probes_read_water_at_rest() {
    let (_column, out) = run(COLUMN, "probes-column", "cpu");
    let (h, rows) = read_probes(&out);
    assert_eq!(
        h,
        ["time", "floor", "gauge", "mid_x", "mid_y", "mid_z"].map(String::from)
    );
    // The initial state and every 0.05 s.
    assert_eq!(rows.len(), 7, "rows at t = 0, 0.05, …, 0.3");
    let rho_g_h = 1000.0 * 9.81 * 0.2;
    let last = rows.last().unwrap();
    let (p, gauge) = (last[column(&h, "floor")], last[column(&h, "gauge")]);
    let v = [3, 4, 5].map(|k| last[k]);
    eprintln!(
        "column at rest, 0.3 s: floor {p:.1} Pa (ρ0 g H = {rho_g_h:.1}), gauge {gauge:.5} m (H = 0.2), mid velocity {v:?}"
    );
    assert!((p / rho_g_h - 1.0).abs() < 0.005, "floor sensor {p} Pa");
    assert!((gauge - 0.2).abs() < 0.01 / 8.0, "gauge {gauge} m");
    assert!(v.iter().all(|c| c.abs() < 0.01), "velocity {v:?}");
    let png = std::fs::read(out.join("probes.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG", "probes.png is a PNG");

    let (_obstacle, out) = run(OBSTACLE, "probes-obstacle", "cpu");
    let (h, rows) = read_probes(&out);
    assert_eq!(h, ["time", "F_x", "F_y", "F_z"].map(String::from));
    let last = rows.last().unwrap();
    let weight = 1000.0 * 9.81 * 0.15 * (0.1 * 0.04);
    let f = [1, 2, 3].map(|k| last[k]);
    eprintln!("box under 0.15 m of water: force {f:?} N (weight above its top {weight:.3} N)");
    assert!((-f[1] / weight - 1.0).abs() < 0.01, "F_y = {} N", f[1]);
    assert!(f[0].abs() < 0.01 * weight && f[2].abs() < 0.01 * weight);
}

/// A force probe on a mesh obstacle (the built-in unit cube scaled to the box of
/// `probe-obstacle.toml`) reads what the box's does, within 2 %, the weight of the water above
/// it within 3 %; its torque about the tank's origin is the lever of the cube's centre times
/// that force, within 5 %.
#[test]
fn a_force_probe_on_a_mesh_obstacle_reads_the_boxs_force_and_torque() {
    let mesh = OBSTACLE
        .replace(
            "min = [0.05, 0.0, 0.03]\nmax = [0.15, 0.05, 0.07]",
            "mesh = \"builtin:cube.stl\"\nscale = [0.1, 0.05, 0.04]\ntranslate = [0.05, 0.0, 0.03]",
        )
        .replace(
            "obstacle = \"block\"",
            "obstacle = \"block\"\nabout = [0.0, 0.0, 0.0]",
        );
    assert!(mesh.contains("builtin:cube.stl") && mesh.contains("about"));
    let (_box_case, box_out) = run(OBSTACLE, "probes-box", "cpu");
    let (_mesh_case, mesh_out) = run(&mesh, "probes-mesh", "cpu");
    let (_, box_rows) = read_probes(&box_out);
    let (h, mesh_rows) = read_probes(&mesh_out);
    assert_eq!(
        h,
        ["time", "F_x", "F_y", "F_z", "F_tx", "F_ty", "F_tz"].map(String::from)
    );
    let (b, m) = (box_rows.last().unwrap(), mesh_rows.last().unwrap());
    let weight = 1000.0 * 9.81 * 0.15 * (0.1 * 0.04);
    let f = [m[1], m[2], m[3]];
    let torque = [m[4], m[5], m[6]];
    // The cube's centre: the force's line of action by symmetry.
    let c = [0.1, 0.025, 0.05];
    let lever = [
        c[1] * f[2] - c[2] * f[1],
        c[2] * f[0] - c[0] * f[2],
        c[0] * f[1] - c[1] * f[0],
    ];
    eprintln!(
        "mesh cube: force {f:?} N (box {:?}, weight above {weight:.3} N), torque {torque:?} N m (c × F = {lever:?})",
        &b[1..4]
    );
    assert!(
        (m[2] / b[2] - 1.0).abs() < 0.02,
        "F_y {} on the mesh, {} on the box",
        m[2],
        b[2]
    );
    assert!((-f[1] / weight - 1.0).abs() < 0.03, "F_y = {} N", f[1]);
    assert!(
        f[0].abs() < 0.03 * weight && f[2].abs() < 0.03 * weight,
        "{f:?}"
    );
    for k in [0, 2] {
        assert!(
            (torque[k] / lever[k] - 1.0).abs() < 0.05,
            "torque {torque:?} against c × F = {lever:?}"
        );
    }
}

/// A run stopped at 0.1 s and resumed to 0.3 s writes the `probes.csv` of a run made in one go.
#[test]
fn probes_continue_exactly_across_a_resume() {
    let (case, whole) = run(COLUMN, "probes-whole", "cpu");
    let (part, _) = case.run("part", &["--end-time", "0.1"]);
    let (ok, stderr) = outcome(resume_command(
        &part,
        "cpu",
        &["--quiet", "--end-time", "0.3"],
    ));
    assert!(ok, "{stderr}");
    let (a, b) = (
        std::fs::read(whole.join("probes.csv")).unwrap(),
        std::fs::read(part.join("probes.csv")).unwrap(),
    );
    assert!(a == b, "probes.csv differs after the resume");
}

/// Bad probe input: one `error:` line naming the probe and what would work.
#[test]
fn bad_probes_are_errors_that_name_them() {
    let base = COLUMN.split("[[probe]]").next().unwrap().to_string();
    for (probe, expect) in [
        (
            "[[probe]]\nname = \"P1\"\nkind = \"temperature\"\nat = [0.05, 0.1, 0.05]",
            vec!["P1", "temperature", "pressure", "force"],
        ),
        (
            "[[probe]]\nname = \"P2\"\nkind = \"pressure\"\nat = [0.5, 0.1, 0.05]",
            vec!["P2", "outside the domain"],
        ),
        (
            "[[probe]]\nname = \"F\"\nkind = \"force\"",
            vec!["\"F\"", "names no obstacle"],
        ),
        (
            "[[probe]]\nname = \"F\"\nkind = \"force\"\nobstacle = \"wall\"",
            vec!["\"F\"", "\"wall\""],
        ),
        (
            "[[probe]]\nname = \"A\"\nkind = \"height\"\nat = [0.05, 0.0, 0.05]\n[[probe]]\nname = \"A\"\nkind = \"velocity\"\nat = [0.05, 0.1, 0.05]",
            vec!["\"A\"", "twice"],
        ),
        (
            "[[probe]]\nname = \"a b\"\nkind = \"height\"\nat = [0.05, 0.0, 0.05]",
            vec!["a b", "letters, digits"],
        ),
    ] {
        let case = Case::new("probes-bad", &format!("{base}{probe}\n"));
        let (ok, err) = outcome(case.command("out", "cpu", &["--quiet"]));
        assert!(!ok, "{probe}: accepted");
        for e in expect {
            assert!(err.contains(e), "{probe}: {err} lacks {e}");
        }
        assert!(!case.at("out").exists(), "{probe}: wrote output");
    }
}

/// The GPU path's probes agree with the CPU's to the parity tolerances of the state they
/// read, and two GPU runs write the same bytes.
#[test]
fn gpu_probes_match_the_cpu() {
    if common::gpu().is_none() {
        return;
    }
    let (case, cpu) = run(COLUMN, "probes-cpu", "cpu");
    let (g1, _) = case.run_on("gpu", "gpu1", &[]);
    let (g2, _) = case.run_on("gpu", "gpu2", &[]);
    let (a, b) = (
        std::fs::read(g1.join("probes.csv")).unwrap(),
        std::fs::read(g2.join("probes.csv")).unwrap(),
    );
    assert!(a == b, "two GPU runs wrote different probes.csv");
    let ((hc, rc), (hg, rg)) = (read_probes(&cpu), read_probes(&g1));
    assert_eq!(hc, hg);
    assert_eq!(rc.len(), rg.len());
    for (x, y) in rc.iter().zip(&rg) {
        // Sample times: the steps' Δt agree to f32 rounding of their reductions.
        assert!(
            (x[0] - y[0]).abs() < 1e-6,
            "sample times {} vs {}",
            x[0],
            y[0]
        );
        // Pressure within 1e-3 of ρ0 g H, height within 1e-3 d, velocity within 1 mm/s.
        assert!(
            (x[1] - y[1]).abs() < 1e-3 * 1962.0,
            "floor {} vs {}",
            x[1],
            y[1]
        );
        assert!((x[2] - y[2]).abs() < 1e-5, "gauge {} vs {}", x[2], y[2]);
        for k in 3..6 {
            assert!((x[k] - y[k]).abs() < 1e-3, "velocity {} vs {}", x[k], y[k]);
        }
    }
}

/// VALIDATION: a force probe reads a moving obstacle's faces where it stands. The box lowered
/// into the pool and held there settles to Archimedes' ρ0 g L³ within 2 % (the lattice's fixed
/// box reads +0.6 %; the fluid the motion stirred has not quite come back), pushed straight up
/// (sideways under 1 % of it). Read on its faces at t = 0, the bottom 0.06 m up and the top
/// out of the water, the probe would give ρ0 g L² (h − 0.06), about 0.7 of that.
#[test]
fn a_force_probe_reads_a_moving_obstacle_where_it_stands() {
    let (_case, out) = run(MOVING_BOX, "probes-moving", "cpu");
    let (h, rows) = read_probes(&out);
    assert_eq!(h, ["time", "F_x", "F_y", "F_z"].map(String::from));
    let buoyancy = 1000.0 * 9.81 * 0.06f64.powi(3);
    let settled: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] >= 3.5 - 1e-9).collect();
    assert!(settled.len() >= 5, "{} rows after 3.5 s", settled.len());
    for r in settled {
        eprintln!(
            "t = {:.2} s: F = ({:.4}, {:.4}, {:.4}) N, ρ0 g L³ = {buoyancy:.4} N",
            r[0], r[1], r[2], r[3]
        );
        assert!(
            (r[2] / buoyancy - 1.0).abs() < 0.02,
            "t = {}: F_y = {} N",
            r[0],
            r[2]
        );
        assert!(
            r[1].abs().max(r[3].abs()) < 0.01 * buoyancy,
            "t = {}: {r:?}",
            r[0]
        );
    }
}

/// The GPU path sums at a moving obstacle's probe points where the obstacle stands: each step's
/// device sums are the CPU's `point_sums` at the points placed at the state's time
/// (`common::assert_sums_agree`), while the box moves.
#[test]
fn gpu_force_probes_follow_a_moving_obstacle() {
    let sc = common::scene(MOVING_BOX);
    let (sampled, params) = common::sampled_params(&sc);
    assert!(!sampled.probe_motion.is_empty());
    let Some(mut gpu) = common::gpu_on(
        &sc,
        &sampled,
        params,
        wgsph::gpu::shaders::KernelOptions::default(),
    ) else {
        return;
    };
    use wgsph::Solver;
    let mut moved = 0.0f32;
    for step in 0..120 {
        gpu.probes_due(0.0);
        gpu.step(4.0).unwrap();
        let device = gpu.probe_sums().unwrap();
        let placed = sampled
            .probe_motion
            .place(&sampled.probe_points, gpu.time());
        moved = moved.max((placed[0].at - sampled.probe_points[0].at).length());
        let twin = wgsph::probes::point_sums(&placed, &params, &gpu.snapshot().unwrap());
        common::assert_sums_agree(&device, &twin, &format!("step {step}"));
    }
    // The box has moved by then (0.25 s: 1.5 mm), more than the sums' tolerance could hide.
    assert!(moved > 1e-3, "the probe points moved {moved} m");
}
