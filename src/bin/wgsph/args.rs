//! The command line's arguments, one struct per command (clap).

use std::path::PathBuf;

use clap::ValueEnum;

#[derive(clap::Args)]
pub(crate) struct MeshArgs {
    /// The run folder (its summary.json and frames/frame_NNNNN.ply, .vtk or .bgeo).
    #[arg(default_value = "out/dam-break")]
    pub(crate) run: PathBuf,
    /// Frames to mesh: A..B (both included), A.., ..B or N (default: all).
    #[arg(long, value_parser = wgsph::mesh::parse_frames)]
    pub(crate) frames: Option<(usize, usize)>,
    /// Mesh file format.
    #[arg(long, value_enum, default_value = "obj")]
    pub(crate) format: wgsph::mesh::MeshFormat,
    /// Replace meshes an earlier `wgsph mesh` wrote.
    #[arg(long)]
    pub(crate) overwrite: bool,
    /// No progress bar.
    #[arg(long)]
    pub(crate) quiet: bool,
}

#[derive(clap::Args)]
pub(crate) struct PreviewArgs {
    /// A preset name or a scene TOML file.
    #[arg(default_value = "dam-break")]
    pub(crate) scene: String,
    /// The image to write (default: out/<scene>-preview.png).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Particle radius (m), overriding physics.particle_radius.
    #[arg(long)]
    pub(crate) particle_radius: Option<f64>,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Case {
    /// Lobovsky et al. 2014, H = 0.3 m: water levels H1–H4, pressure at 3 and 15 mm.
    Lobovsky,
}

#[derive(clap::Args)]
pub(crate) struct ValidateArgs {
    /// The case.
    #[arg(value_enum)]
    pub(crate) case: Case,
    /// Output folder (default: out/validate-<case>); the run goes into its `run/`.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Replace an earlier validation in a non-empty output folder.
    #[arg(long)]
    pub(crate) overwrite: bool,
    /// Particle radius (m), overriding the preset's 5 mm (10 mm runs in seconds).
    #[arg(long)]
    pub(crate) particle_radius: Option<f64>,
    /// A fixed time step (s) instead of the CFL step, for a convergence study in Δt.
    #[arg(long, value_name = "S")]
    pub(crate) dt: Option<f64>,
    #[arg(long, value_enum, default_value = "cpu")]
    pub(crate) backend: BackendArg,
}

#[derive(clap::Args)]
pub(crate) struct SweepArgs {
    /// A preset name or a scene TOML file.
    #[arg(default_value = "dam-break")]
    pub(crate) scene: String,
    /// The small grid (3 η × 2 CFL for IISPH, 3 speeds of sound for WCSPH), to 0.3 s at most.
    #[arg(long)]
    pub(crate) quick: bool,
    /// Simulated end time of every run (default: the scene's; with --quick at most 0.3 s).
    #[arg(long)]
    pub(crate) end_time: Option<f64>,
    /// Particle radius (m) of every run, overriding physics.particle_radius.
    #[arg(long)]
    pub(crate) particle_radius: Option<f64>,
    #[arg(long, value_enum, default_value = "cpu")]
    pub(crate) backend: BackendArg,
    /// Output folder (default: out/sweep-<scene>).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Replace an earlier sweep in a non-empty output folder.
    #[arg(long)]
    pub(crate) overwrite: bool,
}

#[derive(clap::Args)]
pub(crate) struct BenchArgs {
    /// A preset name or a scene TOML file.
    #[arg(default_value = "dam-break")]
    pub(crate) scene: String,
    /// Backends to time, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "auto")]
    pub(crate) backend: Vec<BackendArg>,
    /// Fluid particle counts to time, comma-separated (the radius is scaled to reach each);
    /// default: the scene as it is.
    #[arg(long, value_delimiter = ',')]
    pub(crate) particles: Vec<usize>,
    /// Timed steps per configuration.
    #[arg(long, default_value_t = 20)]
    pub(crate) steps: u64,
    /// Untimed steps first (pipelines warm, the flow starts moving).
    #[arg(long, default_value_t = 3)]
    pub(crate) warmup: u64,
    /// Run the scene untimed to this simulated time (s) first: a pour at its peak count.
    #[arg(long, default_value_t = 0.0)]
    pub(crate) from: f64,
    /// η, overriding solver.max_density_error.
    #[arg(long)]
    pub(crate) eta: Option<f64>,
    /// Exactly N Jacobi iterations per step (min = max = N), to compare cost per particle at
    /// equal work across sizes.
    #[arg(long)]
    pub(crate) iterations: Option<u32>,
    /// Rounds of `--steps` timed steps per configuration, the backends taking turns round by
    /// round (all simulations are set up and warmed up first): a host whose speed drifts then
    /// slows both paths alike, and the GPU / CPU ratio is reported round by round.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub(crate) rounds: u64,
    /// Print JSON rows instead of the table.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum BackendArg {
    /// A hardware GPU when one exists, else the CPU path (says which).
    Auto,
    /// The GPU path (WGSL on wgpu); an error when no adapter exists.
    Gpu,
    /// The CPU path (rayon).
    Cpu,
}

#[derive(clap::Args)]
pub(crate) struct RunArgs {
    /// A preset name (see `wgsph scenes`) or a path to a scene TOML file (default: dam-break).
    pub(crate) scene: Option<String>,
    /// Which path runs the step.
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) backend: BackendArg,
    /// Output folder (default: out/<scene name>).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Replace an earlier run in a non-empty output folder.
    #[arg(long)]
    pub(crate) overwrite: bool,
    /// Simulated end time (s), overriding time.end (with --resume: how far to continue).
    #[arg(long)]
    pub(crate) end_time: Option<f64>,
    /// Particle radius (m), overriding physics.particle_radius.
    #[arg(long)]
    pub(crate) particle_radius: Option<f64>,
    /// η, the target mean compression as a fraction (e.g. 0.001), overriding solver.max_density_error.
    #[arg(long)]
    pub(crate) eta: Option<f64>,
    /// CFL number, overriding time.cfl.
    #[arg(long)]
    pub(crate) cfl: Option<f64>,
    /// Frames per simulated second, overriding output.fps.
    #[arg(long)]
    pub(crate) fps: Option<f64>,
    /// Frame formats, comma-separated: ply, vtk, bgeo, png (overrides output.formats).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub(crate) format: Vec<wgsph::scene::Format>,
    /// Point attributes of PLY/VTK frames, comma-separated: velocity, density, pressure, id
    /// (overrides output.attributes).
    #[arg(long, value_delimiter = ',')]
    pub(crate) attributes: Vec<String>,
    /// Write a checkpoint every S simulated seconds (one is always written at the end and on Ctrl-C).
    #[arg(long, value_name = "S")]
    pub(crate) checkpoint_every: Option<f64>,
    /// Continue the run in DIR from its checkpoint (to --end-time, or the scene's end).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "out", "overwrite", "particle_radius", "eta", "cfl", "fps", "format", "attributes"])]
    pub(crate) resume: Option<PathBuf>,
    /// No progress output and no summary paragraph.
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Start a run estimated to take over an hour of wall time (without it such a run is
    /// refused, with the estimate).
    #[arg(long)]
    pub(crate) yes: bool,
}
