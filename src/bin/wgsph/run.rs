//! `wgsph run`: a scene (or a resumed run) headless, with its progress and its summary.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use wgsph::export::RunFolder;
use wgsph::simulation::again::{self, Found};
use wgsph::simulation::RunOptions;
use wgsph::{Scene, Simulation};

use crate::args::RunArgs;
use crate::backend_of;

/// Set by Ctrl-C: the run finishes its step, writes a checkpoint and stops.
static INTERRUPT: AtomicBool = AtomicBool::new(false);

/// Runs or resumes a scene; Ok(true) when interrupted.
pub(crate) fn run(args: RunArgs) -> wgsph::Result<bool> {
    let backend = backend_of(args.backend);
    let quiet = args.quiet;
    if let Some(every) = args.checkpoint_every {
        if !(every.is_finite() && every > 0.0) {
            return Err(wgsph::Error::Unsupported(format!(
                "--checkpoint-every {every} must be a positive number of simulated seconds"
            )));
        }
    }
    // Build everything that can fail on bad input before touching the output folder.
    let (mut sim, folder, resume) = if let Some(dir) = &args.resume {
        let (sim, state) = Simulation::resume(dir, backend, args.end_time)?;
        (sim, RunFolder::open_existing(dir)?, Some(state))
    } else {
        let mut scene = Scene::load(args.scene.as_deref().unwrap_or("dam-break"))?;
        args.overrides().apply(&mut scene);
        let origin = format!("{} (with command-line overrides)", scene.name);
        scene.validate(&origin)?;
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
        let found = if args.continue_run {
            again::find(&out, &scene)?
        } else {
            Found::Start
        };
        match found {
            Found::Finished(s) => {
                if !quiet {
                    say!(
                        "wgsph: {} holds this run, finished at t = {:.6} s after {} steps: nothing to do",
                        out.display(),
                        s.sim_time,
                        s.steps
                    );
                }
                return Ok(false);
            }
            Found::Resume(ck) => {
                let (sim, state) =
                    Simulation::resume_from(&out, *ck, backend, Some(scene.time.end))?;
                (sim, RunFolder::open_existing(&out)?, Some(state))
            }
            Found::Start => {
                let estimate = footprint(
                    &scene,
                    matches!(args.backend, crate::args::BackendArg::Gpu),
                    quiet,
                );
                let sim = Simulation::new(scene, backend)?;
                if sim.adapter.is_none() {
                    refuse_long(&estimate, &origin, args.yes)?;
                }
                let folder = RunFolder::create(&out, args.overwrite || args.continue_run)?;
                (sim, folder, None)
            }
        }
    };
    let out = folder.root.clone();
    for w in &sim.warnings {
        tell!("warning: {w}");
    }
    if let (Some(note), false) = (&sim.backend_note, quiet) {
        tell!("note: {note}");
    }
    if !quiet {
        tell!(
            "wgsph: {} scene '{}'{}, {} fluid + {} boundary particles, r = {} m, backend {}, writing to {}",
            if resume.is_some() { "resuming" } else { "running" },
            sim.scene.name,
            match &resume {
                Some(_) => format!(" from t = {:.6} s", sim.solver.time()),
                None => String::new(),
            },
            sim.solver.fluid_count(),
            sim.solver.boundary_count(),
            sim.scene.physics.particle_radius,
            match &sim.adapter {
                Some(a) => format!("gpu on {a}"),
                None => sim.solver.backend().to_string(),
            },
            out.display()
        );
    }
    let _ = ctrlc::set_handler(|| {
        if INTERRUPT.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        tell!("\nwgsph: stopping after this step (Ctrl-C again to quit at once) ...");
    });
    let terminal = std::io::stderr().is_terminal();
    let bar = (terminal && !quiet).then(|| {
        let bar = indicatif::ProgressBar::new(1000);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:30.cyan/blue} {percent:>3}% {msg} [{elapsed_precise}, ~{eta} left]",
            )
            .expect("valid template"),
        );
        bar
    });
    let mut last_print = std::time::Instant::now();
    let mut progress = |p: &wgsph::Progress| {
        if quiet {
            return;
        }
        let line = format!(
            "t {:.3}/{:.3} s | {} steps | {:.1} iterations/step | density error {:.3} %",
            p.time,
            p.end,
            p.steps,
            p.iterations,
            100.0 * p.density_error,
        );
        if let Some(bar) = &bar {
            bar.set_position((1000.0 * p.time / p.end).round() as u64);
            bar.set_message(line);
        } else if last_print.elapsed().as_secs_f64() >= 1.0 || p.time >= p.end {
            last_print = std::time::Instant::now();
            tell!("{line} | {:.0} s left", p.eta_seconds);
        }
    };
    let summary = sim.run_with(
        RunOptions {
            folder: Some(&folder),
            checkpoint_every: args.checkpoint_every,
            interrupt: Some(&INTERRUPT),
            resume,
        },
        &mut progress,
    )?;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    if summary.dt_min_clamps > 0 {
        tell!(
            "warning: {} steps wanted a CFL time step below time.dt_min = {} s and were clamped to it; \
             the flow is faster than the scene expects (lower time.dt_min or check for a blow-up)",
            summary.dt_min_clamps, sim.scene.time.dt_min
        );
    }
    if summary.iteration_cap_hits > 0 && summary.solver == "iisph" {
        tell!(
            "warning: {} steps stopped at solver.max_iterations = {} before meeting η (see stats.csv)",
            summary.iteration_cap_hits, sim.scene.solver.max_iterations
        );
    }
    if summary.escaped_particles > 0 {
        tell!(
            "warning: {} times a particle left the domain and was put back inside (counted in stats.csv `escaped`)",
            summary.escaped_particles
        );
    }
    if summary.interrupted {
        tell!(
            "wgsph: interrupted at t = {:.4} s after {} steps; frames so far, stats.csv and a checkpoint are in {}.\n\
             Resume with: wgsph run --resume {}",
            summary.sim_time,
            summary.steps,
            out.display(),
            out.display()
        );
        return Ok(true);
    }
    if !quiet {
        let solver = if summary.solver == "wcsph" {
            "WCSPH (state equation, no iterations)".to_string()
        } else {
            format!(
                "{:.2} Jacobi iterations per step on average (max {}, {} steps at the cap)",
                summary.iterations_mean, summary.iterations_max, summary.iteration_cap_hits
            )
        };
        say!(
            "Simulated {:.3} s of '{}' in {:.1} s of wall time on the {} path: {} steps (mean Δt {:.2} ms), \
             {solver}, mean density error {:.4} % (largest single particle {:.2} %), {} wall contacts \
             (deepest overshoot stopped {:.3} spacings), {} escaped particles. In {}: {}.",
            summary.sim_time,
            summary.scene,
            summary.wall_seconds,
            summary.backend,
            summary.steps,
            1e3 * summary.dt_mean,
            100.0 * summary.density_error_mean,
            100.0 * summary.density_error_max,
            summary.wall_contacts,
            summary.wall_overshoot_max / (2.0 * summary.particle_radius),
            summary.escaped_particles,
            out.display(),
            written(&out, summary.frames)
        );
    }
    Ok(false)
}

