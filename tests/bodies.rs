//! Floating rigid bodies (`[[body]]`): a box floats at rest and level with its weight carried
//! by the fluid, the momentum of fluid and body together changes by gravity's impulse alone (on
//! both paths), a box denser than water sinks and rests on the floor, resume is exact (on both
//! paths), the GPU path floats a box and a mesh sphere as the CPU does, a mesh box body is the
//! box body, a sphere floats at its draft and its posed mesh opens in meshio, and bad bodies
//! are refused by name. `cargo test --release --test bodies -- --nocapture` prints the
//! figures.

mod common;

use common::{outcome, resume_command, scene, Case};
use glam::{DQuat, DVec3};
use wgsph::Solver;

/// A 0.3 × 0.3 m pool 0.1 m deep (r = 5 mm) with a 12 × 4 × 12 cm box of `density` half
/// under its surface, its middle at the pool's level, and height gauges at two corners.
fn pool(density: f64, end: f64) -> String {
    format!(
        r#"
name = "float"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.25, 0.3]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.1, 0.3]
[[body]]
name = "crate"
min = [0.09, 0.08, 0.09]
max = [0.21, 0.12, 0.21]
density = {density:?}
[physics]
particle_radius = 0.005
viscosity = 0.001
[time]
end = {end:?}
[output]
fps = 20
formats = []
probe_dt = 0.01
[[probe]]
name = "h1"
kind = "height"
at = [0.03, 0.0, 0.03]
[[probe]]
name = "h2"
kind = "height"
at = [0.27, 0.0, 0.15]
"#
    )
}

/// The angle between the body's up axis and the world's (degrees).
fn tilt(orientation: [f64; 4]) -> f64 {
    let [w, x, y, z] = orientation;
    let up = DQuat::from_xyzw(x, y, z, w) * DVec3::Y;
    up.dot(DVec3::Y).clamp(-1.0, 1.0).acos().to_degrees()
}

/// A box of half the water's density, released half under, floats: over the last 0.5 s of
/// 1.5 s the fluid carries its weight to 1 %, it moves less than 5 mm/s, stays level to 2°, and
/// its draft below the gauges' level is (ρ_b/ρ0) H within 5 %, a twentieth of a spacing at
/// this 4-spacing-high box, on both paths. (The issue's 3 % for 250, 500 and 750 kg/m³ is
/// `floats_at_archimedes_draft`, not met yet.)
#[test]
fn a_box_of_half_the_density_floats_level_at_its_draft() {
    for on_gpu in [false, true] {
        half_density_box_floats(on_gpu);
    }
}

fn half_density_box_floats(on_gpu: bool) {
    let sc = scene(&pool(500.0, 1.5));
    let Some((mut s, _)) = common::solver(&sc, on_gpu) else {
        return;
    };
    let (mut samples, mut speed, mut worst_tilt, mut load) = (Vec::new(), 0.0f64, 0.0f64, 0.0);
    let points = wgsph::probes::ProbeSet::new(&sc, &common::sampled_params(&sc).1).unwrap();
    while s.time() < 1.5 - 1e-9 {
        s.step(1.5 - s.time()).unwrap();
        if s.time() >= 1.0 {
            let b = &s.bodies()[0];
            speed = speed.max(DVec3::from_array(b.state.velocity).length());
            worst_tilt = worst_tilt.max(tilt(b.state.orientation));
            let level: f64 = points
                .values(&s.probe_sums().unwrap(), s.time())
                .iter()
                .sum::<f64>()
                / 2.0;
            samples.push((b.state.position[1], level));
            load = b.state.force[1] / (b.mass * 9.81);
        }
    }
    let n = samples.len() as f64;
    let y = samples.iter().map(|s| s.0).sum::<f64>() / n;
    let level = samples.iter().map(|s| s.1).sum::<f64>() / n;
    let draft = level - (y - 0.02);
    let expected = 0.5 * 0.04;
    eprintln!(
        "{} path, ρ_b = 500: draft {draft:.5} m against {expected:.5} ({:+.1} %), level {level:.5} m, fastest {speed:.4} m/s, tilt {worst_tilt:.3}°, the fluid carries {load:.4} of its weight",
        s.backend(),
        100.0 * (draft / expected - 1.0)
    );
    assert!(
        (load - 1.0).abs() < 0.01,
        "the fluid carries {load} of the weight"
    );
    assert!(speed < 5e-3, "still moving at {speed} m/s");
    assert!(worst_tilt < 2.0, "tilted {worst_tilt}°");
    assert!((draft / expected - 1.0).abs() < 0.05, "draft {draft}");
}

