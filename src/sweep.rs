//! `wgsph sweep`: local against global pressure, by speed against error. Runs a scene over a
//! grid of IISPH settings (η × CFL) and WCSPH settings (speed of sound × CFL), each run alone
//! and timed, and records per run the cost (wall seconds per simulated second) and the error:
//! the *actual* compression of the fluid after every step (from the densities at the new
//! positions, the same measure for both methods), and the deviation of the surge front from the
//! finest run. Writes `sweep.csv`, `sweep.md` and `speed_vs_error.png`.

use std::path::Path;
use std::time::Instant;

use plotters::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::export::chart::{
    draw_legend, log_tick_label, log_ticks, place_labels, split_legend, Mark,
};
use crate::export::write_atomic;
use crate::scene::{Method, Scene};
use crate::simulation::{Backend, Simulation};

/// One run of the sweep.
#[derive(Clone, Debug, Serialize)]
pub struct SweepRow {
    /// "iisph" or "wcsph".
    pub solver: String,
    /// "eta=0.001" or "c=24.3" (m/s).
    pub setting: String,
    /// η (IISPH) or c in m/s (WCSPH).
    pub value: f64,
    pub cfl: f64,
    pub steps: u64,
    pub dt_mean: f64,
    pub iterations_mean: f64,
    pub iterations_max: u32,
    /// Mean over steps of (1/N) Σ max(ρ_i/ρ0 − 1, 0) after the step (fraction).
    pub density_error_mean: f64,
    /// Largest single-particle compression over all steps (fraction).
    pub density_error_max: f64,
    /// The RMS over x of the end's height profile against the finest run's (m): how far the
    /// fluid is from where the finest run put it, for any scene (a front can stand still at a
    /// wall while the flow behind it differs).
    pub deviation: f64,
    pub wall_per_sim_second: f64,
    pub escaped: u64,
    /// The surge front at the end (m): the x below which all but 0.5 % of the fluid lies.
    pub front: f64,
    /// The earlier row this run is identical to (same solver and setting, the same steps and
    /// bit-equal final positions): its CFL number did not change the run (`time.dt_max` capped
    /// the step in both). It is left out of the Pareto front.
    pub same_as: Option<usize>,
    /// The fluid's height profile at the end: its volume per unit area in x-bins two spacings
    /// wide across the domain (m).
    #[serde(skip)]
    pub profile: Vec<f64>,
    /// A hash of the final positions' bits.
    #[serde(skip)]
    state: u64,
}

pub const CSV_HEADER: &str = "solver,setting,cfl,steps,dt_mean,iterations_mean,iterations_max,density_error_mean,density_error_max,deviation,wall_per_sim_second,escaped,front,same_as";

/// One configuration to run.
#[derive(Clone, Debug)]
struct Config {
    solver: &'static str,
    /// η (IISPH) or the factor k in c = k √(2 g H) (WCSPH).
    value: f64,
    cfl: f64,
}

/// The grid. `quick` finishes in a few minutes on 2 cores for the default scene.
fn grid(quick: bool) -> Vec<Config> {
    let (etas, iisph_cfls, factors, wcsph_cfls): (&[f64], &[f64], &[f64], &[f64]) = if quick {
        (&[1e-2, 1e-3, 1e-4], &[0.4, 0.8], &[5.0, 10.0, 20.0], &[0.4])
    } else {
        (
            &[1e-2, 3e-3, 1e-3, 3e-4, 1e-4],
            &[0.2, 0.4, 0.8],
            &[5.0, 10.0, 20.0, 40.0],
            &[0.2, 0.4],
        )
    };
    let mut out = Vec::new();
    for &cfl in iisph_cfls {
        for &eta in etas {
            out.push(Config {
                solver: "iisph",
                value: eta,
                cfl,
            });
        }
    }
    for &cfl in wcsph_cfls {
        for &k in factors {
            out.push(Config {
                solver: "wcsph",
                value: k,
                cfl,
            });
        }
    }
    out
}

/// The x below which all but 0.5 % of the particles lie (a front robust to single splashes).
fn front(xs: &mut [f32]) -> f64 {
    xs.sort_by(|a, b| a.total_cmp(b));
    let k = xs.len() - 1 - xs.len() / 200;
    xs[k] as f64
}

