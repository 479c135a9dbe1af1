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
    /// The CFL number of the adaptive step, overriding the default 0.4 (`time.cfl`), for the
    /// same study with the step still adapting to the flow.
    #[arg(long)]
    pub(crate) cfl: Option<f64>,
    /// The crystal the particles start on, overriding the preset's (`physics.lattice`).
    #[arg(long, value_enum)]
    pub(crate) lattice: Option<wgsph::lattice::Lattice>,
    /// Particle shifting's strength A, overriding the preset's `solver.shifting` (0: off).
    #[arg(long, value_name = "A")]
    pub(crate) shifting: Option<f64>,
    /// Kinematic viscosity ν (m²/s), overriding the preset's inviscid 0 (`physics.viscosity`),
    /// for comparing with references that carry an artificial viscosity.
    #[arg(long, value_name = "NU", allow_hyphen_values = true)]
    pub(crate) viscosity: Option<f64>,
    /// The Smagorinsky constant C_s of an eddy viscosity (`physics.smagorinsky`; 0: off, 0.12
    /// the usual value).
    #[arg(long, value_name = "CS", allow_hyphen_values = true)]
    pub(crate) smagorinsky: Option<f64>,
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
    #[arg(long, conflicts_with = "plan")]
    pub(crate) out: Option<PathBuf>,
    /// Replace an earlier sweep (or plan) in a non-empty folder.
    #[arg(long)]
    pub(crate) overwrite: bool,
    /// Run nothing: write the grid into DIR as a plan (jobs.tsv, a Slurm array job
    /// sweep.sbatch, task.sh, README.txt) whose runs go into DIR/runs/<id>/.
    #[arg(long, value_name = "DIR")]
    pub(crate) plan: Option<PathBuf>,
    /// Read every finished run of the plan in DIR into its report (sweep.csv, sweep.md,
    /// speed_vs_error.png), naming the runs that are missing or failed, and why.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["plan", "out", "quick", "end_time", "particle_radius", "overwrite"])]
    pub(crate) collect: Option<PathBuf>,
    /// The plan's Slurm partition (default: the cluster's default).
    #[arg(long, requires = "plan")]
    pub(crate) partition: Option<String>,
    /// The plan's time limit per task (Slurm's forms, e.g. 2:00:00); a task cut by it
    /// resumes from its checkpoint when the plan is submitted again.
    #[arg(long, requires = "plan", default_value = "01:00:00")]
    pub(crate) time: String,
    /// The plan's generic resources per task, e.g. gpu:1 (default: gpu:1 with --backend gpu).
    #[arg(long, requires = "plan")]
    pub(crate) gres: Option<String>,
    /// The plan's CPUs per task (the CPU path's threads).
    #[arg(long, requires = "plan", default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..))]
    pub(crate) cpus_per_task: u32,
    #[command(flatten)]
    pub(crate) adapter: AdapterArg,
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
    #[command(flatten)]
    pub(crate) adapter: AdapterArg,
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
    /// The pressure model, overriding solver.method.
    #[arg(long, value_enum)]
    pub(crate) method: Option<wgsph::scene::Method>,
    /// The crystal the particles start on, overriding physics.lattice.
    #[arg(long, value_enum)]
    pub(crate) lattice: Option<wgsph::lattice::Lattice>,
    /// η, the target mean compression as a fraction (e.g. 0.001), overriding solver.max_density_error.
    #[arg(long)]
    pub(crate) eta: Option<f64>,
    /// WCSPH's speed of sound (m/s), overriding solver.speed_of_sound (and clearing solver.stiffness).
    #[arg(long, value_name = "M/S")]
    pub(crate) speed_of_sound: Option<f64>,
    /// CFL number, overriding time.cfl.
    #[arg(long)]
    pub(crate) cfl: Option<f64>,
    /// Frames per simulated second, overriding output.fps.
    #[arg(long)]
    pub(crate) fps: Option<f64>,
    /// Frame formats, comma-separated: ply, vtk, bgeo, png (overrides output.formats).
    #[arg(long, value_delimiter = ',', value_enum, conflicts_with = "no_frames")]
    pub(crate) format: Vec<wgsph::scene::Format>,
    /// Write no frame files (stats.csv, summary.json and the checkpoint only).
    #[arg(long)]
    pub(crate) no_frames: bool,
    /// Point attributes of PLY/VTK frames, comma-separated: velocity, density, pressure, id
    /// (overrides output.attributes).
    #[arg(long, value_delimiter = ',')]
    pub(crate) attributes: Vec<String>,
    /// Write a checkpoint every S simulated seconds (one is always written at the end and on Ctrl-C).
    #[arg(long, value_name = "S")]
    pub(crate) checkpoint_every: Option<f64>,
    /// Continue the run in DIR from its checkpoint (to --end-time, or the scene's end).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "out", "overwrite", "particle_radius", "method", "lattice", "eta", "speed_of_sound", "cfl", "fps", "format", "no_frames", "attributes", "continue_run"])]
    pub(crate) resume: Option<PathBuf>,
    /// When the output folder already holds this run: do nothing if it finished, resume it
    /// from its checkpoint if it was cut, start it afresh if it was cut before one (a job
    /// array's task can be resubmitted as it is). A folder holding another run is refused.
    #[arg(long = "continue", id = "continue_run", conflicts_with = "overwrite")]
    pub(crate) continue_run: bool,
    /// No progress output and no summary paragraph.
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Start a run estimated to take over an hour of wall time (without it such a run is
    /// refused, with the estimate).
    #[arg(long)]
    pub(crate) yes: bool,
    #[command(flatten)]
    pub(crate) adapter: AdapterArg,
}

impl RunArgs {
    /// The scene settings the flags override.
    pub(crate) fn overrides(&self) -> wgsph::scene::Overrides {
        wgsph::scene::Overrides {
            end_time: self.end_time,
            particle_radius: self.particle_radius,
            method: self.method,
            lattice: self.lattice,
            eta: self.eta,
            speed_of_sound: self.speed_of_sound,
            cfl: self.cfl,
            fps: self.fps,
            formats: if self.no_frames {
                Some(Vec::new())
            } else {
                (!self.format.is_empty()).then(|| self.format.clone())
            },
            attributes: (!self.attributes.is_empty()).then(|| self.attributes.clone()),
        }
    }
}

/// `--adapter`, shared by the commands that can run on the GPU.
#[derive(clap::Args, Clone, Default)]
pub(crate) struct AdapterArg {
    /// The GPU adapter: its index in wgsph's list or a part of its name (default: the one the
    /// scheduler's CUDA_VISIBLE_DEVICES or Slurm's GPU variables name, else the
    /// high-performance one; see docs/method.md#choosing-the-adapter).
    #[arg(long, value_name = "N|NAME")]
    pub(crate) adapter: Option<String>,
}
