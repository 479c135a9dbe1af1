//! The BCC crystal (`physics.lattice = "bcc"`, support 2.4 d): a full box and its walls start
//! at ρ0 everywhere, the resting pressure is hydrostatic, a viscous column stays at rest, a
//! domain it would stretch too far is refused, an open face and a nozzle work, and the GPU path
//! runs it as the CPU path does (`docs/wall-pressure.md#the-bcc-crystal`).

mod common;

use std::collections::HashSet;

use common::{both_on, gpu_on, sampled_params, scene};
use wgsph::lattice::{Crystal, Lattice};
use wgsph::Solver;

fn bcc(text: &str) -> wgsph::Scene {
    let mut s = scene(text);
    s.physics.lattice = Lattice::Bcc;
    s
}

/// The unstretched layer step at r = 5 mm (6.3 mm).
fn step() -> f64 {
    Crystal::unstretched_step(0.01)
}

#[test]
fn a_full_box_on_the_bcc_crystal_starts_at_rest_density_everywhere() {
    // 0.08 × 0.06 × 0.05 m: 13 × 10 × 8 layers (12.7, 9.5 and 7.9 unstretched).
    let sc = bcc(&common::tank(
        [0.08, 0.06, 0.05],
        [[0.0, 0.0, 0.0], [0.08, 0.06, 0.05]],
        "",
    ));
    let (sampled, params) = sampled_params(&sc);
    assert_eq!(sampled.fluid_positions.len(), 13 * 10 * 8 / 4);
    assert_eq!(params.support_radius, 4.8 * params.particle_radius);
    // Every wall sample once, none inside the domain, none on a wall plane.
    let key = |p: &glam::Vec3| [p.x, p.y, p.z].map(|c| (c as f64 * 1e6).round() as i64);
    let unique: HashSet<_> = sampled.boundary_positions.iter().map(key).collect();
    assert_eq!(unique.len(), sampled.boundary_positions.len());
    let dom = &sc.domain;
    for p in &sampled.boundary_positions {
        let c = [p.x as f64, p.y as f64, p.z as f64];
        assert!(
            (0..3).any(|a| c[a] < dom.min[a] || c[a] > dom.max[a]),
            "a wall sample inside the domain or on its planes at {p:?}"
        );
    }
    let solver = common::cpu_on(&sc, &sampled, params);
    let snap = solver.snapshot().unwrap();
    let worst = snap
        .densities
        .iter()
        .map(|r| (r / params.rest_density - 1.0).abs())
        .fold(0.0f32, f32::max);
    // The walls continue the crystal: at a face, an edge or a corner every particle sees an
    // interior neighbourhood; left over is f32 rounding of ~60 terms.
    assert!(worst < 1e-5, "ρ/ρ0 − 1 up to {worst}");
}

/// A tank's water at rest starts with ρ0 g times its depth below a surface half a layer above
/// the top layer, every particle, on both sublattices.
#[test]
fn the_resting_pressure_on_the_bcc_crystal_is_hydrostatic_below_the_top_layer() {
    let sc = bcc(&common::tank(
        [0.08, 0.1, 0.05],
        [[0.0, 0.0, 0.0], [0.08, 0.06, 0.05]],
        "",
    ));
    let (sampled, _) = sampled_params(&sc);
    let c = sc.crystal().unwrap();
    let top = sampled
        .fluid_positions
        .iter()
        .map(|p| p.y as f64)
        .fold(f64::MIN, f64::max);
    let surface = top + 0.5 * c.step[1];
    for (p, &q) in sampled.fluid_positions.iter().zip(&sampled.fluid_pressures) {
        let expected = 1000.0 * 9.81 * (surface - p.y as f64);
        assert!(
            (q as f64 - expected).abs() < 1e-3 * expected,
            "at {p:?}: {q} Pa against {expected}"
        );
    }
}

