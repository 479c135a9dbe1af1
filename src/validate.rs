//! `wgsph validate lobovsky`: the `lobovsky` preset's probes against Lobovsky et al. 2014
//! (H = 0.3 m; `tests/data/lobovsky2014_H300_*.csv`, provenance in their headers), in
//! T = t √(g/H): the water levels at H1–H4 (mean absolute difference over T ≤ 7, bound 0.05 H
//! at H1–H3) and the pressure at the end wall's 3 and 15 mm sensors (the first impact, p first
//! above 0.2 ρ0 g H, bound 5 % in T; over T ∈ [peak + 0.5, peak + 2.5] after the experiment's
//! peak, the mean, bound 20 % at P1, and the noise, both from 5 ms samples). Writes
//! `validation.csv`, `validation.md` and `validation.png`.

use std::path::Path;

use crate::error::{Error, Result};

const H: f64 = 0.3;
const G: f64 = 9.81;
const WATER_LEVELS: &str = include_str!("../tests/data/lobovsky2014_H300_water_levels.csv");
const PRESSURES: &str = include_str!("../tests/data/lobovsky2014_H300_pressure_peak_event5.csv");

/// One compared quantity.
#[derive(Clone, Debug)]
pub struct Row {
    /// The gauge or sensor.
    pub probe: String,
    pub metric: String,
    pub simulation: f64,
    pub experiment: f64,
    /// The compared difference (absolute for levels, relative for pressure) and its bound.
    pub difference: f64,
    pub bound: Option<f64>,
}

impl Row {
    pub fn passes(&self) -> Option<bool> {
        self.bound.map(|b| self.difference.abs() <= b)
    }
}

/// A simulated and an experimental trace of one probe, in T and in units of H or ρ0 g H.
pub struct Trace {
    pub probe: String,
    pub simulation: Vec<(f64, f64)>,
    pub experiment: Vec<(f64, f64)>,
}

fn read_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .filter_map(|l| l.split(',').map(|v| v.trim().parse().ok()).collect())
        .collect();
    (header, rows)
}

fn interp(curve: &[(f64, f64)], t: f64) -> f64 {
    let k = curve.partition_point(|p| p.0 < t).clamp(1, curve.len() - 1);
    let (a, b) = (curve[k - 1], curve[k]);
    a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
}

/// The interval between the samples a sensor's window mean and noise are taken from (s): what
/// a logger sampling every 5 ms records.
pub const SAMPLE_INTERVAL: f64 = 0.005;

/// Samples either side of the centre in the moving mean that `window_noise` measures about:
/// 21 samples of 5 ms.
pub const NOISE_HALF_WIDTH: i64 = 10;

/// `trace` (T, value) sampled every `SAMPLE_INTERVAL` in T (the first point at or after each
/// sample time, as `output.probe_dt` records), over sample indices `k0..=k1`.
fn sampled(trace: &[(f64, f64)], k0: i64, k1: i64) -> Vec<(f64, f64)> {
    let dt = SAMPLE_INTERVAL * (G / H).sqrt();
    (k0..=k1)
        .filter_map(|k| {
            let t = k as f64 * dt;
            let at = trace.partition_point(|p| p.0 < t - 1e-12);
            trace.get(at).map(|p| (t, p.1))
        })
        .collect()
}

/// The sample indices of the window (T0, T1).
fn window_samples(window: (f64, f64)) -> (i64, i64) {
    let dt = SAMPLE_INTERVAL * (G / H).sqrt();
    (
        (window.0 / dt).ceil() as i64,
        (window.1 / dt).floor() as i64,
    )
}

/// The mean of `trace` over the window's 5 ms samples.
pub fn window_mean(trace: &[(f64, f64)], window: (f64, f64)) -> f64 {
    let (k0, k1) = window_samples(window);
    let v = sampled(trace, k0, k1);
    v.iter().map(|p| p.1).sum::<f64>() / v.len().max(1) as f64
}

/// The noise of `trace` over the window: the RMS of its 5 ms samples minus their centred moving
/// mean over 21 samples (105 ms), which keeps the slow signal and takes out the step-to-step
/// scatter.
pub fn window_noise(trace: &[(f64, f64)], window: (f64, f64)) -> f64 {
    let (k0, k1) = window_samples(window);
    let half = NOISE_HALF_WIDTH;
    let v = sampled(trace, k0 - half, k1 + half);
    if v.len() < (2 * half + 1) as usize {
        return f64::NAN;
    }
    let mut sum = 0.0;
    let mut count = 0;
    for c in half as usize..v.len() - half as usize {
        let around = &v[c - half as usize..=c + half as usize];
        let mean = around.iter().map(|p| p.1).sum::<f64>() / around.len() as f64;
        sum += (v[c].1 - mean).powi(2);
        count += 1;
    }
    (sum / count.max(1) as f64).sqrt()
}

