//! `stats.csv` (one row per frame) and `summary.json` (one object per run).

use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// One row of `stats.csv`. Step quantities are over the steps since the previous frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FrameRow {
    pub frame: usize,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken since the start of the run.
    pub steps: u64,
    /// Mean Δt since the previous frame (s).
    pub dt: f64,
    /// Mean Jacobi iterations per step since the previous frame.
    pub iterations: f64,
    /// Mean over those steps of the converged mean compression (fraction of ρ0).
    pub density_error_mean: f64,
    /// Largest single-particle compression over those steps (fraction of ρ0).
    pub density_error_max: f64,
    /// ½ Σ m |v|² (J).
    pub kinetic_energy: f64,
    /// −Σ m g·x (J), relative to the origin.
    pub potential_energy: f64,
    /// Largest particle speed (m/s).
    pub max_speed: f64,
    /// Particles put back into the domain since the start of the run.
    pub escaped: u64,
    /// Fluid particles at the frame.
    pub particles: usize,
    /// Particles emitted, and removed by sinks and open faces, since the previous frame.
    pub emitted: u64,
    pub removed: u64,
}

/// Parses one data line of `stats.csv`.
pub fn parse_row(line: &str) -> Option<FrameRow> {
    let f: Vec<&str> = line.split(',').collect();
    if f.len() != 14 {
        return None;
    }
    let x = |k: usize| f[k].parse::<f64>().ok();
    Some(FrameRow {
        frame: f[0].parse().ok()?,
        time: x(1)?,
        steps: f[2].parse().ok()?,
        dt: x(3)?,
        iterations: x(4)?,
        density_error_mean: x(5)?,
        density_error_max: x(6)?,
        kinetic_energy: x(7)?,
        potential_energy: x(8)?,
        max_speed: x(9)?,
        escaped: f[10].parse().ok()?,
        particles: f[11].parse().ok()?,
        emitted: f[12].parse().ok()?,
        removed: f[13].parse().ok()?,
    })
}

pub const CSV_HEADER: &str = "frame,time,steps,dt,iterations,density_error_mean,density_error_max,kinetic_energy,potential_energy,max_speed,escaped,particles,emitted,removed";

/// Appends rows to `stats.csv`, flushing each one.
pub struct StatsWriter {
    path: PathBuf,
    file: BufWriter<File>,
}

impl StatsWriter {
    pub fn create(path: &Path) -> Result<StatsWriter> {
        let file = File::create(path).map_err(|e| Error::io("cannot create", path, e))?;
        let mut w = StatsWriter {
            path: path.to_path_buf(),
            file: BufWriter::new(file),
        };
        w.line(CSV_HEADER)?;
        Ok(w)
    }

    /// Continues an existing `stats.csv` (on resume): keeps the rows of frames before
    /// `next_frame`, drops any written after the checkpoint, and returns them.
    pub fn resume(path: &Path, next_frame: usize) -> Result<(StatsWriter, Vec<FrameRow>)> {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let rows: Vec<FrameRow> = text
            .lines()
            .skip(1)
            .filter_map(parse_row)
            .filter(|r| r.frame < next_frame)
            .collect();
        let mut w = StatsWriter::create(path)?;
        for r in &rows {
            w.write(r)?;
        }
        Ok((w, rows))
    }

    fn line(&mut self, s: &str) -> Result<()> {
        writeln!(self.file, "{s}")
            .and_then(|_| self.file.flush())
            .map_err(|e| Error::io("cannot write", &self.path, e))
    }

    pub fn write(&mut self, r: &FrameRow) -> Result<()> {
        let s = format!(
            "{},{:.6},{},{:.6e},{:.3},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{},{},{},{}",
            r.frame,
            r.time,
            r.steps,
            r.dt,
            r.iterations,
            r.density_error_mean,
            r.density_error_max,
            r.kinetic_energy,
            r.potential_energy,
            r.max_speed,
            r.escaped,
            r.particles,
            r.emitted,
            r.removed
        );
        self.line(&s)
    }
}

/// `summary.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scene: String,
    pub backend: String,
    /// The GPU adapter (name, backend, device type, driver) on the GPU path; null on the CPU path.
    #[serde(default)]
    pub adapter: Option<crate::solver::AdapterInfo>,
    pub solver: String,
    pub fluid_particles: usize,
    pub boundary_particles: usize,
    pub steps: u64,
    /// Simulated seconds.
    pub sim_time: f64,
    pub wall_seconds: f64,
    pub dt_mean: f64,
    pub iterations_mean: f64,
    pub iterations_max: u32,
    /// Mean over steps of the converged mean compression (fraction).
    pub density_error_mean: f64,
    /// Max over steps of the largest particle compression (fraction).
    pub density_error_max: f64,
    /// Mean over steps of the actual compression after the step, (1/N) Σ max(ρ_i/ρ0 − 1, 0)
    /// (fraction; the same measure for IISPH and WCSPH).
    #[serde(default)]
    pub compression_mean: f64,
    /// Max over steps of the largest particle's actual compression after the step (fraction).
    #[serde(default)]
    pub compression_max: f64,
    pub frames: usize,
    /// Times a particle was found outside the domain and put back (a guard rail; 0 unless
    /// something went wrong, since the wall contact stops particles on the walls first).
    pub escaped_particles: u64,
    /// Times the wall contact stopped a particle on a wall plane that the pressure solve's step
    /// would have carried past it.
    #[serde(default)]
    pub wall_contacts: u64,
    /// The deepest overshoot the wall contact prevented (m).
    #[serde(default)]
    pub wall_overshoot_max: f64,
    /// Steps whose solve stopped at max_iterations without meeting η.
    pub iteration_cap_hits: u64,
    /// Steps whose CFL step was clamped at dt_min.
    pub dt_min_clamps: u64,
    /// Steps redone with a halved Δt.
    pub step_retries: u64,
    /// Fluid particles removed at set-up because they were seeded inside an obstacle.
    pub removed_in_obstacles: usize,
    /// Particles the emitters laid, and the sinks and open faces removed, over the run.
    #[serde(default)]
    pub emitted_particles: u64,
    #[serde(default)]
    pub removed_particles: u64,
    pub particle_radius: f64,
    pub max_density_error_target: f64,
    pub cfl: f64,
    /// The run stopped early on request (Ctrl-C) after writing a checkpoint.
    #[serde(default)]
    pub interrupted: bool,
}

pub fn write_summary(path: &Path, s: &Summary) -> Result<()> {
    let text = serde_json::to_string_pretty(s).expect("summary serialises");
    super::write_atomic(path, text.as_bytes())
}