/// A column 6 layers (3.8 cm) across and 30 cm deep at ν = 0.01 m²/s, every setting at its
/// default but the lattice, run 2 s: the fastest particle below 1 cm/s and every layer's mean
/// pressure within 1 % (of ρ0 g H) of ρ0 g (H − y), H the level its particles give.
#[test]
fn a_viscous_column_on_the_bcc_crystal_stays_at_rest() {
    let w = 6.0 * step();
    let sc = bcc(&format!(
        r#"
name = "column"
[domain]
min = [0.0, 0.0, 0.0]
max = [{w}, 0.35, {w}]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [{w}, 0.3, {w}]
[physics]
particle_radius = 0.005
viscosity = 0.01
[time]
end = 2.0
"#
    ));
    let (mut s, params) = common::cpu_solver(&sc);
    let stats = common::run_to(&mut s, 2.0);
    let snap = s.snapshot().unwrap();
    let n = snap.positions.len() as f64;
    let height = n * sc.crystal().unwrap().site_volume() / (w * w);
    let rho_g = 1000.0 * 9.81;
    let margin = params.support_radius as f64;
    let mut worst = 0.0f64;
    for band in 0..30 {
        let (lo, hi) = (band as f64 * 0.01, (band + 1) as f64 * 0.01);
        let ids: Vec<usize> = (0..snap.positions.len())
            .filter(|&i| (lo..hi).contains(&(snap.positions[i].y as f64)))
            .collect();
        if ids.is_empty() {
            continue;
        }
        let mean =
            |f: &dyn Fn(usize) -> f64| ids.iter().map(|&i| f(i)).sum::<f64>() / ids.len() as f64;
        let y = mean(&|i| snap.positions[i].y as f64);
        if y < margin || y > height - margin {
            continue;
        }
        let p = mean(&|i| snap.pressures[i] as f64);
        worst = worst.max((p - rho_g * (height - y)).abs() / (rho_g * height));
    }
    let vmax = stats.last().unwrap().max_speed;
    eprintln!(
        "BCC column, ν = 0.01, 2 s: max speed {:.2} mm/s, layers within {:.2} % of hydrostatic",
        1e3 * vmax,
        100.0 * worst
    );
    assert!(vmax < 0.01, "max speed {vmax} m/s");
    assert!(
        worst < 0.01,
        "a layer {:.2} % off hydrostatic",
        100.0 * worst
    );
}

#[test]
fn the_bcc_crystal_refuses_a_domain_it_would_stretch_too_far() {
    let base = common::tank([0.2, 0.2, 0.2], [[0.0, 0.0, 0.0], [0.1, 0.1, 0.2]], "");
    // 4 cm holds 6.35 layers: 6 of them stretched by 5.8 %.
    let narrow = bcc(&common::tank(
        [0.04, 0.2, 0.2],
        [[0.0, 0.0, 0.0], [0.04, 0.1, 0.2]],
        "",
    ));
    let err = narrow.validate("narrow").unwrap_err().to_string();
    assert!(err.contains("x extent") && err.contains("+5.8 %"), "{err}");
    assert!(bcc(&base).validate("base").is_ok());
}

