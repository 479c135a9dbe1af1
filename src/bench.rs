//! `wgsph bench`: steps a scene on a backend and reports cost per step, per iteration and per
//! particle-step. Time is wall time around whole steps (the GPU path synchronises at the end of
//! every step, so a step's wall time is its device time plus the host's round trips).

use std::time::Instant;

use serde::Serialize;

use crate::error::Result;
use crate::sampling::sample;
use crate::scene::Scene;
use crate::simulation::{Backend, Simulation};

/// One measured configuration.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    pub scene: String,
    pub backend: String,
    /// GPU adapter, or the CPU thread count on the CPU path.
    pub device: String,
    pub fluid_particles: usize,
    pub boundary_particles: usize,
    pub particle_radius: f64,
    pub steps: u64,
    pub ms_per_step: f64,
    pub iterations_per_step: f64,
    /// Step time divided by iterations: an upper bound of one Jacobi iteration's cost.
    pub ms_per_iteration: f64,
    pub particle_steps_per_second: f64,
    pub dt_mean: f64,
    /// GPU path: host round trips per step (Jacobi batches + commit) and what one costs.
    pub round_trips_per_step: f64,
    pub round_trip_ms: Option<f64>,
    /// Device bytes of the scene per fluid particle (None on the CPU).
    pub device_bytes_per_particle: Option<f64>,
    /// Host bytes of the CPU path's particle data, lists, grids and scratch per fluid
    /// particle (None on the GPU path).
    pub host_bytes_per_particle: Option<f64>,
    /// Compute dispatches recorded per step (None on the CPU): 4 per Jacobi iteration issued
    /// (wall pressure, a^p, the update with its partial sums, their fold), the rest per step.
    pub dispatches_per_step: Option<f64>,
    /// Share of the step's wall time per stage: CPU wall time per stage, or GPU device time
    /// per stage from timestamp queries (the rest is host work and waiting).
    pub stages: Vec<(String, f64)>,
    /// ms per step of each timed round (one unless `wgsph bench --rounds`).
    pub round_ms: Vec<f64>,
}

/// The particle radius that gives a scene about `target` fluid particles.
pub fn radius_for(scene: &Scene, target: usize) -> f64 {
    let mut s = scene.clone();
    let mut r = scene.physics.particle_radius;
    // Two rounds of the cube-root rule land within a few per cent.
    for _ in 0..2 {
        s.physics.particle_radius = r;
        let n = sample(&s).fluid_positions.len().max(1);
        r *= (n as f64 / target as f64).cbrt();
    }
    r
}

/// Runs `warmup` steps, then times `steps` steps.
pub fn bench(scene: &Scene, backend: Backend, warmup: u64, steps: u64) -> Result<BenchRow> {
    let mut timed = Timed::new(scene, backend, 0.0, warmup)?;
    timed.round(steps)?;
    timed.finish()
}

/// One configuration under the clock: its simulation after the warm-up, and what its timed
/// rounds of steps have added up to. Rounds of several configurations can be interleaved
/// (`wgsph bench --rounds`), so that a host whose speed drifts slows them alike.
pub struct Timed {
    sim: Simulation,
    scene: Scene,
    steps: u64,
    seconds: f64,
    iterations: u64,
    dt: f64,
    trips: u64,
    /// ms per step of each round.
    rounds: Vec<f64>,
    stages_before: Vec<(&'static str, f64)>,
    dispatches_before: Option<u64>,
}

impl Timed {
    /// The simulation of `scene` on `backend`, run untimed to the time `from` (s; a pour at
    /// its peak count, say) and then for `warmup` untimed steps.
    pub fn new(scene: &Scene, backend: Backend, from: f64, warmup: u64) -> Result<Timed> {
        let mut sim = Simulation::new(scene.clone(), backend)?;
        while sim.solver.time() < from - 1e-9 {
            sim.solver.step(from - sim.solver.time())?;
        }
        for _ in 0..warmup {
            sim.solver.step(f64::INFINITY)?;
        }
        let stages_before = sim.solver.stage_seconds();
        let dispatches_before = sim.solver.dispatches();
        Ok(Timed {
            sim,
            scene: scene.clone(),
            steps: 0,
            seconds: 0.0,
            iterations: 0,
            dt: 0.0,
            trips: 0,
            rounds: Vec::new(),
            stages_before,
            dispatches_before,
        })
    }