/// The height profile of `positions`: the volume per unit area (m) of the fluid in x-bins two
/// spacings wide across the domain, each particle standing for d³.
fn profile(positions: &[glam::Vec3], scene: &Scene) -> Vec<f64> {
    let d = scene.spacing();
    let (lo, hi) = (scene.domain.min[0], scene.domain.max[0]);
    let bins = ((hi - lo) / (2.0 * d)).ceil().max(1.0) as usize;
    let area = 2.0 * d * (scene.domain.max[2] - scene.domain.min[2]);
    let mut h = vec![0.0; bins];
    for p in positions {
        let k = (((p.x as f64 - lo) / (2.0 * d)) as usize).min(bins - 1);
        h[k] += d.powi(3) / area;
    }
    h
}

/// A hash of the positions' bits.
fn state_hash(positions: &[glam::Vec3]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    for p in positions {
        p.to_array().map(f32::to_bits).hash(&mut hasher);
    }
    hasher.finish()
}

/// Runs the grid on `scene` (to its end time) and returns one row per run, the finest IISPH
/// run (smallest η, then smallest CFL) as the deviation's reference.
pub fn sweep(
    scene: &Scene,
    backend: Backend,
    quick: bool,
    progress: &mut dyn FnMut(usize, usize, &SweepRow),
) -> Result<Vec<SweepRow>> {
    let configs = grid(quick);
    let v_ref = scene.drop_speed().max(0.01);
    let mut rows = Vec::new();
    for (k, c) in configs.iter().enumerate() {
        let mut s = scene.clone();
        s.time.cfl = c.cfl;
        let setting = if c.solver == "iisph" {
            s.solver.method = Method::Iisph;
            s.solver.max_density_error = c.value;
            format!("eta={}", c.value)
        } else {
            s.solver.method = Method::Wcsph;
            s.solver.speed_of_sound = Some(c.value * v_ref);
            s.solver.stiffness = None;
            format!("c={:.1}", c.value * v_ref)
        };
        let value = if c.solver == "iisph" {
            c.value
        } else {
            c.value * v_ref
        };
        s.validate(&s.name.clone())?;
        let mut sim = Simulation::new(s, backend)?;
        let end = scene.time.end;
        let (mut steps, mut dt, mut it, mut it_max, mut e_sum, mut e_max, mut escaped) =
            (0u64, 0.0, 0u64, 0u32, 0.0, 0.0f64, 0u64);
        let start = Instant::now();
        while sim.solver.time() < end * (1.0 - 1e-12) {
            let st = sim.solver.step(end - sim.solver.time())?;
            steps += 1;
            dt += st.dt;
            it += st.iterations as u64;
            it_max = it_max.max(st.iterations);
            e_sum += st.compression_mean;
            e_max = e_max.max(st.compression_max);
            escaped += st.escaped as u64;
        }
        let wall = start.elapsed().as_secs_f64();
        let snap = sim.solver.snapshot()?;
        let mut xs: Vec<f32> = snap.positions.iter().map(|p| p.x).collect();
        let n = steps.max(1) as f64;
        let row = SweepRow {
            solver: c.solver.into(),
            setting,
            value,
            cfl: c.cfl,
            steps,
            dt_mean: dt / n,
            iterations_mean: it as f64 / n,
            iterations_max: it_max,
            density_error_mean: e_sum / n,
            density_error_max: e_max,
            deviation: 0.0,
            wall_per_sim_second: wall / sim.solver.time(),
            escaped,
            front: front(&mut xs),
            same_as: None,
            profile: profile(&snap.positions, scene),
            state: state_hash(&snap.positions),
        };
        progress(k + 1, configs.len(), &row);
        rows.push(row);
    }
    // The finest run: IISPH with the smallest η, then the smallest CFL.
    let reference = rows
        .iter()
        .filter(|r| r.solver == "iisph")
        .min_by(|a, b| a.value.total_cmp(&b.value).then(a.cfl.total_cmp(&b.cfl)))
        .map(|r| r.profile.clone())
        .unwrap_or_default();
    for r in &mut rows {
        let n = r.profile.len().max(1) as f64;
        let sq: f64 = r
            .profile
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        r.deviation = (sq / n).sqrt();
    }
    mark_same_runs(&mut rows);
    Ok(rows)
}

/// Marks each row identical to an earlier one (`SweepRow::same_as`).
fn mark_same_runs(rows: &mut [SweepRow]) {
    for i in 0..rows.len() {
        rows[i].same_as = (0..i).find(|&j| {
            let (a, b) = (&rows[j], &rows[i]);
            a.same_as.is_none()
                && a.solver == b.solver
                && a.value == b.value
                && a.steps == b.steps
                && a.state == b.state
        });
    }
}