/// Compares a `lobovsky` run's `probes.csv` text with the experiment.
pub fn compare(probes_csv: &str) -> Result<(Vec<Row>, Vec<Trace>)> {
    let (sh, sim) = read_csv(probes_csv);
    let col = |name: &str| {
        sh.iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::Output {
                path: "probes.csv".into(),
                message: format!("no column {name}: is this a run of the lobovsky preset?"),
            })
    };
    if sim.len() < 2 {
        return Err(Error::Output {
            path: "probes.csv".into(),
            message: "fewer than two rows: the run is too short to compare".into(),
        });
    }
    let scale = (G / H).sqrt();
    let trace = |c: usize, unit: f64| -> Vec<(f64, f64)> {
        sim.iter().map(|r| (r[0] * scale, r[c] / unit)).collect()
    };
    let (mut rows, mut traces) = (Vec::new(), Vec::new());
    let (eh, exp) = read_csv(WATER_LEVELS);
    for (k, gauge) in ["H1", "H2", "H3", "H4"].into_iter().enumerate() {
        let cols: Vec<usize> = (0..eh.len())
            .filter(|&c| eh[c].starts_with(&format!("{gauge}_")))
            .collect();
        let e: Vec<(f64, f64)> = exp
            .iter()
            .map(|r| {
                (
                    r[0],
                    cols.iter().map(|&c| r[c]).sum::<f64>() / cols.len() as f64,
                )
            })
            .collect();
        let s = trace(col(gauge)?, H);
        let t_end = s.last().map_or(0.0, |p| p.0).min(7.0);
        // (simulated, experimental) level at each experimental sample up to t_end.
        let pairs: Vec<(f64, f64)> = e
            .iter()
            .filter(|p| p.0 <= t_end)
            .map(|p| (interp(&s, p.0), p.1))
            .collect();
        let n = pairs.len().max(1) as f64;
        let mean = |f: &dyn Fn(&(f64, f64)) -> f64| pairs.iter().map(f).sum::<f64>() / n;
        rows.push(Row {
            probe: gauge.into(),
            metric: format!("mean h/H over T ≤ {t_end:.1} (difference: mean absolute Δh/H)"),
            simulation: mean(&|p| p.0),
            experiment: mean(&|p| p.1),
            difference: mean(&|p| (p.0 - p.1).abs()),
            bound: (k < 3).then_some(0.05),
        });
        traces.push(Trace {
            probe: gauge.into(),
            simulation: s,
            experiment: e,
        });
    }
    let (_, pe) = read_csv(PRESSURES);
    for (probe, c) in [("P1", 1), ("P2", 2)] {
        let e: Vec<(f64, f64)> = pe.iter().map(|r| (r[0], r[c])).collect();
        let s = trace(col(probe)?, 1000.0 * G * H);
        let arrival = |v: &[(f64, f64)]| v.iter().find(|p| p.1 > 0.2).map(|p| p.0);
        let (ae, asim) = (
            arrival(&e).unwrap_or(f64::NAN),
            arrival(&s).unwrap_or(f64::NAN),
        );
        rows.push(Row {
            probe: probe.into(),
            metric: "first impact T (p > 0.2 ρ0 g H; difference relative)".into(),
            simulation: asim,
            experiment: ae,
            difference: asim / ae - 1.0,
            bound: Some(0.05),
        });
        let peak = e
            .iter()
            .copied()
            .fold((0.0, f64::MIN), |a, p| if p.1 > a.1 { p } else { a })
            .0;
        let window = (peak + 0.5, peak + 2.5);
        let (me, ms) = (window_mean(&e, window), window_mean(&s, window));
        rows.push(Row {
            probe: probe.into(),
            metric: format!(
                "mean p/(ρ0 g H) over T ∈ [{:.2}, {:.2}] (difference relative)",
                window.0, window.1
            ),
            simulation: ms,
            experiment: me,
            difference: ms / me - 1.0,
            bound: (probe == "P1").then_some(0.2),
        });
        let (ne, ns) = (window_noise(&e, window), window_noise(&s, window));
        rows.push(Row {
            probe: probe.into(),
            metric: format!(
                "noise of p/(ρ0 g H) over T ∈ [{:.2}, {:.2}] (RMS about a 105 ms mean; absolute)",
                window.0, window.1
            ),
            simulation: ns,
            experiment: ne,
            difference: ns - ne,
            bound: None,
        });
        traces.push(Trace {
            probe: probe.into(),
            simulation: s,
            experiment: e,
        });
    }
    Ok((rows, traces))
}

