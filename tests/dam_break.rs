//! Koshizuka & Oka's column collapse (L wide, 2L high, tank 4L): the surge front against the
//! experiment and against their MPS computation (tests/data/, provenance in the headers).

mod common;

use wgsph::Solver;

fn read_csv(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('T'))
        .map(|l| {
            let mut it = l.split(',').map(|x| x.trim().parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect()
}

fn interp(curve: &[(f64, f64)], t: f64) -> f64 {
    let k = curve.partition_point(|p| p.0 < t).clamp(1, curve.len() - 1);
    let (a, b) = (curve[k - 1], curve[k]);
    a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
}

fn slope(curve: &[(f64, f64)], lo: f64, hi: f64) -> f64 {
    let pts: Vec<_> = curve.iter().filter(|p| p.0 >= lo && p.0 <= hi).collect();
    let n = pts.len() as f64;
    let (mt, mz) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    pts.iter().map(|p| (p.0 - mt) * (p.1 - mz)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>()
}

#[test]
fn surge_front_follows_koshizuka_and_oka() {
    let l = 0.15f64;
    let scene = common::scene(&common::tank(
        [0.6, 0.4, 0.03],
        [[0.0, 0.0, 0.0], [0.15, 0.3, 0.03]],
        "",
    ));
    let (mut solver, params) = common::cpu_solver(&scene);
    let r = params.particle_radius as f64;
    let g = params.gravity().length() as f64;
    let scale = (2.0 * g / l).sqrt();
    // The front: the leading particle's edge, in Z = x / L against T = t sqrt(2g/L).
    let front = |s: &wgsph::Snapshot| {
        (s.positions.iter().map(|x| x.x).fold(0.0f32, f32::max) as f64 + r) / l
    };
    let mut sim = vec![(0.0, front(&solver.snapshot().unwrap()))];
    let frame = 1.0 / 400.0;
    while solver.time() < 3.2 / scale {
        let target = (sim.len() as f64) * frame;
        solver.step(target - solver.time()).unwrap();
        if solver.time() >= target - 1e-9 {
            let z = front(&solver.snapshot().unwrap());
            sim.push((solver.time() * scale, z));
        }
    }
    // Ritter's bound for an inviscid front, Z ≤ 1 + 2T, plus one spacing of front definition.
    for &(t, z) in &sim {
        assert!(
            z <= 1.0 + 2.0 * t + 2.0 * r / l,
            "T = {t}: Z = {z} beats Ritter's bound"
        );
    }
    let experiment = read_csv(include_str!("data/koshizuka_oka_1996_experiment_pysph.csv"));
    let mps = read_csv(include_str!("data/koshizuka_oka_1996_MPS_pysph.csv"));
    // Best time shift in [0, 0.5] (the experiment lifts a gate, the simulation starts at once).
    let (mut best_shift, mut best_rms) = (0.0, f64::INFINITY);
    for k in 0..=50 {
        let shift = k as f64 * 0.01;
        let pts: Vec<_> = experiment
            .iter()
            .filter(|p| p.0 - shift >= 0.0 && p.1 < 3.8)
            .collect();
        let rms = (pts
            .iter()
            .map(|p| (interp(&sim, p.0 - shift) - p.1).powi(2))
            .sum::<f64>()
            / pts.len() as f64)
            .sqrt();
        if rms < best_rms {
            (best_shift, best_rms) = (shift, rms);
        }
    }
    let speed_sim = slope(&sim, 1.5, 3.0);
    let speed_mps = slope(&mps, 1.5, 3.0);
    let speed_exp = slope(&experiment, 1.5, 3.1);
    println!(
        "best shift {best_shift:.2}, rms {best_rms:.3} (d/L = {:.3}); dZ/dT on [1.5, 3]: wgsph {speed_sim:.3}, MPS {speed_mps:.3}, experiment {speed_exp:.3}",
        2.0 * r / l
    );
    // After the shift the front stays within about two spacings of the measured one
    // (the front is defined to one spacing, and the experiment's own scatter is ~0.1 in Z).
    assert!(
        best_rms <= 2.0 * (2.0 * r / l) + 0.02,
        "front rms {best_rms}"
    );
    // Our inviscid front runs like MPS's, which models the same idealised flow; the measured
    // front is slower (wall friction, the gate), see README.
    assert!(
        (speed_sim / speed_mps - 1.0).abs() < 0.05,
        "front speed {speed_sim} vs MPS {speed_mps}"
    );
}