/// The issue's Archimedes bar: boxes of 250, 500 and 750 kg/m³ float at (ρ_b/ρ0) H within 3 %.
/// Measured at r = 5 mm (12 × 4 spacings): +18 %, +0.4 % and −8 %; the draft moves 0.79 as far
/// as the weight asks (`docs/known-problems.md`).
#[test]
#[ignore = "known problem: drafts off by +18 / +0.4 / −8 % on the lattice start (docs/known-problems.md)"]
fn floats_at_archimedes_draft() {
    archimedes_drafts(wgsph::lattice::Lattice::Cubic);
}

/// The same on the BCC crystal (`physics.lattice = "bcc"`). Measured: −11.0 %, −0.3 % and
/// −5.7 %, the draft moving 0.97 as far as the weight asks (`docs/wall-pressure.md#the-bcc-crystal`).
#[test]
#[ignore = "known problem: drafts off by −11 / −0.3 / −6 % on the BCC crystal (docs/wall-pressure.md)"]
fn floats_at_archimedes_draft_on_the_bcc_crystal() {
    archimedes_drafts(wgsph::lattice::Lattice::Bcc);
}

/// Each box's draft below the gauges' level over the last 0.5 s of 2 s, against (ρ_b/ρ0) H.
fn archimedes_drafts(lattice: wgsph::lattice::Lattice) {
    for density in [250.0, 500.0, 750.0] {
        let mut sc = scene(&pool(density, 2.0));
        sc.physics.lattice = lattice;
        let (mut s, _) = common::solver(&sc, false).unwrap();
        let points = wgsph::probes::ProbeSet::new(&sc, &common::sampled_params(&sc).1).unwrap();
        let mut samples = Vec::new();
        while s.time() < 2.0 - 1e-9 {
            s.step(2.0 - s.time()).unwrap();
            if s.time() >= 1.5 {
                let level: f64 = points
                    .values(&s.probe_sums().unwrap(), s.time())
                    .iter()
                    .sum::<f64>()
                    / 2.0;
                samples.push(level - (s.bodies()[0].state.position[1] - 0.02));
            }
        }
        let draft = samples.iter().sum::<f64>() / samples.len() as f64;
        let expected = density / 1000.0 * 0.04;
        eprintln!(
            "{lattice:?}, ρ_b = {density}: draft {draft:.5} m against {expected:.5} ({:+.1} %)",
            100.0 * (draft / expected - 1.0)
        );
        assert!(
            (draft / expected - 1.0).abs() < 0.03,
            "ρ_b = {density}: draft {draft}"
        );
    }
}