/// Indices of the runs on the Pareto front (no other run is both cheaper and more accurate
/// in `density_error_max`); a run identical to an earlier one is not counted twice.
pub fn pareto(rows: &[SweepRow]) -> Vec<usize> {
    (0..rows.len())
        .filter(|&i| rows[i].same_as.is_none())
        .filter(|&i| {
            !rows.iter().enumerate().any(|(j, o)| {
                o.same_as.is_none()
                    && j != i
                    && o.wall_per_sim_second <= rows[i].wall_per_sim_second
                    && o.density_error_max <= rows[i].density_error_max
                    && (o.wall_per_sim_second < rows[i].wall_per_sim_second
                        || o.density_error_max < rows[i].density_error_max)
            })
        })
        .collect()
}

pub fn csv(rows: &[SweepRow]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in rows {
        s += &format!(
            "{},{},{},{},{:.6e},{:.3},{},{:.6e},{:.6e},{:.6e},{:.4},{},{:.6},{}\n",
            r.solver,
            r.setting,
            r.cfl,
            r.steps,
            r.dt_mean,
            r.iterations_mean,
            r.iterations_max,
            r.density_error_mean,
            r.density_error_max,
            r.deviation,
            r.wall_per_sim_second,
            r.escaped,
            r.front,
            r.same_as.map_or(String::new(), |k| k.to_string())
        );
    }
    s
}

pub fn markdown(rows: &[SweepRow], spacing: f64) -> String {
    let front = pareto(rows);
    let mut s = String::from(
        "| solver | setting | CFL | steps | mean Δt (ms) | iterations mean / max | density error mean / max (%) | profile deviation (spacings) | wall s per sim s | escaped | Pareto |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|:---:|\n",
    );
    for (i, r) in rows.iter().enumerate() {
        s += &format!(
            "| {} | {} | {} | {} | {:.3} | {:.2} / {} | {:.3} / {:.2} | {:.2} | {:.2} | {} | {} |\n",
            r.solver,
            r.setting,
            r.cfl,
            r.steps,
            1e3 * r.dt_mean,
            r.iterations_mean,
            r.iterations_max,
            100.0 * r.density_error_mean,
            100.0 * r.density_error_max,
            r.deviation / spacing,
            r.wall_per_sim_second,
            r.escaped,
            match r.same_as {
                Some(k) => format!("the run of CFL {} (its Δt was capped alike)", rows[k].cfl),
                None if front.contains(&i) => "●".into(),
                None => String::new(),
            }
        );
    }
    s
}

/// `speed_vs_error.png`: error (log) against cost (log), one series per solver, the Pareto
/// front joined; left the largest particle compression over the run, right the mean.
pub fn plot(path: &Path, rows: &[SweepRow], title: &str) -> Result<()> {
    crate::export::png::register_font();
    let (w, h) = (1400u32, 650u32);
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    draw(&mut rgb, (w, h), rows, title).map_err(|e| Error::Output {
        path: path.to_path_buf(),
        message: format!("could not draw the sweep plot: {e}"),
    })?;
    crate::export::png::write(path, &rgb, w, h)
}

