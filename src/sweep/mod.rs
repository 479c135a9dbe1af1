//! `wgsph sweep`: local against global pressure, by speed against error. Runs a scene over a
//! grid of IISPH settings (η × CFL) and WCSPH settings (speed of sound × CFL), each run alone
//! and timed, and records per run the cost (wall seconds of stepping per simulated second) and
//! the error: the *actual* compression of the fluid after every step (from the densities at
//! the new positions, the same measure for both methods), and the deviation of the fluid's
//! height profile from the finest run's. The grid is a `plan::Plan` of `wgsph run` commands,
//! run in turn or on a cluster, and `plan::collect` reads the runs back. Writes `sweep.csv`,
//! `sweep.md` and `speed_vs_error.png`.

use std::path::Path;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::export::write_atomic;
use crate::scene::Scene;

mod collect;
pub mod plan;
mod plot;
pub use plot::plot;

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
    if xs.is_empty() {
        return 0.0;
    }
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

/// Fills in each row's deviation from the finest IISPH run (smallest η, then smallest CFL) and
/// marks the rows identical to an earlier one.
pub fn finish(rows: &mut [SweepRow]) {
    let reference = rows
        .iter()
        .filter(|r| r.solver == "iisph")
        .min_by(|a, b| a.value.total_cmp(&b.value).then(a.cfl.total_cmp(&b.cfl)))
        .map(|r| r.profile.clone())
        .unwrap_or_default();
    for r in rows.iter_mut() {
        let n = r.profile.len().max(1) as f64;
        let sq: f64 = r
            .profile
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        r.deviation = (sq / n).sqrt();
    }
    mark_same_runs(rows);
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

/// Refuses a non-empty output folder unless `overwrite` (checked before the runs start); with
/// it, an earlier sweep's runs and logs are removed, so that none is taken for this sweep's.
pub fn check_dir(dir: &Path, overwrite: bool) -> Result<()> {
    if dir.exists() {
        let non_empty = std::fs::read_dir(dir)
            .map_err(|e| Error::io("cannot read", dir, e))?
            .next()
            .is_some();
        if non_empty && !overwrite {
            return Err(Error::Output {
                path: dir.to_path_buf(),
                message: "is not empty: pass --overwrite, or choose another folder".into(),
            });
        }
        for sub in ["runs", "logs"] {
            let p = dir.join(sub);
            if non_empty && p.is_dir() {
                std::fs::remove_dir_all(&p).map_err(|e| Error::io("cannot clear", &p, e))?;
            }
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

/// Writes the three files into `dir` from a collected plan; the Markdown names the runs that
/// are missing, and why.
pub fn write(dir: &Path, c: &plan::Collected) -> Result<()> {
    write_atomic(&dir.join("sweep.csv"), csv(&c.rows).as_bytes())?;
    let plan = &c.plan;
    let mut md = format!(
        "# Sweep of '{}' to t = {} s\n\n{}\n\nErrors are the actual compression after each step; the profile deviation is the RMS over x of the fluid's height profile at the end against the finest IISPH run's; a run identical to an earlier one (its CFL number capped alike by `time.dt_max`) is named and counted once.\n\n{}",
        plan.scene_name,
        plan.end_time,
        plan.machine,
        markdown(&c.rows, plan.spacing)
    );
    if !c.missing.is_empty() {
        md += &format!(
            "\n## Missing runs ({} of {})\n\n",
            c.missing.len(),
            plan.jobs.len()
        );
        for (id, why) in &c.missing {
            md += &format!("- `{id}`: {why}\n");
        }
    }
    write_atomic(&dir.join("sweep.md"), md.as_bytes())?;
    if c.rows.is_empty() {
        return Ok(());
    }
    plot(
        &dir.join("speed_vs_error.png"),
        &c.rows,
        &format!(
            "'{}': speed against error, IISPH and WCSPH",
            plan.scene_name
        ),
    )
}