/// Writes `validation.csv`, `validation.md` and `validation.png` into `dir`.
pub fn write(dir: &Path, rows: &[Row], traces: &[Trace], note: &str) -> Result<()> {
    let io = |p: &Path, e: std::io::Error| Error::Output {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    let verdict = |r: &Row| match r.passes() {
        Some(true) => "pass",
        Some(false) => "FAIL",
        None => "reported",
    };
    let mut csv = String::from("probe,metric,simulation,experiment,difference,bound,verdict\n");
    let mut md = format!(
        "# Lobovsky et al. 2014 (H = 0.3 m) against the `lobovsky` preset\n\n{note}\n\n| probe | metric | simulation | experiment | difference | bound | verdict |\n|---|---|---:|---:|---:|---:|---|\n"
    );
    for r in rows {
        let b = r.bound.map_or(String::new(), |b| format!("{b}"));
        csv.push_str(&format!(
            "{},\"{}\",{},{},{},{},{}\n",
            r.probe,
            r.metric,
            r.simulation,
            r.experiment,
            r.difference,
            b,
            verdict(r)
        ));
        md.push_str(&format!(
            "| {} | {} | {:.4} | {:.4} | {:+.4} | {} | {} |\n",
            r.probe,
            r.metric,
            r.simulation,
            r.experiment,
            r.difference,
            b,
            verdict(r)
        ));
    }
    let p = dir.join("validation.csv");
    std::fs::write(&p, csv).map_err(|e| io(&p, e))?;
    let p = dir.join("validation.md");
    std::fs::write(&p, md).map_err(|e| io(&p, e))?;
    plot(&dir.join("validation.png"), traces)
}

fn plot(path: &Path, traces: &[Trace]) -> Result<()> {
    use crate::export::chart::{draw_legend, split_legend, Mark};
    use plotters::prelude::*;
    let (w, h) = (1500u32, 900u32);
    crate::export::png::register_font();
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    let draw = |rgb: &mut [u8]| -> std::result::Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::with_buffer(rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((2, 3));
        let legend = [
            ("experiment".to_string(), Mark::Line(BLACK, 1)),
            ("wgsph".to_string(), Mark::Line(BLUE, 1)),
        ];
        for (panel, t) in panels.iter().zip(traces) {
            let (panel, strip) = split_legend(panel);
            draw_legend(&strip, &legend)?;
            let unit = if t.probe.starts_with('H') {
                "h/H"
            } else {
                "p/(ρ0 g H)"
            };
            let hi = t
                .simulation
                .iter()
                .chain(&t.experiment)
                .filter(|p| p.0 <= 7.0)
                .map(|p| p.1)
                .fold(0.1f64, f64::max)
                * 1.05;
            let mut chart = ChartBuilder::on(&panel)
                .caption(format!("{} ({unit})", t.probe), ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..7.0, 0.0..hi)?;
            chart.configure_mesh().x_desc("T = t √(g/H)").draw()?;
            chart.draw_series(LineSeries::new(t.experiment.iter().copied(), BLACK))?;
            chart.draw_series(LineSeries::new(
                t.simulation.iter().copied().filter(|p| p.0 <= 7.0),
                BLUE,
            ))?;
        }
        root.present()?;
        Ok(())
    };
    draw(&mut rgb).map_err(|e| Error::Output {
        path: path.to_path_buf(),
        message: format!("could not draw the validation: {e}"),
    })?;
    crate::export::png::write(path, &rgb, w, h)
}

#[cfg(test)]
mod tests {
    use super::{window_mean, window_noise, G, H, SAMPLE_INTERVAL};

    /// A slow signal has no noise and keeps its mean; scatter of ±a from sample to sample is
    /// noise of nearly a.
    #[test]
    fn noise_is_the_scatter_about_the_moving_mean() {
        let dt = SAMPLE_INTERVAL * (G / H).sqrt();
        // Every step 1 ms, as a run's probes.csv.
        let steps: Vec<f64> = (0..8000).map(|k| k as f64 * dt / 5.0).collect();
        let slow: Vec<(f64, f64)> = steps
            .iter()
            .map(|&t| (t, 1.0 + 0.2 * (0.3 * t).sin()))
            .collect();
        let window = (3.0, 5.0);
        assert!(
            window_noise(&slow, window) < 2e-3,
            "{}",
            window_noise(&slow, window)
        );
        let m = window_mean(&slow, window);
        assert!((m - 1.0 - 0.2 * (0.3f64 * 4.0).sin()).abs() < 0.01, "{m}");
        let jitter: Vec<(f64, f64)> = steps
            .iter()
            .map(|&t| {
                let k = (t / dt).round() as i64;
                (t, 1.0 + if k % 2 == 0 { 0.5 } else { -0.5 })
            })
            .collect();
        // The 21-sample mean of ±0.5 is ±0.5/21 about 1, so each sample stands 0.5 · 20/21 off it.
        let n = window_noise(&jitter, window);
        assert!(
            (n - 0.5 * 20.0 / 21.0).abs() < 1e-9,
            "alternating ±0.5 reads {n}"
        );
    }
}