/// A small dam break on the crystal: 80 steps of a fixed 2 ms agree on both paths by their
/// statistics, and two GPU runs are bit-identical.
#[test]
fn a_bcc_dam_break_runs_alike_on_both_paths() {
    let sc = bcc(&common::tank(
        [0.6, 0.3, 0.0441],
        [[0.0, 0.0, 0.0], [0.15, 0.2, 0.0441]],
        "[time]\nend = 1.0\ndt = 0.002\n",
    ));
    sc.validate("dam").unwrap();
    let (sampled, params) = sampled_params(&sc);
    let Some((mut cpu, mut gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    let mut second = gpu_on(
        &sc,
        &sampled,
        params,
        wgsph::gpu::shaders::KernelOptions::default(),
    )
    .unwrap();
    let (mut it_c, mut it_g) = (0u64, 0u64);
    for _ in 0..80 {
        let a = cpu.step(1.0).unwrap();
        let b = gpu.step(1.0).unwrap();
        assert_eq!(b, second.step(1.0).unwrap(), "two GPU runs differ");
        it_c += a.iterations as u64;
        it_g += b.iterations as u64;
    }
    let front = |s: &dyn Solver| {
        let snap = s.snapshot().unwrap();
        snap.positions.iter().map(|x| x.x).fold(f32::MIN, f32::max)
    };
    let (fc, fg) = (front(&cpu), front(&gpu));
    eprintln!(
        "BCC dam break, 80 steps: iterations {} / {}, front {fc:.4} / {fg:.4} m (cpu / gpu)",
        it_c, it_g
    );
    assert!(
        fc > 0.15 + 5.0 * params.spacing(),
        "the surge has not started: {fc}"
    );
    assert!((fc - fg).abs() <= params.spacing(), "front {fc} vs {fg}");
    assert!(it_c.abs_diff(it_g) <= 80, "iterations {it_c} vs {it_g}");
    let bytes = |s: &wgsph::Snapshot| wgsph::export::ply::encode(s);
    assert!(
        bytes(&gpu.snapshot().unwrap()) == bytes(&second.snapshot().unwrap()),
        "two GPU runs' frames differ"
    );
    // The lists are sized for 2.4 d: the crystal's 58 neighbours do not overflow them into
    // the cell walk (which made a step 17× slower on lavapipe).
    assert_eq!(gpu.list_capacity(), [83, 56, 35]);
    assert_eq!(gpu.lists_overflowed(), 0, "lists overflowed");
}

/// A block collapsing towards an open face (+x) on the crystal leaves through it: the walls
/// have no samples behind the face, no particle is ever beyond it, what crosses is removed,
/// and the GPU path removes the same particles at the same steps.
#[test]
fn water_leaves_through_an_open_face_on_the_bcc_crystal() {
    let sc = bcc(&common::tank(
        [0.3, 0.15, 0.0441],
        [[0.0, 0.0, 0.0], [0.1, 0.12, 0.0441]],
        "[time]\nend = 1.0\ndt = 0.002\n",
    )
    .replace("[domain]", "[domain]\nopen = [\"+x\"]"));
    sc.validate("open").unwrap();
    let (sampled, params) = sampled_params(&sc);
    assert!(sampled.boundary_positions.iter().all(|p| p.x < 0.3));
    let Some((mut cpu, mut gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    let (mut removed_c, mut removed_g) = (0u32, 0u32);
    for _ in 0..250 {
        let a = cpu.step(1.0).unwrap();
        let b = gpu.step(1.0).unwrap();
        removed_c += a.removed;
        removed_g += b.removed;
        assert_eq!(a.escaped + b.escaped, 0, "escapes");
        for s in [cpu.snapshot().unwrap(), gpu.snapshot().unwrap()] {
            assert!(
                s.positions.iter().all(|p| p.x <= 0.3),
                "a particle beyond the open face"
            );
        }
    }
    let n = sampled.fluid_positions.len() as u32;
    eprintln!("BCC open face, 0.5 s: {removed_c} / {removed_g} of {n} removed (cpu / gpu)");
    assert!(removed_c > n / 10, "too little left: {removed_c} of {n}");
    assert_eq!(removed_c, removed_g);
    assert_eq!(
        cpu.snapshot().unwrap().positions.len(),
        (n - removed_c) as usize
    );
}

/// A nozzle on the crystal lays its layers 0.63 d apart, on alternating sublattices: a square
/// face three cube edges wide (3.75 cm) at 1 m/s for 0.3 s emits N V_site = u A t to the layer,
/// the fluid it lays starts uncompressed, and the GPU path lays and keeps the same particles.
#[test]
fn a_nozzle_on_the_bcc_crystal_lays_u_a_t() {
    // The domain's 0.2 m hold 32 layers of 6.25 mm: the face is three cube edges of those.
    let w = 6.0 * 0.2 / 32.0;
    let sc = bcc(&format!(
        r#"
name = "tap"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.3, 0.2]
[[emitter]]
center = [0.1, 0.25, 0.1]
normal = [0.0, -1.0, 0.0]
shape = "rect"
size = [{w}, {w}]
speed = 1.0
end = 0.3
[physics]
particle_radius = 0.005
[time]
end = 0.35
dt = 0.001
"#
    ));
    sc.validate("tap").unwrap();
    let (sampled, params) = sampled_params(&sc);
    let Some((mut cpu, mut gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    let (mut emitted, mut worst) = (0u64, 0.0f64);
    for _ in 0..350 {
        let a = cpu.step(1.0).unwrap();
        let b = gpu.step(1.0).unwrap();
        assert_eq!(a.emitted, b.emitted, "the paths lay different layers");
        emitted += a.emitted as u64;
        worst = worst.max(a.compression_max);
    }
    let volume = emitted as f64 * sc.crystal().unwrap().site_volume();
    let expected = 1.0 * w * w * 0.3;
    eprintln!(
        "BCC nozzle: {emitted} particles, N V_site = {volume:.4e} m³ against u A t = {expected:.4e} ({:+.2} %), largest compression {:.3} %",
        100.0 * (volume / expected - 1.0),
        100.0 * worst
    );
    // 0.3 s at 1 m/s is 48 layers of 6.25 mm, 9 sites each.
    assert_eq!(emitted, 48 * 9);
    assert!((volume / expected - 1.0).abs() < 1e-3);
    assert!(worst < 1e-3, "the laid fluid compressed by {worst}");
    assert_eq!(
        cpu.snapshot().unwrap().positions.len(),
        gpu.snapshot().unwrap().positions.len()
    );
}
