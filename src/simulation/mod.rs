//! A run: a scene sampled into particles, a backend stepping it, frames at k / fps, and the
//! statistics of every step folded into `stats.csv` rows and `summary.json`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::cpu::CpuIisph;
use crate::error::Result;
use crate::export::checkpoint::{self, RunState};
use crate::export::stats::Summary;
use crate::export::{stats, RunFolder};
use crate::gpu::{GpuContext, GpuIisph};
use crate::params::Params;
use crate::sampling::{sample, Sampled};
use crate::scene::Scene;
use crate::solver::AdapterInfo;
use crate::solver::{Snapshot, Solver};

pub mod again;
mod outputs;
pub use outputs::SERIES;
use outputs::{Accumulator, Outputs};

/// Simulated times closer than this (s) count as equal: a frame is due, or the run has ended,
/// when the solver's time is within it of the frame or end time.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// Which path runs the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The CPU path (rayon).
    Cpu,
    /// The GPU path on the adapter the environment picks (see `gpu::context`); an error when
    /// there is none.
    Gpu,
    /// A hardware GPU adapter when one exists, else the CPU path (a software adapter such as
    /// lavapipe is slower than the CPU path on the same cores, so `auto` passes it over).
    Auto,
}

/// Where a run stands, for progress lines.
#[derive(Clone, Copy, Debug, Default)]
pub struct Progress {
    pub time: f64,
    pub end: f64,
    pub steps: u64,
    /// Mean iterations per step over the last frame interval.
    pub iterations: f64,
    /// Mean density error over the last frame interval (fraction).
    pub density_error: f64,
    pub wall_seconds: f64,
    /// Estimated wall seconds left.
    pub eta_seconds: f64,
}

/// A scene ready to run.
pub struct Simulation {
    pub scene: Scene,
    pub params: Params,
    pub solver: Box<dyn Solver>,
    /// Set-up notes a user should see (e.g. fluid removed from obstacles).
    pub warnings: Vec<String>,
    pub removed_in_obstacles: usize,
    /// The GPU adapter the run uses, if it runs on the GPU path.
    pub adapter: Option<AdapterInfo>,
    /// How the backend was chosen, for the user (e.g. why `auto` ran on the CPU).
    pub backend_note: Option<String>,
}

/// Opens the GPU for `backend`, or says why the CPU path runs instead.
fn choose_gpu(backend: Backend) -> Result<(Option<GpuContext>, Option<String>)> {
    match backend {
        Backend::Cpu => Ok((None, None)),
        Backend::Gpu => match GpuContext::new()? {
            Some(ctx) => {
                let note = chosen_note(&ctx);
                Ok((Some(ctx), note))
            }
            None => Err(crate::Error::Unsupported(
                "--backend gpu: no GPU adapter was found (wgpu saw no Vulkan, Metal or DX12 device). \
                 Install a GPU driver, or Mesa's software Vulkan driver (Debian: mesa-vulkan-drivers), \
                 or run with --backend cpu"
                    .into(),
            )),
        },
        Backend::Auto => match GpuContext::new() {
            Ok(Some(ctx)) if ctx.info.device_type != "Cpu" => {
                let note = chosen_note(&ctx);
                Ok((Some(ctx), note))
            }
            Ok(Some(ctx)) => Ok((
                None,
                Some(format!(
                    "only a software GPU adapter exists ({}); running on the CPU path, which is faster here (--backend gpu forces the adapter)",
                    ctx.info
                )),
            )),
            Ok(None) => Ok((None, Some("no GPU adapter found; running on the CPU path".into()))),
            Err(e) => Ok((None, Some(format!("the GPU could not be used ({e}); running on the CPU path")))),
        },
    }
}

/// Says which adapter was chosen and by what, when it was not the default pick.
fn chosen_note(ctx: &GpuContext) -> Option<String> {
    ctx.chosen_by
        .as_ref()
        .map(|by| format!("adapter {} chosen by {by}", ctx.info))
}

