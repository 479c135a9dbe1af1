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
    /// Compute dispatches recorded per step (None on the CPU): 4 per Jacobi iteration issued
    /// (wall pressure, a^p, the update with its partial sums, their fold), the rest per step.
    pub dispatches_per_step: Option<f64>,
    /// Share of the step's wall time per stage: CPU wall time per stage, or GPU device time
    /// per stage from timestamp queries (the rest is host work and waiting).
    pub stages: Vec<(String, f64)>,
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
    let mut sim = Simulation::new(scene.clone(), backend)?;
    for _ in 0..warmup {
        sim.solver.step(f64::INFINITY)?;
    }
    let (mut iterations, mut dt, mut trips) = (0u64, 0.0, 0u64);
    let before = sim.solver.stage_seconds();
    let dispatches_before = sim.solver.dispatches();
    let start = Instant::now();
    for _ in 0..steps {
        let st = sim.solver.step(f64::INFINITY)?;
        iterations += st.iterations as u64;
        dt += st.dt;
        trips += st.round_trips as u64;
    }
    let seconds = start.elapsed().as_secs_f64();
    let dispatches = sim
        .solver
        .dispatches()
        .zip(dispatches_before)
        .map(|(after, before)| (after - before) as f64 / steps.max(1) as f64);
    let mut stages: Vec<(String, f64)> = sim
        .solver
        .stage_seconds()
        .iter()
        .zip(&before)
        .map(|((name, t), (_, t0))| (name.to_string(), (t - t0) / seconds))
        .collect();
    if before.is_empty() && sim.solver.enable_profiling() {
        // GPU: stages from timestamp queries, over extra steps (the queries cost a readback
        // per submission, so the timed steps above ran without them).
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
    let n = sim.solver.fluid_count();
    let steps_f = steps.max(1) as f64;
    let ms_per_step = 1e3 * seconds / steps_f;
    let iterations_per_step = iterations as f64 / steps_f;
    Ok(BenchRow {
        scene: scene.name.clone(),
        backend: sim.solver.backend().into(),
        device: match &sim.adapter {
            Some(a) => a.to_string(),
            None => format!("{} CPU threads", rayon::current_num_threads()),
        },
        fluid_particles: n,
        boundary_particles: sim.solver.boundary_count(),
        particle_radius: scene.physics.particle_radius,
        steps,
        ms_per_step,
        iterations_per_step,
        ms_per_iteration: ms_per_step / iterations_per_step.max(1.0),
        particle_steps_per_second: n as f64 * steps_f / seconds,
        dt_mean: dt / steps_f,
        round_trips_per_step: trips as f64 / steps_f,
        round_trip_ms: sim.solver.round_trip_seconds(50).map(|s| 1e3 * s),
        device_bytes_per_particle: sim
            .solver
            .device_bytes()
            .map(|b| b as f64 / n.max(1) as f64),
        dispatches_per_step: dispatches,
        stages,
    })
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
        "| backend | device | fluid | boundary | ms/step | iterations/step | ms/iteration | particle-steps/s | mean Δt (ms) | round trips/step | ms/round trip | dispatches/step | device bytes/particle |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.3} | {:.3e} | {:.3} | {:.2} | {} | {} | {} |\n",
            r.backend,
            r.device,
            r.fluid_particles,
            r.boundary_particles,
            r.ms_per_step,
            r.iterations_per_step,
            r.ms_per_iteration,
            r.particle_steps_per_second,
            1e3 * r.dt_mean,
            r.round_trips_per_step,
            r.round_trip_ms.map_or("–".into(), |t| format!("{t:.3}")),
            r.dispatches_per_step
                .map_or("–".into(), |d| format!("{d:.1}")),
            r.device_bytes_per_particle
                .map_or("–".into(), |b| format!("{b:.0}"))
        );
    }
    s
}
