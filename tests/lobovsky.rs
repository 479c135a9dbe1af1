//! Lobovsky et al. 2014 (H = 0.3 m) in the full tank, through the `lobovsky` preset's probes,
//! against the experiment (tests/data/lobovsky2014_H300_*.csv, provenance in their headers):
//! the water levels at the gauges H1–H4 and the pressure at the end wall's 3 mm sensor, in
//! T = t √(g/H).

mod common;
use common::{run_ok, temp_dir};

const H: f64 = 0.3;
const G: f64 = 9.81;

fn read_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
        .collect();
    (header, rows)
}

fn interp(ts: &[f64], ys: &[f64], t: f64) -> f64 {
    let k = ts.partition_point(|&x| x < t).clamp(1, ts.len() - 1);
    let (a, b) = (ts[k - 1], ts[k]);
    ys[k - 1] + (ys[k] - ys[k - 1]) * (t - a) / (b - a)
}

/// Water levels at H1–H3 within 0.05 H of the experiment's (mean absolute difference over
/// T ≤ 7; the mean of the experiment's two runs where it has two), H4 reported; the first
/// impact at the 3 mm sensor (p first above 0.2 ρ0 g H) within 5 % in T. Run at r = 10 mm,
/// the coarsest of 10 / 7.5 / 5 mm that agrees with the finer two (README). The pressure's
/// mean after the impact is printed: it is not yet within the 20 % (Known problems).
#[test]
fn lobovsky_water_levels_and_impact_time() {
    let out = temp_dir("lobovsky").join("out");
    run_ok(&[
        "run",
        "lobovsky",
        "--backend",
        "cpu",
        "--particle-radius",
        "0.01",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (sh, sim) = read_csv(&std::fs::read_to_string(out.join("probes.csv")).unwrap());
    let scale = (G / H).sqrt();
    let t: Vec<f64> = sim.iter().map(|r| r[0] * scale).collect();
    let col = |name: &str| sh.iter().position(|h| h == name).unwrap();
    let (eh, exp) = read_csv(include_str!("data/lobovsky2014_H300_water_levels.csv"));
    let mut levels = Vec::new();
    for gauge in ["H1", "H2", "H3", "H4"] {
        let cols: Vec<usize> = (0..eh.len())
            .filter(|&c| eh[c].starts_with(&format!("{gauge}_")))
            .collect();
        let h: Vec<f64> = sim.iter().map(|r| r[col(gauge)] / H).collect();
        let diffs: Vec<f64> = exp
            .iter()
            .filter(|r| r[0] <= 7.0)
            .map(|r| {
                let e = cols.iter().map(|&c| r[c]).sum::<f64>() / cols.len() as f64;
                (interp(&t, &h, r[0]) - e).abs()
            })
            .collect();
        let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
        eprintln!(
            "{gauge}: mean |Δh| = {mean:.4} H over {} samples",
            diffs.len()
        );
        levels.push(mean);
    }
    for (k, m) in levels.iter().take(3).enumerate() {
        assert!(*m < 0.05, "H{}: mean |Δh| = {m} H", k + 1);
    }

    let (_, pe) = read_csv(include_str!(
        "data/lobovsky2014_H300_pressure_peak_event5.csv"
    ));
    let rho_g_h = 1000.0 * G * H;
    let p: Vec<f64> = sim.iter().map(|r| r[col("P1")] / rho_g_h).collect();
    let arrival =
        |ts: &[f64], ps: &[f64]| ts.iter().zip(ps).find(|(_, &v)| v > 0.2).map(|(&t, _)| t);
    let te: Vec<f64> = pe.iter().map(|r| r[0]).collect();
    let p1: Vec<f64> = pe.iter().map(|r| r[1]).collect();
    let (ae, asim) = (
        arrival(&te, &p1).unwrap(),
        arrival(&t, &p).expect("an impact"),
    );
    // The experiment's peak, and the mean over T ∈ [peak + 0.5, peak + 2.5].
    let peak = te[(0..p1.len())
        .max_by(|&a, &b| p1[a].total_cmp(&p1[b]))
        .unwrap()];
    let mean = |ts: &[f64], ps: &[f64]| {
        let v: Vec<f64> = ts
            .iter()
            .zip(ps)
            .filter(|(&x, _)| x >= peak + 0.5 && x <= peak + 2.5)
            .map(|(_, &v)| v)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (me, ms) = (mean(&te, &p1), mean(&t, &p));
    eprintln!(
        "P1 (3 mm): first impact T = {asim:.3} against {ae:.3} ({:+.1} %); mean over T ∈ [{:.2}, {:.2}]: {ms:.3} against {me:.3} ρ0 g H ({:+.0} %)",
        100.0 * (asim / ae - 1.0),
        peak + 0.5,
        peak + 2.5,
        100.0 * (ms / me - 1.0)
    );
    assert!(
        (asim / ae - 1.0).abs() < 0.05,
        "impact at T = {asim}, experiment {ae}"
    );
}