impl Simulation {
    pub fn new(scene: Scene, backend: Backend) -> Result<Simulation> {
        scene.validate(&scene.name)?;
        let (gpu, backend_note) = choose_gpu(backend)?;
        if let (Some(ctx), Some(available)) = (&gpu, crate::footprint::available_memory()) {
            // A software adapter's device memory is this machine's: both sides must fit.
            let f = crate::footprint::Footprint::of(&scene, 1);
            if ctx.software && f.host_bytes + f.device_bytes > available {
                return Err(crate::Error::Scene {
                    origin: scene.name.clone(),
                    message: format!(
                        "on the software adapter {} the run needs about {} on the host and {} on the device, both in this machine's {} available: use a larger particle_radius (the CPU path needs only the host's part)",
                        ctx.info,
                        crate::footprint::bytes(f.host_bytes),
                        crate::footprint::bytes(f.device_bytes),
                        crate::footprint::bytes(available)
                    ),
                });
            }
        }
        let sampled: Sampled = sample(&scene);
        if let Some(message) = crate::sampling::probe_problem(&scene, &sampled.sdfs) {
            return Err(crate::Error::Scene {
                origin: scene.name.clone(),
                message,
            });
        }
        let mut warnings = Vec::new();
        // Fluid where a floating body starts is the volume it displaces: no warning for it.
        let in_fixed: usize = sampled.removed_per_obstacle[..scene.obstacle.len()]
            .iter()
            .sum();
        if in_fixed > 0 {
            let each: Vec<String> = sampled
                .removed_per_obstacle
                .iter()
                .take(scene.obstacle.len())
                .enumerate()
                .filter(|(_, &n)| n > 0)
                .map(|(k, n)| match &scene.obstacle[k].name {
                    Some(name) => format!("{n} in {name:?}"),
                    None => format!("{n} in obstacle[{k}]"),
                })
                .collect();
            warnings.push(format!(
                "removed {} fluid particles seeded inside obstacles ({})",
                in_fixed,
                each.join(", ")
            ));
        }
        if sampled.removed_overlaps > 0 {
            warnings.push(format!(
                "removed {} fluid particles where fluid blocks overlap",
                sampled.removed_overlaps
            ));
        }
        if sampled.fluid_positions.is_empty() && scene.emitter.is_empty() {
            return Err(crate::Error::Scene {
                origin: scene.name.clone(),
                message: "no fluid particle is left after removing those inside obstacles: move the fluid blocks or the obstacles".into(),
            });
        }
        let params = Params::new(
            &scene,
            sampled.fluid_positions.len(),
            sampled.boundary_positions.len(),
        );
        let adapter = gpu.as_ref().map(|c| c.info.clone());
        let solver: Box<dyn Solver> = match gpu {
            None => Box::new(CpuIisph::new(
                params,
                crate::step_rules::StepRules::of(&scene),
                &sampled,
            )),
            Some(ctx) => Box::new(GpuIisph::new(
                ctx,
                params,
                crate::step_rules::StepRules::of(&scene),
                &sampled,
            )?),
        };
        Ok(Simulation {
            scene,
            params,
            solver,
            warnings,
            removed_in_obstacles: sampled.removed_in_obstacles,
            adapter,
            backend_note,
        })
    }

    /// Kinetic and potential energy of a snapshot (J).
    pub fn energies(&self, s: &Snapshot) -> (f64, f64) {
        let m = self.params.particle_mass as f64;
        let g = self.params.gravity();
        let ke: f64 = s
            .velocities
            .iter()
            .map(|v| 0.5 * m * v.length_squared() as f64)
            .sum();
        let pe: f64 = s.positions.iter().map(|x| -m * g.dot(*x) as f64).sum();
        (ke, pe)
    }