/// What a run wrote into `out`, as the closing line lists it: every file at the top, sorted,
/// and each folder with its count of files (`frames/` holds the `frames` frames).
fn written(out: &std::path::Path, frames: usize) -> String {
    let mut names: Vec<(String, Option<usize>)> = std::fs::read_dir(out)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let count = e
                .path()
                .is_dir()
                .then(|| std::fs::read_dir(e.path()).map_or(0, |d| d.flatten().count()));
            (name, count)
        })
        .collect();
    names.sort();
    names
        .iter()
        .map(|(name, count)| match count {
            Some(n) if name == "frames" => format!("{name}/ ({frames} frames, {n} files)"),
            Some(n) => format!("{name}/ ({n} files)"),
            None => name.clone(),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Says what the scene will cost before it is set up (memory beyond this machine's was
/// already refused by `Scene::validate`), and returns the estimate.
fn footprint(scene: &Scene, on_gpu: bool, quiet: bool) -> wgsph::footprint::Footprint {
    let threads = rayon::current_num_threads();
    let f = wgsph::footprint::Footprint::of(scene, threads);
    if !quiet {
        tell!(
            "wgsph: {}",
            f.describe(wgsph::footprint::available_memory(), on_gpu, threads)
        );
    }
    f
}

/// Refuses a CPU run estimated over an hour of wall time unless `yes`.
fn refuse_long(f: &wgsph::footprint::Footprint, origin: &str, yes: bool) -> wgsph::Result<()> {
    use wgsph::footprint::{duration, LONG_RUN};
    let threads = rayon::current_num_threads();
    if f.cpu_seconds > LONG_RUN && !yes {
        return Err(wgsph::Error::Scene {
            origin: origin.to_string(),
            message: format!(
                "the run is estimated at {} of wall time on the CPU path's {threads} threads ({} steps of {:.0} fluid particles): pass --yes to start it anyway, or use a larger particle_radius, a shorter time.end or the GPU path",
                duration(f.cpu_seconds),
                f.steps,
                f.fluid
            ),
        });
    }
    Ok(())
}