/// A block of water and a box thrown into it fall together through a tall empty tank for
/// A box thrown into a free-falling blob of water (ν = `viscosity`) for 0.3 s without touching
/// a wall: the change of the momentum of fluid and body, less gravity's impulse (M_f + M_b) g t,
/// over that impulse; the x momentum's drift (gravity has none) over the 0.16 N s the box was
/// thrown with; and what the box handed the water, over the same.
fn thrown_box(viscosity: f64, smagorinsky: f64, on_gpu: bool) -> Option<(f64, f64, f64)> {
    let sc = scene(&format!(
        r#"
name = "throw"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.5, 1.2, 0.2]
[[fluid]]
min = [0.2, 0.8, 0.05]
max = [0.35, 0.95, 0.15]
[[body]]
min = [0.06, 0.85, 0.07]
max = [0.12, 0.9, 0.13]
density = 600.0
velocity = [1.5, 0.0, 0.0]
[physics]
particle_radius = 0.005
viscosity = {viscosity:?}
smagorinsky = {smagorinsky:?}
[time]
end = 0.3
"#
    ));
    let (mut s, params) = common::solver(&sc, on_gpu)?;
    let m = params.particle_mass as f64;
    let momentum = |s: &dyn Solver| {
        let snap = s.snapshot().unwrap();
        let fluid: DVec3 = snap.velocities.iter().map(|v| m * v.as_dvec3()).sum();
        let b = &s.bodies()[0];
        (
            fluid,
            b.mass * DVec3::from_array(b.state.velocity),
            snap.positions.len() as f64 * m + b.mass,
        )
    };
    let (f0, b0, mass) = momentum(s.as_ref());
    let mut push = 0.0f64;
    while s.time() < 0.3 - 1e-9 {
        s.step(0.3 - s.time()).unwrap();
        push = push.max(s.bodies()[0].state.force[0].abs());
    }
    let (f1, b1, _) = momentum(s.as_ref());
    let change = (f1 + b1) - (f0 + b0);
    let impulse = mass * 0.3 * DVec3::new(0.0, -9.81, 0.0);
    let miss = (change - impulse).length() / impulse.length();
    let body_mass = s.bodies()[0].mass;
    let exchanged = (b1 - b0 - body_mass * 0.3 * DVec3::new(0.0, -9.81, 0.0)).length();
    let thrown = b0.length();
    eprintln!(
        "{} path, ν = {viscosity}, C_s = {smagorinsky}: momentum change {change:?} against gravity's impulse {impulse:?}: off by {:.3} %, x drift {:.3} % of the throw; the fluid gave the body {exchanged:.4} N s (largest push {push:.3} N)",
        s.backend(),
        100.0 * miss,
        100.0 * change.x.abs() / thrown
    );
    Some((miss, change.x.abs() / thrown, exchanged / thrown))
}

/// Inviscid, the box's momentum goes into the water through its samples' pressure alone: the
/// total changes by gravity's impulse within 1 %, on both paths.
#[test]
fn fluid_and_body_change_momentum_by_gravity_alone() {
    for on_gpu in [false, true] {
        let Some((miss, _, exchanged)) = thrown_box(0.0, 0.0, on_gpu) else {
            continue;
        };
        assert!(miss < 0.01, "off by {miss}");
        // The box came in with 0.16 N s across; most of it must have gone into the water.
        assert!(
            exchanged > 0.5,
            "the body and the water barely met: {exchanged} of the throw"
        );
    }
}

/// Viscous, the no-slip drag of the water on the box's samples is handed to the box too: the x
/// momentum, which gravity does not change, keeps to 1 % of the throw.
#[test]
fn a_viscous_fluid_drags_the_body_and_keeps_the_momentum() {
    viscous_momentum_is_kept(0.01, 0.0);
}

/// With the Smagorinsky eddy viscosity (`physics.smagorinsky = 0.12`, ν = 0) the drag on the
/// box's samples takes each particle's own ν_i, as the fluid's substep does: the same bars.
#[test]
fn the_eddy_viscosity_drags_the_body_and_keeps_the_momentum() {
    viscous_momentum_is_kept(0.0, 0.12);
}