    /// Times `steps` more steps; returns their ms per step.
    pub fn round(&mut self, steps: u64) -> Result<f64> {
        let start = Instant::now();
        for _ in 0..steps {
            let st = self.sim.solver.step(f64::INFINITY)?;
            self.iterations += st.iterations as u64;
            self.dt += st.dt;
            self.trips += st.round_trips as u64;
        }
        let seconds = start.elapsed().as_secs_f64();
        self.seconds += seconds;
        self.steps += steps;
        let ms = 1e3 * seconds / steps.max(1) as f64;
        self.rounds.push(ms);
        Ok(ms)
    }

    /// The row of every timed step so far, with the stage split (on the GPU from timestamp
    /// queries over a few more steps).
    pub fn finish(mut self) -> Result<BenchRow> {
        let (steps, seconds) = (self.steps, self.seconds);
        let sim = &mut self.sim;
        let dispatches = sim
            .solver
            .dispatches()
            .zip(self.dispatches_before)
            .map(|(after, before)| (after - before) as f64 / steps.max(1) as f64);
        let before = &self.stages_before;
        let mut stages: Vec<(String, f64)> = sim
            .solver
            .stage_seconds()
            .iter()
            .zip(before)
            .map(|((name, t), (_, t0))| (name.to_string(), (t - t0) / seconds))
            .collect();
        if before.is_empty() && sim.solver.enable_profiling() {
            // GPU: stages from timestamp queries, over extra steps (the queries cost a
            // readback per submission, so the timed steps above ran without them).
            let extra = steps.clamp(1, 10);
            let t = Instant::now();
            for _ in 0..extra {
                sim.solver.step(f64::INFINITY)?;
            }
            let wall = t.elapsed().as_secs_f64();
            stages = sim
                .solver
                .stage_seconds()
                .iter()
                .map(|(name, t)| (name.to_string(), t / wall))
                .collect();
        }
        // What the stages do not cover (the host's own work, waiting on the device), so that
        // the shares add up to the whole step.
        if !stages.is_empty() {
            let covered: f64 = stages.iter().map(|(_, share)| share).sum();
            stages.push(("other (host, waiting)".into(), (1.0 - covered).max(0.0)));
        }
        let n = sim.solver.fluid_count();
        let steps_f = steps.max(1) as f64;
        let ms_per_step = 1e3 * seconds / steps_f;
        let iterations_per_step = self.iterations as f64 / steps_f;
        Ok(BenchRow {
            scene: self.scene.name.clone(),
            backend: sim.solver.backend().into(),
            device: match &sim.adapter {
                Some(a) => a.to_string(),
                None => format!("{} CPU threads", rayon::current_num_threads()),
            },
            fluid_particles: n,
            boundary_particles: sim.solver.boundary_count(),
            particle_radius: self.scene.physics.particle_radius,
            steps,
            ms_per_step,
            iterations_per_step,
            ms_per_iteration: ms_per_step / iterations_per_step.max(1.0),
            particle_steps_per_second: n as f64 * steps_f / seconds,
            dt_mean: self.dt / steps_f,
            round_trips_per_step: self.trips as f64 / steps_f,
            round_trip_ms: sim.solver.round_trip_seconds(50).map(|s| 1e3 * s),
            device_bytes_per_particle: sim
                .solver
                .device_bytes()
                .map(|b| b as f64 / n.max(1) as f64),
            host_bytes_per_particle: sim.solver.host_bytes().map(|b| b as f64 / n.max(1) as f64),
            dispatches_per_step: dispatches,
            stages,
            round_ms: self.rounds,
        })
    }
}

/// The median, least and greatest of `values` (NaN for none).
pub fn spread(values: &[f64]) -> (f64, f64, f64) {
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mid = v.len() / 2;
    let median = if v.len() % 2 == 1 {
        v[mid]
    } else {
        0.5 * (v[mid - 1] + v[mid])
    };
    (median, v[0], v[v.len() - 1])
}

/// For each scene size with both a GPU and a CPU row timed in interleaved rounds: the GPU
/// path's time over the CPU path's, round by round (median, least, greatest), as Markdown.
pub fn ratio_lines(rows: &[BenchRow]) -> String {
    let mut s = String::new();
    for gpu in rows.iter().filter(|r| r.backend == "gpu") {
        let Some(cpu) = rows.iter().find(|r| {
            r.backend == "cpu"
                && r.fluid_particles == gpu.fluid_particles
                && r.round_ms.len() == gpu.round_ms.len()
        }) else {
            continue;
        };
        if gpu.round_ms.len() < 2 {
            continue;
        }
        let ratios: Vec<f64> = gpu
            .round_ms
            .iter()
            .zip(&cpu.round_ms)
            .map(|(g, c)| g / c)
            .collect();
        let (median, least, most) = spread(&ratios);
        s += &format!(
            "
GPU / CPU time per step, {} particles, {} interleaved rounds: median {median:.2} (least {least:.2}, greatest {most:.2})
",
            gpu.fluid_particles,
            ratios.len()
        );
    }
    s
}

/// The stage split of rows that have one, as Markdown lines.
pub fn stage_table(rows: &[BenchRow]) -> String {
    let mut s = String::new();
    for r in rows.iter().filter(|r| !r.stages.is_empty()) {
        s += &format!("\n{} path, {} particles: share of step time per stage\n\n| stage | share |\n|---|---:|\n", r.backend, r.fluid_particles);
        for (name, share) in &r.stages {
            s += &format!("| {name} | {:.1} % |\n", 100.0 * share);
        }
    }
    s
}

/// A Markdown table of rows.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "| backend | device | fluid | boundary | ms/step | iterations/step | ms/iteration | particle-steps/s | mean Δt (ms) | round trips/step | ms/round trip | dispatches/step | bytes/particle (device; CPU: host) |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.3} | {:.3e} | {:.3} | {} | {} | {} | {} |\n",
            r.backend,
            r.device,
            r.fluid_particles,
            r.boundary_particles,
            r.ms_per_step,
            r.iterations_per_step,
            r.ms_per_iteration,
            r.particle_steps_per_second,
            1e3 * r.dt_mean,
            if r.backend == "cpu" {
                "–".to_string()
            } else {
                format!("{:.2}", r.round_trips_per_step)
            },
            r.round_trip_ms.map_or("–".into(), |t| format!("{t:.3}")),
            r.dispatches_per_step
                .map_or("–".into(), |d| format!("{d:.1}")),
            r.device_bytes_per_particle
                .or(r.host_bytes_per_particle)
                .map_or("–".into(), |b| format!("{b:.0}"))
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(backend: &str, round_ms: &[f64]) -> BenchRow {
        BenchRow {
            scene: "s".into(),
            backend: backend.into(),
            device: String::new(),
            fluid_particles: 100,
            boundary_particles: 0,
            particle_radius: 0.01,
            steps: round_ms.len() as u64,
            ms_per_step: 0.0,
            iterations_per_step: 0.0,
            ms_per_iteration: 0.0,
            particle_steps_per_second: 0.0,
            dt_mean: 0.0,
            round_trips_per_step: 0.0,
            round_trip_ms: None,
            device_bytes_per_particle: None,
            host_bytes_per_particle: None,
            dispatches_per_step: None,
            stages: Vec::new(),
            round_ms: round_ms.to_vec(),
        }
    }

    #[test]
    fn spread_is_median_least_and_greatest() {
        assert_eq!(spread(&[3.0, 1.0, 2.0]), (2.0, 1.0, 3.0));
        assert_eq!(spread(&[4.0, 1.0, 2.0, 8.0]), (3.0, 1.0, 8.0));
        assert!(spread(&[]).0.is_nan());
    }

    /// The ratio is taken round by round: rounds 2/1, 6/2, 12/3 give 2, 3, 4.
    #[test]
    fn the_ratio_is_taken_round_by_round() {
        let rows = [row("cpu", &[1.0, 2.0, 3.0]), row("gpu", &[2.0, 6.0, 12.0])];
        assert_eq!(
            ratio_lines(&rows),
            "\nGPU / CPU time per step, 100 particles, 3 interleaved rounds: median 3.00 (least 2.00, greatest 4.00)\n"
        );
        // One round: no ratio line (the table has the times).
        assert_eq!(ratio_lines(&[row("cpu", &[1.0]), row("gpu", &[2.0])]), "");
    }
}
