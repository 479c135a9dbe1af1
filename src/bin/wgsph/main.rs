//! The `wgsph` command line: `run` (or resume) a scene headless and export frames, `bench` it,
//! `sweep` it, `validate` it, `mesh` a run's frames, list the built-in `scenes`. Errors become
//! one line on stderr and a non-zero exit.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use wgsph::scene::PRESETS;
use wgsph::Backend;

/// `println!` that never panics: a closed pipe (`wgsph run | head`) must neither stop a run
/// nor cost its outputs, so a line that cannot be written is dropped.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `print!` that never panics (see `say!`).
macro_rules! say_raw {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

/// `eprintln!` that never panics (see `say!`).
macro_rules! tell {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

mod args;
mod run;
mod sweep;
mod tools;

use args::*;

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
    /// Set a scene up without simulating: its counts, memory and time estimate, and frame 0
    /// with its probes drawn (preview.png).
    Preview(PreviewArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // With no subcommand, `wgsph` runs the default scene with default options.
    let command = cli.command.unwrap_or_else(|| {
        Cli::parse_from(["wgsph", "run"])
            .command
            .expect("`run` parses")
    });
    // `--adapter` reaches the GPU context through the variable it reads first.
    let (adapter, cpu_only) = match &command {
        Command::Run(a) => (
            a.adapter.adapter.clone(),
            matches!(a.backend, BackendArg::Cpu),
        ),
        Command::Bench(a) => (
            a.adapter.adapter.clone(),
            a.backend.iter().all(|b| matches!(b, BackendArg::Cpu)),
        ),
        Command::Sweep(a) => (
            a.adapter.adapter.clone(),
            matches!(a.backend, BackendArg::Cpu),
        ),
        _ => (None, false),
    };
    if let (Some(a), true) = (&adapter, cpu_only) {
        tell!("error: --adapter {a} picks a GPU adapter, but --backend cpu runs no GPU: pass --backend gpu (or auto), or leave --adapter out");
        return ExitCode::FAILURE;
    }
    if let Some(a) = adapter {
        // Before any thread starts: nothing else reads the environment yet.
        std::env::set_var("WGSPH_ADAPTER", a);
    }
    let result = match command {
        Command::Run(args) => match run::run(args) {
            Ok(true) => return ExitCode::from(130),
            Ok(false) => Ok(()),
            Err(e) => Err(e),
        },
        Command::Bench(args) => tools::bench(args),
        Command::Preview(args) => tools::preview(args),
        Command::Sweep(args) => sweep::sweep(args),
        Command::Validate(args) => tools::validate(args),
        Command::Mesh(args) => tools::mesh(args),
        Command::Scenes => {
            for p in PRESETS {
                say!("{:<18} {}", p.name, p.description);
            }
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tell!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The library's backend for a `--backend` value.
pub(crate) fn backend_of(b: BackendArg) -> Backend {
    match b {
        BackendArg::Cpu => Backend::Cpu,
        BackendArg::Gpu => Backend::Gpu,
        BackendArg::Auto => Backend::Auto,
    }
}