/// On both paths, the thrown box at viscosity ν and Smagorinsky constant C_s: the total changes
/// by gravity's impulse within 1 %, the x momentum keeps to 1 % of the throw, and most of the
/// throw went into the water.
fn viscous_momentum_is_kept(viscosity: f64, smagorinsky: f64) {
    for on_gpu in [false, true] {
        let Some((miss, drift, exchanged)) = thrown_box(viscosity, smagorinsky, on_gpu) else {
            continue;
        };
        assert!(miss < 0.01, "off by {miss}");
        assert!(drift < 0.01, "x momentum drifted by {drift} of the throw");
        assert!(
            exchanged > 0.5,
            "the body and the water barely met: {exchanged} of the throw"
        );
    }
}

/// A box of 1,200 kg/m³ sinks through the pool and rests on its floor: its bottom within a
/// hundredth of a spacing of the floor, still and level. Measured: released 4 cm above the
/// floor it hovers with its bottom at 3.7 cm, the fluid carrying its weight
/// (`docs/known-problems.md`).
#[test]
#[ignore = "known problem: a submerged box 1.2 times as dense as water hovers on the lattice start (docs/known-problems.md)"]
fn a_box_denser_than_water_sinks_and_rests_on_the_floor() {
    let sc = scene(
        &pool(1200.0, 1.5)
            .replace("min = [0.09, 0.08, 0.09]", "min = [0.09, 0.04, 0.09]")
            .replace("max = [0.21, 0.12, 0.21]", "max = [0.21, 0.08, 0.21]"),
    );
    let (mut s, params) = common::solver(&sc, false).unwrap();
    common::run_to(s.as_mut(), 1.5);
    let body = &s.bodies()[0];
    let bottom = body.state.position[1] - 0.02;
    let speed = DVec3::from_array(body.state.velocity).length();
    eprintln!(
        "ρ_b = 1200: bottom at {bottom:.6} m, {speed:.2e} m/s, tilt {:.3}°",
        tilt(body.state.orientation)
    );
    assert!(
        bottom.abs() < 0.01 * params.spacing() as f64,
        "bottom at {bottom}"
    );
    assert!(speed < 1e-3, "{speed} m/s");
    assert!(tilt(body.state.orientation) < 1.0);
}

/// A cube of 500 kg/m³ is unstable upright (its metacentric height is −H/12 at half the
/// water's density): released tilted 3° in the pool (a mesh cube, so that it can start turned)
/// it tips onto an edge within 3 s, its diagonal upright (tilt 45° within 5°), its centre on the
/// water line within a tenth of a spacing. Measured: it swings back to 0.3°, then creeps to
/// 1.6° at 3 s (2.4° at 10 s), and does not tip (`docs/known-problems.md`).
#[test]
#[ignore = "known problem: a half-density cube rights itself on the lattice start instead of tipping (docs/known-problems.md)"]
fn a_cube_of_half_the_density_tips_onto_an_edge() {
    let text = pool(500.0, 3.0)
        .replace("max = [0.3, 0.1, 0.3]", "max = [0.3, 0.12, 0.3]")
        .replace(
            "min = [0.09, 0.08, 0.09]\nmax = [0.21, 0.12, 0.21]",
            "mesh = \"builtin:cube.stl\"\nscale = 0.08\nrotate = [0.0, 0.0, 3.0]\ntranslate = [0.11, 0.08, 0.11]",
        );
    let (mut s, params) = common::solver(&scene(&text), false).unwrap();
    common::run_to(s.as_mut(), 3.0);
    let body = &s.bodies()[0];
    // The start is turned 3° about z already; the orientation is from there.
    let turned = DQuat::from_rotation_z(3f64.to_radians());
    let [w, x, y, z] = body.state.orientation;
    let now = DQuat::from_xyzw(x, y, z, w) * turned;
    let tilt = tilt([now.w, now.x, now.y, now.z]);
    // The pool stands 0.12 m deep; its gauges read that within a few 10⁻⁴ m.
    let level = 0.12;
    let centre = body.state.position[1];
    eprintln!("cube of 500 kg/m³ after 3 s: tilt {tilt:.1}°, centre {centre:.4} m");
    assert!((tilt - 45.0).abs() < 5.0, "tilt {tilt}°");
    assert!(
        (centre - level).abs() < 0.1 * params.spacing() as f64,
        "centre {centre}"
    );
}

