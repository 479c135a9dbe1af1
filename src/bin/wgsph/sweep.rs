//! `wgsph sweep`: the grid as a plan of `wgsph run` commands, then either written for a
//! cluster (`--plan`), read back (`--collect`), or run here one after another and collected.

use std::path::{Path, PathBuf};

use wgsph::sweep::plan::{self, Plan, Slurm};
use wgsph::{Backend, Scene};

use crate::args::{BackendArg, SweepArgs};
use crate::backend_of;

pub(crate) fn sweep(args: SweepArgs) -> wgsph::Result<()> {
    if let Some(dir) = &args.collect {
        return collect(dir);
    }
    let mut scene = Scene::load(&args.scene)?;
    if let Some(t) = args.end_time {
        scene.time.end = t;
    } else if args.quick {
        scene.time.end = scene.time.end.min(0.3);
    }
    if let Some(r) = args.particle_radius {
        scene.physics.particle_radius = r;
    }
    scene.validate(&format!("{} (with command-line overrides)", scene.name))?;
    let backend = backend_of(args.backend);
    let machine = format!(
        "Measured with `wgsph sweep {}{}` on {} ({} CPU threads{}); each run's path and adapter are in runs/<id>/summary.json.",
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
    let program = std::env::current_exe()
        .map_err(|e| wgsph::Error::Unsupported(format!("cannot find the wgsph binary: {e}")))?;
    let backend_name = match args.backend {
        BackendArg::Auto => "auto",
        BackendArg::Gpu => "gpu",
        BackendArg::Cpu => "cpu",
    };
    let plan = Plan::new(
        &args.scene,
        &scene,
        args.quick,
        backend_name,
        args.adapter.adapter.clone(),
        machine,
        program,
    );
    let slurm = Slurm {
        partition: args.partition.clone(),
        time: args.time.clone(),
        gres: args
            .gres
            .clone()
            .or_else(|| matches!(args.backend, BackendArg::Gpu).then(|| "gpu:1".to_string())),
        cpus_per_task: args.cpus_per_task,
    };
    let dir = match (&args.plan, &args.out) {
        (Some(d), _) | (None, Some(d)) => d.clone(),
        (None, None) => PathBuf::from("out").join(format!("sweep-{}", scene.name)),
    };
    wgsph::sweep::check_dir(&dir, args.overwrite)?;
    let dir = std::fs::canonicalize(&dir).map_err(|e| wgsph::Error::io("cannot open", &dir, e))?;
    plan.write(&dir, &slurm)?;
    let n = plan.jobs.len();
    if args.plan.is_some() {
        let d = dir.display();
        say!(
            "Planned {n} runs of '{}' in {d}.\n  submit:  sbatch {d}/sweep.sbatch\n  or here: seq 0 {} | xargs -P 2 -n 1 sh {d}/task.sh\n  collect: wgsph sweep --collect {d}",
            scene.name,
            n - 1
        );
        return Ok(());
    }
    // In turn, here: each job's command as a task runs it, then its row.
    for job in &plan.jobs {
        run_task(&plan, &dir, job)?;
        match plan::row(&dir, &plan, job) {
            Ok(r) => tell!(
                "[{}/{n}] {} {} cfl {}: {:.2} s per simulated s, max compression {:.3} %, {:.2} iterations/step",
                job.task + 1,
                r.solver,
                r.setting,
                r.cfl,
                r.wall_per_sim_second,
                100.0 * r.density_error_max,
                r.iterations_mean
            ),
            Err(why) => tell!("[{}/{n}] {}: {why}", job.task + 1, job.id),
        }
    }
    collect(&dir)
}

/// Runs one job's command as `task.sh` would: its output appended to logs/<id>.log.
fn run_task(plan: &Plan, dir: &Path, job: &wgsph::sweep::plan::Job) -> wgsph::Result<()> {
    use std::io::Write as _;
    let log_path = dir.join("logs").join(format!("{}.log", job.id));
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(|e| wgsph::Error::io("cannot open", &log_path, e))?;
    let _ = writeln!(
        log,
        "== wgsph task {} ({}) started in the sweep",
        job.task, job.id
    );
    let err = log
        .try_clone()
        .map_err(|e| wgsph::Error::io("cannot open", &log_path, e))?;
    std::process::Command::new(&plan.program)
        .args(plan.args(dir, job))
        .stdout(log)
        .stderr(err)
        .status()
        .map_err(|e| {
            wgsph::Error::Unsupported(format!("cannot start {}: {e}", plan.program.display()))
        })?;
    Ok(())
}

/// Writes the report of the plan in `dir`, prints its table, and fails naming the missing runs.
fn collect(dir: &Path) -> wgsph::Result<()> {
    let c = plan::collect(dir)?;
    wgsph::sweep::write(dir, &c)?;
    say_raw!("{}", wgsph::sweep::markdown(&c.rows, c.plan.spacing));
    tell!(
        "{} of {} runs collected: sweep.csv, sweep.md{} are in {}",
        c.rows.len(),
        c.plan.jobs.len(),
        if c.rows.is_empty() {
            ""
        } else {
            " and speed_vs_error.png"
        },
        dir.display()
    );
    match plan::missing_error(&c) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
