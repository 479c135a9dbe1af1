//! The `wgsph` command line: `run` (or resume) a scene headless and export frames, `bench` it,
//! list the built-in `scenes`. Errors become one line on stderr and a non-zero exit.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand, ValueEnum};

use wgsph::export::RunFolder;
use wgsph::scene::PRESETS;
use wgsph::simulation::RunOptions;
use wgsph::{Backend, Scene, Simulation};

#[derive(Parser)]
#[command(
    name = "wgsph",
    version,
    about = "Incompressible SPH (IISPH) fluid simulator"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scene headless and write frames, stats.csv and summary.json.
    Run(RunArgs),
    /// List the built-in scenes.
    Scenes,
    /// Time IISPH steps of a scene on one or more backends and print a table.
    Bench(BenchArgs),
    /// Local (WCSPH) against global (IISPH) pressure: a grid of runs, speed against error.
    Sweep(SweepArgs),
    /// Run a validation case and compare it with the experiment (validation.csv, .md, .png).
    Validate(ValidateArgs),
    /// Surface meshes of a run's frames (splashsurf_lib), into the run's meshes/.
    Mesh(MeshArgs),
}

#[derive(clap::Args)]
struct MeshArgs {
    /// The run folder (its summary.json and frames/frame_NNNNN.ply).
    #[arg(default_value = "out/dam-break")]
    run: PathBuf,
    /// Frames to mesh: A..B (both included), A.., ..B or N (default: all).
    #[arg(long, value_parser = wgsph::mesh::parse_frames)]
    frames: Option<(usize, usize)>,
    /// Mesh file format.
    #[arg(long, value_enum, default_value = "obj")]
    format: wgsph::mesh::MeshFormat,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum Case {
    /// Lobovsky et al. 2014, H = 0.3 m: water levels H1–H4, pressure at 3 and 15 mm.
    Lobovsky,
}

#[derive(clap::Args)]
struct ValidateArgs {
    /// The case.
    #[arg(value_enum)]
    case: Case,
    /// Output folder (default: out/validate-<case>); the run goes into its `run/`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an earlier validation in a non-empty output folder.
    #[arg(long)]
    overwrite: bool,
    /// Particle radius (m), overriding the preset's 5 mm (10 mm runs in seconds).
    #[arg(long)]
    particle_radius: Option<f64>,
    #[arg(long, value_enum, default_value = "cpu")]
    backend: BackendArg,
}

#[derive(clap::Args)]
struct SweepArgs {
    /// A preset name or a scene TOML file.
    #[arg(default_value = "dam-break")]
    scene: String,
    /// The small grid (3 η × 2 CFL for IISPH, 3 speeds of sound for WCSPH), to 0.3 s at most.
    #[arg(long)]
    quick: bool,
    /// Simulated end time of every run (default: the scene's; with --quick at most 0.3 s).
    #[arg(long)]
    end_time: Option<f64>,
    #[arg(long, value_enum, default_value = "cpu")]
    backend: BackendArg,
    /// Output folder (default: out/sweep-<scene>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an earlier sweep in a non-empty output folder.
    #[arg(long)]
    overwrite: bool,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// A preset name or a scene TOML file.
    #[arg(default_value = "dam-break")]
    scene: String,
    /// Backends to time, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "auto")]
    backend: Vec<BackendArg>,
    /// Fluid particle counts to time, comma-separated (the radius is scaled to reach each);
    /// default: the scene as it is.
    #[arg(long, value_delimiter = ',')]
    particles: Vec<usize>,
    /// Timed steps per configuration.
    #[arg(long, default_value_t = 20)]
    steps: u64,
    /// Untimed steps first (pipelines warm, the flow starts moving).
    #[arg(long, default_value_t = 3)]
    warmup: u64,
    /// η, overriding solver.max_density_error.
    #[arg(long)]
    eta: Option<f64>,
    /// Exactly N Jacobi iterations per step (min = max = N), to compare cost per particle at
    /// equal work across sizes.
    #[arg(long)]
    iterations: Option<u32>,
    /// Rounds of `--steps` timed steps per configuration, the backends taking turns round by
    /// round (all simulations are set up and warmed up first): a host whose speed drifts then
    /// slows both paths alike, and the GPU / CPU ratio is reported round by round.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    rounds: u64,
    /// Print JSON rows instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum BackendArg {
    /// A hardware GPU when one exists, else the CPU path (says which).
    Auto,
    /// The GPU path (WGSL on wgpu); an error when no adapter exists.
    Gpu,
    /// The CPU path (rayon).
    Cpu,
}

#[derive(clap::Args)]
struct RunArgs {
    /// A preset name (see `wgsph scenes`) or a path to a scene TOML file (default: dam-break).
    scene: Option<String>,
    /// Which path runs the step.
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
    /// Output folder (default: out/<scene name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an earlier run in a non-empty output folder.
    #[arg(long)]
    overwrite: bool,
    /// Simulated end time (s), overriding time.end (with --resume: how far to continue).
    #[arg(long)]
    end_time: Option<f64>,
    /// Particle radius (m), overriding physics.particle_radius.
    #[arg(long)]
    particle_radius: Option<f64>,
    /// η, the target mean compression as a fraction (e.g. 0.001), overriding solver.max_density_error.
    #[arg(long)]
    eta: Option<f64>,
    /// CFL number, overriding time.cfl.
    #[arg(long)]
    cfl: Option<f64>,
    /// Frames per simulated second, overriding output.fps.
    #[arg(long)]
    fps: Option<f64>,
    /// Frame formats, comma-separated: ply, vtk, bgeo, png (overrides output.formats).
    #[arg(long, value_delimiter = ',', value_enum)]
    format: Vec<wgsph::scene::Format>,
    /// Point attributes of PLY/VTK frames, comma-separated: velocity, density, pressure, id
    /// (overrides output.attributes).
    #[arg(long, value_delimiter = ',')]
    attributes: Vec<String>,
    /// Write a checkpoint every S simulated seconds (one is always written at the end and on Ctrl-C).
    #[arg(long, value_name = "S")]
    checkpoint_every: Option<f64>,
    /// Continue the run in DIR from its checkpoint (to --end-time, or the scene's end).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "out", "overwrite", "particle_radius", "eta", "cfl", "fps", "format", "attributes"])]
    resume: Option<PathBuf>,
    /// No progress output and no summary paragraph.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // With no subcommand, `wgsph` runs the default scene with default options.
    let command = cli.command.unwrap_or_else(|| {
        Cli::parse_from(["wgsph", "run"])
            .command
            .expect("`run` parses")
    });
    let result = match command {
        Command::Run(args) => match run(args) {
            Ok(true) => return ExitCode::from(130),
            Ok(false) => Ok(()),
            Err(e) => Err(e),
        },
        Command::Bench(args) => bench(args),
        Command::Sweep(args) => sweep(args),
        Command::Validate(args) => validate(args),
        Command::Mesh(args) => mesh(args),
        Command::Scenes => {
            for p in PRESETS {
                println!("{:<18} {}", p.name, p.description);
            }
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn backend_of(b: BackendArg) -> Backend {
    match b {
        BackendArg::Cpu => Backend::Cpu,
        BackendArg::Gpu => Backend::Gpu,
        BackendArg::Auto => Backend::Auto,
    }
}

fn mesh(args: MeshArgs) -> wgsph::Result<()> {
    let frames = wgsph::mesh::ply_frames(&args.run);
    let count = frames
        .iter()
        .filter(|f| args.frames.is_none_or(|(a, b)| (a..=b).contains(*f)))
        .count();
    let show = std::io::stderr().is_terminal() && !args.quiet;
    let bar = indicatif::ProgressBar::new(count as u64);
    if show {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:30.cyan/blue} {pos}/{len} frames [{elapsed_precise}, ~{eta} left]",
            )
            .expect("valid template"),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let made = wgsph::mesh::mesh_run(&args.run, args.frames, args.format, None, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let triangles: usize = made.iter().map(|m| m.triangles).sum();
    eprintln!(
        "wgsph: {} meshes ({} triangles in all) in {}",
        made.len(),
        triangles,
        args.run.join("meshes").display()
    );
    Ok(())
}

fn validate(args: ValidateArgs) -> wgsph::Result<()> {
    let Case::Lobovsky = args.case;
    let mut scene = Scene::load("lobovsky")?;
    if let Some(r) = args.particle_radius {
        scene.physics.particle_radius = r;
    }
    scene.validate("lobovsky (with command-line overrides)")?;
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join("validate-lobovsky"));
    let root = RunFolder::create(&out, args.overwrite)?;
    let folder = RunFolder::create(&root.root.join("run"), false)?;
    let r = scene.physics.particle_radius;
    let mut sim = Simulation::new(scene, backend_of(args.backend))?;
    eprintln!(
        "wgsph: validating against Lobovsky et al. 2014: {} fluid particles, r = {r} m, to t = {} s",
        sim.solver.fluid_count(),
        sim.scene.time.end
    );
    let summary = sim.run(Some(&folder), &mut |_| {})?;
    let probes = folder.root.join("probes.csv");
    let text = std::fs::read_to_string(&probes).map_err(|e| wgsph::Error::Output {
        path: probes.clone(),
        message: e.to_string(),
    })?;
    let (rows, traces) = wgsph::validate::compare(&text)?;
    let note = format!(
        "`wgsph validate lobovsky` at r = {r} m on the {} path: {} fluid particles, {} steps, {:.1} wall seconds.",
        summary.backend, summary.fluid_particles, summary.steps, summary.wall_seconds
    );
    wgsph::validate::write(&root.root, &rows, &traces, &note)?;
    for row in &rows {
        println!(
            "{:<3} {:<60} simulation {:>8.4}  experiment {:>8.4}  difference {:+.4}{}",
            row.probe,
            row.metric,
            row.simulation,
            row.experiment,
            row.difference,
            match row.passes() {
                Some(true) => "  pass",
                Some(false) => "  FAIL",
                None => "",
            }
        );
    }
    eprintln!(
        "validation.csv, validation.md and validation.png are in {}",
        root.root.display()
    );
    Ok(())
}

fn sweep(args: SweepArgs) -> wgsph::Result<()> {
    let mut scene = Scene::load(&args.scene)?;
    if let Some(t) = args.end_time {
        scene.time.end = t;
    } else if args.quick {
        scene.time.end = scene.time.end.min(0.3);
    }
    scene.validate(&scene.name.clone())?;
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(format!("sweep-{}", scene.name)));
    wgsph::sweep::check_dir(&out, args.overwrite)?;
    let backend = backend_of(args.backend);
    let rows = wgsph::sweep::sweep(&scene, backend, args.quick, &mut |k, n, r| {
        eprintln!(
            "[{k}/{n}] {} {} cfl {}: {:.2} s per simulated s, max compression {:.3} %, {:.2} iterations/step",
            r.solver,
            r.setting,
            r.cfl,
            r.wall_per_sim_second,
            100.0 * r.density_error_max,
            r.iterations_mean
        );
    })?;
    let machine = format!(
        "Measured with `wgsph sweep {}{}` on {} ({} CPU threads{}).",
        args.scene,
        if args.quick { " --quick" } else { "" },
        std::env::consts::ARCH,
        rayon::current_num_threads(),
        if backend == Backend::Cpu {
            ", CPU path"
        } else {
            ""
        }
    );
    wgsph::sweep::write(&out, &rows, &scene, &machine)?;
    print!(
        "{}",
        wgsph::sweep::markdown(&rows, 2.0 * scene.physics.particle_radius)
    );
    eprintln!(
        "sweep.csv, sweep.md and speed_vs_error.png are in {}",
        out.display()
    );
    Ok(())
}

fn bench(args: BenchArgs) -> wgsph::Result<()> {
    let mut scene = Scene::load(&args.scene)?;
    if let Some(eta) = args.eta {
        scene.solver.max_density_error = eta;
    }
    if let Some(n) = args.iterations {
        scene.solver.min_iterations = n;
        scene.solver.max_iterations = n;
    }
    scene.validate(&scene.name.clone())?;
    let sizes: Vec<Option<usize>> = if args.particles.is_empty() {
        vec![None]
    } else {
        args.particles.iter().map(|&n| Some(n)).collect()
    };
    let mut rows = Vec::new();
    for size in sizes {
        let mut s = scene.clone();
        if let Some(n) = size {
            s.physics.particle_radius = wgsph::bench::radius_for(&scene, n);
        }
        let mut timed = Vec::new();
        for &b in &args.backend {
            timed.push(wgsph::bench::Timed::new(&s, backend_of(b), args.warmup)?);
        }
        for _ in 0..args.rounds {
            for t in &mut timed {
                t.round(args.steps)?;
            }
        }
        for t in timed {
            let row = t.finish()?;
            if args.json {
                println!("{}", serde_json::to_string(&row).expect("row serialises"));
            } else {
                eprintln!(
                    "{} on {}: {} particles, {:.2} ms/step",
                    row.backend, row.device, row.fluid_particles, row.ms_per_step
                );
            }
            rows.push(row);
        }
    }
    if !args.json {
        println!(
            "scene '{}', eta {} %, {} timed steps after {} warm-up steps{}\n",
            scene.name,
            100.0 * scene.solver.max_density_error,
            args.steps * args.rounds,
            args.warmup,
            if args.rounds > 1 {
                format!(
                    ", in {} rounds of {} taken in turn",
                    args.rounds, args.steps
                )
            } else {
                String::new()
            }
        );
        print!("{}", wgsph::bench::table(&rows));
        print!("{}", wgsph::bench::ratio_lines(&rows));
        print!("{}", wgsph::bench::stage_table(&rows));
    }
    Ok(())
}

/// Set by Ctrl-C: the run finishes its step, writes a checkpoint and stops.
static INTERRUPT: AtomicBool = AtomicBool::new(false);

/// Runs or resumes a scene; Ok(true) when interrupted.
fn run(args: RunArgs) -> wgsph::Result<bool> {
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
        if let Some(t) = args.end_time {
            scene.time.end = t;
        }
        if let Some(r) = args.particle_radius {
            scene.physics.particle_radius = r;
        }
        if let Some(eta) = args.eta {
            scene.solver.max_density_error = eta;
        }
        if let Some(c) = args.cfl {
            scene.time.cfl = c;
        }
        if let Some(f) = args.fps {
            scene.output.fps = f;
        }
        if !args.format.is_empty() {
            scene.output.formats = args.format.clone();
        }
        if !args.attributes.is_empty() {
            scene.output.attributes = args.attributes.clone();
        }
        let origin = format!("{} (with command-line overrides)", scene.name);
        scene.validate(&origin)?;
        let sim = Simulation::new(scene, backend)?;
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&sim.scene.name));
        let folder = RunFolder::create(&out, args.overwrite)?;
        (sim, folder, None)
    };
    let out = folder.root.clone();
    for w in &sim.warnings {
        eprintln!("warning: {w}");
    }
    if let (Some(note), false) = (&sim.backend_note, quiet) {
        eprintln!("note: {note}");
    }
    if !quiet {
        eprintln!(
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
        eprintln!("\nwgsph: stopping after this step (Ctrl-C again to quit at once) ...");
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
            eprintln!("{line} | {:.0} s left", p.eta_seconds);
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
        eprintln!(
            "warning: {} steps wanted a CFL time step below time.dt_min = {} s and were clamped to it; \
             the flow is faster than the scene expects (lower time.dt_min or check for a blow-up)",
            summary.dt_min_clamps, sim.scene.time.dt_min
        );
    }
    if summary.iteration_cap_hits > 0 && summary.solver == "iisph" {
        eprintln!(
            "warning: {} steps stopped at solver.max_iterations = {} before meeting η (see stats.csv)",
            summary.iteration_cap_hits, sim.scene.solver.max_iterations
        );
    }
    if summary.escaped_particles > 0 {
        eprintln!(
            "warning: {} times a particle left the domain and was put back inside (counted in stats.csv `escaped`)",
            summary.escaped_particles
        );
    }
    if summary.interrupted {
        eprintln!(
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
        println!(
            "Simulated {:.3} s of '{}' in {:.1} s of wall time on the {} path: {} steps (mean Δt {:.2} ms), \
             {solver}, mean density error {:.4} % (largest single particle {:.2} %), {} wall contacts \
             (deepest overshoot stopped {:.3} spacings), {} escaped particles. {} frames, stats.csv, plots.png and summary.json are in {}.",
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
            summary.frames,
            out.display()
        );
    }
    Ok(false)
}