/// A run split while the box bobs and resumed ends with the bytes of a run made in one go:
/// the checkpoint carries the body.
#[test]
fn a_floating_body_resumes_exactly() {
    let text = pool(250.0, 0.4).replace("formats = []", "formats = [\"ply\"]");
    let case = Case::new("bodies-resume", &text);
    let (whole, _) = case.run("whole", &[]);
    let (part, _) = case.run("part", &["--end-time", "0.2"]);
    let (ok, stderr) = outcome(resume_command(
        &part,
        "cpu",
        &["--quiet", "--end-time", "0.4"],
    ));
    assert!(ok, "{stderr}");
    let read = |dir: &std::path::Path, f: &str| std::fs::read(dir.join(f)).unwrap();
    assert!(read(&whole, "frames/frame_00008.ply") == read(&part, "frames/frame_00008.ply"));
    let csv = read(&whole, "bodies.csv");
    assert!(csv == read(&part, "bodies.csv"), "bodies.csv differs");
    assert_eq!(String::from_utf8(csv).unwrap().lines().count(), 1 + 9);
    // On the GPU path too, and two GPU runs are byte-identical.
    if common::gpu().is_none() {
        return;
    }
    let (g1, _) = case.run_on("gpu", "gpu-whole", &[]);
    let (g2, _) = case.run_on("gpu", "gpu-again", &[]);
    let (gp, _) = case.run_on("gpu", "gpu-part", &["--end-time", "0.2"]);
    let (ok, stderr) = outcome(resume_command(
        &gp,
        "gpu",
        &["--quiet", "--end-time", "0.4"],
    ));
    assert!(ok, "{stderr}");
    for other in [&g2, &gp] {
        assert!(read(&g1, "frames/frame_00008.ply") == read(other, "frames/frame_00008.ply"));
        assert!(
            read(&g1, "bodies.csv") == read(other, "bodies.csv"),
            "GPU bodies.csv differs"
        );
    }
}

/// The GPU path floats the same bodies: side by side with the CPU for 0.5 s of the pool at a
/// fixed Δt of 2 ms, the box's (and a mesh sphere's) centre and the fluid within 10⁻³ d of the
/// CPU's, and on neither path a particle inside the body after any step. (The device adds up the pull per particle in f32 and the host sums those in f64, not
/// the CPU's order, so the adaptive steps of the two would part in the last bit of Δt.)
#[test]
fn cpu_and_gpu_float_the_same_bodies() {
    let boxed = pool(500.0, 0.5);
    let ball = boxed.replace(
        "name = \"crate\"\nmin = [0.09, 0.08, 0.09]\nmax = [0.21, 0.12, 0.21]",
        "name = \"ball\"\nmesh = \"builtin:sphere.obj\"\nscale = 0.04\ntranslate = [0.15, 0.1, 0.15]",
    );
    assert_ne!(ball, boxed);
    for text in [boxed, ball] {
        let mut sc = scene(&text);
        sc.time.dt = Some(0.002);
        let (sampled, params) = common::sampled_params(&sc);
        let Some((mut cpu, mut gpu)) = common::both_on(&sc, &sampled, params) else {
            return;
        };
        let d = params.spacing() as f64;
        let (mut body_apart, mut fluid_apart, mut steps) = (0.0f64, 0.0f32, 0);
        let mut inside = 0.0f64;
        while cpu.time() < 0.5 - 1e-9 {
            cpu.step(0.5 - cpu.time()).unwrap();
            gpu.step(0.5 - gpu.time()).unwrap();
            steps += 1;
            let (bc, bg) = (&cpu.bodies()[0].state, &gpu.bodies()[0].state);
            let gap = DVec3::from_array(bc.position) - DVec3::from_array(bg.position);
            body_apart = body_apart.max(gap.length() / d);
            let (c, g) = (cpu.snapshot().unwrap(), gpu.snapshot().unwrap());
            fluid_apart = fluid_apart.max(common::max_difference(&c.positions, &g.positions));
            for (body, snap) in [(&cpu.bodies()[0], &c), (&gpu.bodies()[0], &g)] {
                inside = inside.max(deepest_inside(body, &snap.positions) / d);
            }
        }
        let fluid_apart = fluid_apart as f64 / d;
        eprintln!(
            "{}: CPU and GPU side by side for {steps} steps: the body at most {body_apart:.2e} d apart, the fluid {fluid_apart:.2e} d; deepest inside the body {inside:.4} d",
            cpu.bodies()[0].name
        );
        assert!(
            body_apart <= 1e-3 && fluid_apart <= 1e-3,
            "{body_apart} d, {fluid_apart} d apart"
        );
        assert!(inside < 0.01, "a particle {inside} d inside the body");
    }
}