fn draw(
    rgb: &mut [u8],
    size: (u32, u32),
    rows: &[SweepRow],
    title: &str,
) -> std::result::Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let panels = root.split_evenly((1, 2));
    let cost = |r: &SweepRow| r.wall_per_sim_second.max(1e-3);
    type Measure = (&'static str, fn(&SweepRow) -> f64);
    let measures: [Measure; 2] = [
        ("largest particle compression over the run", |r| {
            r.density_error_max.max(1e-6)
        }),
        ("mean compression, averaged over steps", |r| {
            r.density_error_mean.max(1e-6)
        }),
    ];
    let legend = [
        (
            "Pareto front".to_string(),
            Mark::Line(RGBColor(120, 120, 120), 2),
        ),
        ("IISPH (η, CFL λ)".to_string(), Mark::Dot(BLUE)),
        ("WCSPH (c, CFL λ)".to_string(), Mark::Dot(RED)),
    ];
    for (panel, (name, err)) in panels.iter().zip(measures) {
        let (panel, strip) = split_legend(panel);
        draw_legend(&strip, &legend)?;
        let (c0, c1) = rows.iter().fold((f64::MAX, 0.0f64), |(a, b), r| {
            (a.min(cost(r)), b.max(cost(r)))
        });
        let (e0, e1) = rows.iter().fold((f64::MAX, 0.0f64), |(a, b), r| {
            (a.min(err(r)), b.max(err(r)))
        });
        let (x0, x1, y0, y1) = (c0 / 1.5, c1 * 1.5, e0 / 1.5, e1 * 1.5);
        let mut chart = ChartBuilder::on(&panel)
            .caption(name, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
            )?;
        chart
            .configure_mesh()
            .x_desc("wall seconds per simulated second (log)")
            .y_desc("fraction of ρ0 (log)")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_label_formatter(&|v| log_tick_label(*v))
            .draw()?;
        // The Pareto front of this panel's measure.
        let on_front = |i: usize| {
            !rows.iter().enumerate().any(|(j, o)| {
                j != i
                    && cost(o) <= cost(&rows[i])
                    && err(o) <= err(&rows[i])
                    && (cost(o) < cost(&rows[i]) || err(o) < err(&rows[i]))
            })
        };
        let mut front: Vec<(f64, f64)> = (0..rows.len())
            .filter(|&i| on_front(i))
            .map(|i| (cost(&rows[i]), err(&rows[i])))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart.draw_series(LineSeries::new(
            front.clone(),
            RGBColor(120, 120, 120).stroke_width(2),
        ))?;
        chart.draw_series(
            front
                .iter()
                .map(|&p| Circle::new(p, 9, BLACK.stroke_width(1))),
        )?;
        let shown: Vec<&SweepRow> = rows.iter().filter(|r| r.same_as.is_none()).collect();
        for (solver, color) in [("iisph", BLUE), ("wcsph", RED)] {
            let pts: Vec<(f64, f64)> = shown
                .iter()
                .filter(|r| r.solver == solver)
                .map(|r| (cost(r), err(r)))
                .collect();
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 5, color.filled())))?;
        }
        // Labels beside their points, each where it overlaps no label placed before it.
        let texts: Vec<String> = shown
            .iter()
            .map(|r| format!("{} λ{}", r.setting, r.cfl))
            .collect();
        let anchors: Vec<(i32, i32)> = shown
            .iter()
            .map(|r| chart.backend_coord(&(cost(r), err(r))))
            .collect();
        let sizes: Vec<(i32, i32)> = texts
            .iter()
            .map(|t| (6 * t.chars().count() as i32, 12))
            .collect();
        let offsets = place_labels(&anchors, &sizes);
        for ((r, text), offset) in shown.iter().zip(&texts).zip(offsets) {
            let color = if r.solver == "iisph" { BLUE } else { RED };
            chart.draw_series(std::iter::once(
                EmptyElement::at((cost(r), err(r)))
                    + Text::new(
                        text.clone(),
                        offset,
                        ("sans-serif", 11).into_font().color(&color),
                    ),
            ))?;
        }
    }
    root.present()?;
    Ok(())
}

/// Refuses a non-empty output folder unless `overwrite` (checked before the runs start).
pub fn check_dir(dir: &Path, overwrite: bool) -> Result<()> {
    if dir.exists() {
        let non_empty = std::fs::read_dir(dir)
            .map_err(|e| Error::io("cannot read", dir, e))?
            .next()
            .is_some();
        if non_empty && !overwrite {
            return Err(Error::Output {
                path: dir.to_path_buf(),
                message: "is not empty: pass --overwrite, or --out to choose another folder".into(),
            });
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::Output {
        path: dir.to_path_buf(),
        message: format!("cannot be created ({e}): choose a writable --out"),
    })?;
    let probe = dir.join(".wgsph-write-test");
    std::fs::write(&probe, b"").map_err(|e| Error::Output {
        path: dir.to_path_buf(),
        message: format!("is not writable ({e}): choose a writable --out"),
    })?;
    std::fs::remove_file(&probe).ok();
    Ok(())
}

/// Writes the three files into `dir` (see `check_dir`).
pub fn write(dir: &Path, rows: &[SweepRow], scene: &Scene, machine: &str) -> Result<()> {
    write_atomic(&dir.join("sweep.csv"), csv(rows).as_bytes())?;
    let d = 2.0 * scene.physics.particle_radius;
    let md = format!(
        "# Sweep of '{}' to t = {} s\n\n{machine}\n\nErrors are the actual compression after each step; the profile deviation is the RMS over x of the fluid's height profile at the end against the finest IISPH run's; a run identical to an earlier one (its CFL number capped alike by `time.dt_max`) is named and counted once.\n\n{}",
        scene.name,
        scene.time.end,
        markdown(rows, d)
    );
    write_atomic(&dir.join("sweep.md"), md.as_bytes())?;
    plot(
        &dir.join("speed_vs_error.png"),
        rows,
        &format!("'{}': speed against error, IISPH and WCSPH", scene.name),
    )
}