    /// Runs to the scene's end time, writing frames and stats into `folder` when given, and
    /// calling `progress` after each frame.
    pub fn run(
        &mut self,
        folder: Option<&RunFolder>,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<Summary> {
        self.run_with(
            RunOptions {
                folder,
                ..Default::default()
            },
            progress,
        )
    }

    /// The run loop with every option: checkpoints, an interrupt flag, a resumed start.
    pub fn run_with(
        &mut self,
        opts: RunOptions<'_>,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<Summary> {
        let start = Instant::now();
        let folder = opts.folder;
        let end = self.scene.time.end;
        let fps = self.scene.output.fps;
        let last_frame = (end * fps + 1e-9).floor() as usize;
        let resumed = opts.resume.is_some();
        let run0 = opts.resume.unwrap_or_default();
        let wall0 = run0.wall_seconds;
        let mut acc: Accumulator = serde_json::from_value(run0.totals.clone()).unwrap_or_default();
        let mut interval: Accumulator =
            serde_json::from_value(run0.interval.clone()).unwrap_or_default();
        let mut escaped = run0.escaped;
        let mut frame = run0.next_frame;
        let mut out = match folder {
            Some(f) => Some(Outputs::open(
                f,
                &self.scene,
                &self.params,
                resumed,
                frame,
                self.solver.time(),
            )?),
            None => None,
        };
        if !resumed {
            // Frame 0: the initial state, with its actual density error.
            let snap = self.solver.snapshot()?;
            let errs = initial_density_error(&snap, self.params.rest_density);
            self.frame(out.as_mut(), 0, &snap, &interval, errs, escaped)?;
            if let Some(o) = out.as_mut().filter(|o| o.has_probes()) {
                o.probe_row(0.0, &self.solver.probe_sums()?)?;
            }
            frame = 1;
        }
        let probe_dt = self.scene.output.probe_dt;
        let mut next_probe = outputs::next_probe_time(self.solver.time(), probe_dt);
        let mut next_checkpoint = opts
            .checkpoint_every
            .map(|every| ((self.solver.time() / every).floor() + 1.0) * every);
        let mut interrupted = false;
        // A run whose end falls between frames shortens its last steps to land on the end,
        // which a longer run does not: from the last frame on, its checkpoints hold the state
        // at that frame, so that resuming from any of them continues the longer run exactly.
        let mut tail: Option<checkpoint::Checkpoint> = None;
        while self.solver.time() < end - TIME_TOLERANCE {
            let next_frame_time = if frame <= last_frame {
                frame as f64 / fps
            } else {
                end
            };
            if folder.is_some() && frame > last_frame && tail.is_none() {
                let wall = wall0 + start.elapsed().as_secs_f64();
                tail = Some(self.checkpoint(frame, escaped, wall, &acc, &interval)?);
            }
            let target = next_frame_time.min(end);
            let probes = out.as_ref().is_some_and(|o| o.has_probes());
            if probes {
                self.solver.probes_due(next_probe - TIME_TOLERANCE);
            }
            let st = self.solver.step(target - self.solver.time())?;
            escaped += st.escaped as u64;
            acc.add(&st);
            interval.add(&st);
            let t = self.solver.time();
            if probes && t >= next_probe - TIME_TOLERANCE {
                let sums = self.solver.probe_sums()?;
                if let Some(o) = out.as_mut() {
                    o.probe_row(t, &sums)?;
                }
                next_probe = outputs::next_probe_time(t, probe_dt);
            }
            if frame <= last_frame && t >= next_frame_time - TIME_TOLERANCE {
                let snap = self.solver.snapshot()?;
                let errs = (interval.error_mean(), interval.error_max);
                self.frame(out.as_mut(), frame, &snap, &interval, errs, escaped)?;
                let wall = wall0 + start.elapsed().as_secs_f64();
                progress(&Progress {
                    time: t,
                    end,
                    steps: self.solver.steps(),
                    iterations: interval.iterations_mean(),
                    density_error: interval.error_mean(),
                    wall_seconds: wall,
                    eta_seconds: if t > 0.0 { wall * (end - t) / t } else { 0.0 },
                });
                interval = Accumulator::default();
                frame += 1;
            }
            let stop = opts.interrupt.is_some_and(|f| f.load(Ordering::Relaxed));
            let due = next_checkpoint.is_some_and(|c| t >= c - TIME_TOLERANCE);
            if let (Some(f), true) = (folder, stop || due) {
                let wall = wall0 + start.elapsed().as_secs_f64();
                let ck = match &tail {
                    Some(at_frame) => at_frame.clone(),
                    None => self.checkpoint(frame, escaped, wall, &acc, &interval)?,
                };
                checkpoint::write(&f.root, &ck.reached(t))?;
                if let (Some(every), Some(c)) = (opts.checkpoint_every, next_checkpoint.as_mut()) {
                    while *c <= t + TIME_TOLERANCE {
                        *c += every;
                    }
                }
            }
            if stop {
                interrupted = true;
                break;
            }
        }
        let wall = wall0 + start.elapsed().as_secs_f64();
        let summary = Summary {
            scene: self.scene.name.clone(),
            backend: self.solver.backend().into(),
            adapter: self.adapter.clone(),
            solver: self.scene.solver.method.name().into(),
            fluid_particles: self.solver.fluid_count(),
            boundary_particles: self.solver.boundary_count(),
            steps: self.solver.steps(),
            sim_time: self.solver.time(),
            wall_seconds: wall,
            dt_mean: acc.dt_mean(),
            iterations_mean: acc.iterations_mean(),
            iterations_max: acc.iterations_max,
            density_error_mean: acc.error_mean(),
            density_error_max: acc.error_max,
            compression_mean: acc.compression_sum / acc.n(),
            compression_max: acc.compression_max,
            frames: frame,
            escaped_particles: escaped,
            wall_contacts: acc.wall_contacts,
            wall_overshoot_max: acc.wall_overshoot_max,
            iteration_cap_hits: acc.cap_hits,
            dt_min_clamps: acc.dt_min_clamps,
            step_retries: acc.retries,
            removed_in_obstacles: self.removed_in_obstacles,
            emitted_particles: acc.emitted,
            removed_particles: acc.removed,
            particle_radius: self.scene.physics.particle_radius,
            max_density_error_target: self.scene.solver.max_density_error,
            cfl: self.scene.time.cfl,
            interrupted,
        };
        if let (Some(f), Some(o)) = (folder, out.as_mut()) {
            if !interrupted {
                // A finished run can be extended later with --resume --end-time.
                let ck = match tail {
                    Some(at_frame) => at_frame,
                    None => self.checkpoint(frame, escaped, wall, &acc, &interval)?,
                };
                checkpoint::write(&f.root, &ck.reached(self.solver.time()))?;
            }
            o.finish(&self.scene, frame)?;
            stats::write_summary(&f.root.join("summary.json"), &summary)?;
        }
        Ok(summary)
    }

    /// The run as it stands: the scene, the solver's state and the run loop's counters.
    fn checkpoint(
        &self,
        next_frame: usize,
        escaped: u64,
        wall_seconds: f64,
        acc: &Accumulator,
        interval: &Accumulator,
    ) -> Result<checkpoint::Checkpoint> {
        let scene_toml = toml::to_string(&self.scene).map_err(|e| {
            crate::Error::Unsupported(format!(
                "the scene could not be saved in the checkpoint: {e}"
            ))
        })?;
        let solver = self.solver.state()?;
        Ok(checkpoint::Checkpoint {
            scene_toml,
            backend: self.solver.backend().into(),
            run: RunState {
                next_frame,
                escaped,
                wall_seconds,
                reached: solver.time,
                totals: serde_json::to_value(acc).expect("serialises"),
                interval: serde_json::to_value(interval).expect("serialises"),
            },
            solver,
        })
    }
}

/// Options of `Simulation::run_with`.
#[derive(Default)]
pub struct RunOptions<'a> {
    pub folder: Option<&'a RunFolder>,
    /// Simulated seconds between checkpoints (one is always written at the end of a run).
    pub checkpoint_every: Option<f64>,
    /// When set (e.g. by Ctrl-C), the run finishes its step, writes a checkpoint and returns
    /// with `interrupted`.
    pub interrupt: Option<&'a AtomicBool>,
    /// The run-loop state of a resumed run (from `Simulation::resume`).
    pub resume: Option<RunState>,
}

/// Mean and max compression (ρ/ρ0 − 1, positive part) of actual densities.
pub fn initial_density_error(s: &Snapshot, rest_density: f32) -> (f64, f64) {
    let n = s.densities.len().max(1) as f64;
    let mut sum = 0.0f64;
    let mut max = 0.0f64;
    for &rho in &s.densities {
        let e = (rho / rest_density - 1.0) as f64;
        sum += e.max(0.0);
        max = max.max(e);
    }
    (sum / n, max)
}