#[test]
fn a_mesh_box_body_floats_as_the_box_body() {
    let boxed = pool(500.0, 0.5);
    let meshed = boxed.replace(
        "min = [0.09, 0.08, 0.09]\nmax = [0.21, 0.12, 0.21]",
        "mesh = \"builtin:cube.stl\"\nscale = [0.12, 0.04, 0.12]\ntranslate = [0.09, 0.08, 0.09]",
    );
    assert_ne!(boxed, meshed);
    let run = |text: &str| {
        let (mut s, params) = common::solver(&scene(text), false).unwrap();
        let b0 = s.bodies()[0].clone();
        common::run_to(s.as_mut(), 0.5);
        (b0, s.bodies()[0].clone(), params.spacing() as f64)
    };
    let ((b0, b, d), (m0, m, _)) = (run(&boxed), run(&meshed));
    assert!(
        (m0.mass / b0.mass - 1.0).abs() < 1e-12,
        "{} against {}",
        m0.mass,
        b0.mass
    );
    let inertia = (m0.inertia - b0.inertia).to_cols_array();
    assert!(
        inertia
            .iter()
            .all(|x| x.abs() < 1e-12 * b0.inertia.x_axis.x),
        "{:?} against {:?}",
        m0.inertia,
        b0.inertia
    );
    let apart =
        (DVec3::from_array(m.state.position) - DVec3::from_array(b.state.position)).length();
    eprintln!("mesh box and box body 0.5 s on: {:.2e} d apart", apart / d);
    assert!(apart < 0.01 * d, "{} d apart", apart / d);
}

/// How deep the deepest of `positions` lies inside `body` where it is now (m): the box's
/// nearest face in its frame, or for the sphere (r = 4 cm) 0.99 r less the distance from its
/// centre (its mesh lies within 0.2 % of r inside the sphere).
fn deepest_inside(body: &wgsph::bodies::RigidBody, positions: &[glam::Vec3]) -> f64 {
    let pose = body.pose();
    let half = match &body.mesh {
        Some(_) => None,
        None => Some(DVec3::new(0.06, 0.02, 0.06)),
    };
    positions
        .iter()
        .map(|x| {
            let y = pose.to_body(*x).as_dvec3() - body.origin;
            match half {
                Some(h) => (0..3)
                    .map(|a| h[a] - y[a].abs())
                    .fold(f64::INFINITY, f64::min),
                None => 0.99 * 0.04 - y.length(),
            }
        })
        .fold(0.0, f64::max)
}

/// A mesh body: a sphere (the built-in icosphere, r = 4 cm, 8 spacings across) of half the
/// water's density floats with its centre on the water line, Archimedes' draft for a sphere,
/// within 5 % of r (a fifth of a spacing) and still; its posed mesh is written per frame
/// (`bodies/ball_NNNNN.obj`), and meshio reads the last one as the body: its volume, its
/// centroid where `bodies.csv` puts the centre of mass.
#[test]
fn a_sphere_of_half_the_density_floats_centred_on_the_water_line() {
    let text = pool(500.0, 1.5).replace(
        "name = \"crate\"\nmin = [0.09, 0.08, 0.09]\nmax = [0.21, 0.12, 0.21]",
        "name = \"ball\"\nmesh = \"builtin:sphere.obj\"\nscale = 0.04\ntranslate = [0.15, 0.1, 0.15]",
    );
    let case = Case::new("bodies-sphere", &text);
    let (out, _) = case.run("out", &[]);
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    let rows = |f: &str| -> Vec<Vec<f64>> {
        read(f)
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect()
    };
    let level: Vec<f64> = rows("probes.csv")
        .iter()
        .filter(|r| r[0] >= 1.0)
        .map(|r| 0.5 * (r[1] + r[2]))
        .collect();
    let level = level.iter().sum::<f64>() / level.len() as f64;
    let body = rows("bodies.csv");
    let late: Vec<&Vec<f64>> = body.iter().filter(|r| r[0] >= 1.0).collect();
    let centre = late.iter().map(|r| r[2]).sum::<f64>() / late.len() as f64;
    let last = body.last().unwrap();
    let speed = DVec3::new(last[8], last[9], last[10]).length();
    let r = 0.04;
    eprintln!(
        "sphere of 500 kg/m³: centre {:.5} m against the water line {level:.5} m ({:+.1} % of r), {speed:.4} m/s",
        centre,
        100.0 * (centre - level) / r
    );
    assert!(
        (centre - level).abs() < 0.05 * r,
        "centre {centre} against {level}"
    );
    assert!(speed < 5e-3, "{speed} m/s");
    let frames = std::fs::read_dir(out.join("bodies")).unwrap().count();
    assert_eq!(frames, body.len(), "one posed mesh per frame");
    if !common::have_readers() {
        return;
    }
    let obj = out.join(format!("bodies/ball_{:05}.obj", body.len() - 1));
    let volume = wgsph::bodies::mass_properties(
        &wgsph::geometry::TriMesh::builtin(
            "sphere.obj",
            &wgsph::geometry::Placement {
                translate: [0.0; 3],
                rotate: [0.0; 3],
                scale: [r; 3],
            },
        )
        .unwrap(),
    )
    .0;
    let mut args = vec![obj.display().to_string(), format!("{volume:e}")];
    args.extend(last[1..4].iter().map(|v| format!("{v:e}")));
    let (ok, text) = common::reader("check_body_obj.py", &args);
    assert!(ok, "meshio does not read the body:\n{text}");
}

#[test]
fn bad_bodies_are_refused_by_name() {
    let base = pool(500.0, 0.1);
    for (from, to, says) in [
        ("density = 500.0", "density = 0.0", "density = 0"),
        ("density = 500.0", "density = -3.0", "positive"),
        (
            "max = [0.21, 0.12, 0.21]",
            "max = [0.21, 0.12, 0.35]",
            "leaves the domain",
        ),
        (
            "max = [0.21, 0.12, 0.21]",
            "max = [0.08, 0.12, 0.21]",
            "must be below",
        ),
        (
            "max = [0.21, 0.12, 0.21]",
            "max = [0.21, 0.085, 0.21]",
            "thin",
        ),
        ("density = 500.0", "density = 500.0\nspeed = 2.0", "speed"),
        (
            "density = 500.0",
            "density = 500.0\nmesh = \"builtin:sphere.obj\"\nscale = 0.04",
            "has both a mesh",
        ),
        (
            "min = [0.09, 0.08, 0.09]\nmax = [0.21, 0.12, 0.21]",
            "mesh = \"builtin:sphere.obj\"\nscale = 0.04\ntranslate = [0.28, 0.1, 0.15]",
            "leaves the domain",
        ),
        (
            "min = [0.09, 0.08, 0.09]\nmax = [0.21, 0.12, 0.21]",
            "mesh = \"builtin:teapot.obj\"",
            "no built-in mesh",
        ),
    ] {
        let text = base.replace(from, to);
        assert_ne!(text, base, "{from} not in the scene");
        let err = match wgsph::Scene::from_toml(&text, "bad").and_then(|s| s.validate("bad")) {
            Ok(_) => panic!("accepted: {to}"),
            Err(e) => e.to_string(),
        };
        assert!(err.contains(says), "{to}: {err}");
        if says != "speed" {
            assert!(err.contains("body[0] (crate)"), "{err}");
        }
    }
}

/// A raft of half the water's density (10 × 3 × 6 cm) floating in a tank 0.3 m long that turns
/// 6° about its floor's middle over 1 s and is held there: the raft rides the water, not the
/// tank. Over [2.5, 3] s it stays level in the world to 2° (the tank stands at 6°) and the
/// fluid carries its weight to 2 %; after every step none of its corners is outside the tank
/// in the tank's frame. At the default settings (inviscid), on both paths.
#[test]
fn a_raft_in_a_turned_tank_floats_level_in_the_world() {
    let text = r#"
name = "turned-raft"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.2, 0.1]
[domain.motion]
rotate = { axis = [0.0, 0.0, 1.0], center = [0.15, 0.0, 0.05], amplitude = 6.0, period = 4.0 }
cycles = 0.25
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.08, 0.1]
[[body]]
name = "raft"
min = [0.1, 0.07, 0.02]
max = [0.2, 0.1, 0.08]
density = 500.0
[physics]
particle_radius = 0.005
"#;
    let sc = scene(text);
    let motion = sc.domain.motion.clone().unwrap();
    for on_gpu in [false, true] {
        let Some((mut s, params)) = common::solver(&sc, on_gpu) else {
            continue;
        };
        let d = params.spacing() as f64;
        let (lo, hi) = (
            DVec3::from_array(sc.domain.min),
            DVec3::from_array(sc.domain.max),
        );
        let half = DVec3::new(0.05, 0.015, 0.03);
        let (mut outside, mut worst_tilt, mut load) = (0.0f64, 0.0f64, (0.0f64, 0.0f64));
        while s.time() < 3.0 - 1e-9 {
            s.step(3.0 - s.time()).unwrap();
            let b = &s.bodies()[0];
            let [w, x, y, z] = b.state.orientation;
            let (q, c) = (
                DQuat::from_xyzw(x, y, z, w),
                DVec3::from_array(b.state.position),
            );
            let tank = motion.pose(s.time());
            for k in 0..8 {
                let sign = |a: usize| if k >> a & 1 == 0 { -1.0 } else { 1.0 };
                let corner = c + q * (half * DVec3::new(sign(0), sign(1), sign(2)));
                let xl = tank.to_body(corner.as_vec3()).as_dvec3();
                outside = outside.max((lo - xl).max(xl - hi).max_element());
            }
            if s.time() >= 2.5 {
                worst_tilt = worst_tilt.max(tilt(b.state.orientation));
                load = (load.0 + b.state.force[1] / (b.mass * 9.81), load.1 + 1.0);
            }
        }
        let load = load.0 / load.1;
        eprintln!(
            "{} path, a raft in a tank turned 6°: tilt at most {worst_tilt:.2}° in the world, \
             the fluid carries {load:.4} of its weight, corners at most {:.4} d outside the tank",
            s.backend(),
            outside / d
        );
        assert!(worst_tilt < 2.0, "tilted {worst_tilt}°");
        assert!(
            (load - 1.0).abs() < 0.02,
            "the fluid carries {load} of the weight"
        );
        assert!(outside < 0.01 * d, "a corner {outside} m outside the tank");
    }
}
