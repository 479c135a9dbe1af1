//! A sweep as a plan: one `wgsph run` command per grid point, written into a folder with a
//! Slurm array job and a task script, so that the runs can go to a cluster (or any runner)
//! and be collected into the same report. The in-process sweep writes the same plan and runs
//! its commands one after another, so there is one path from grid to report.
//!
//! A plan's folder: `plan.json` (what `collect` reads), `jobs.tsv` (task, id, command),
//! `task.sh K` (runs line K, its output appended to `logs/<id>.log`), `sweep.sbatch` (the
//! array job), `README.txt`, and each run in `runs/<id>/`. Every command runs with
//! `--continue`: a task whose run finished does nothing, one cut after a checkpoint resumes.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{grid, SweepRow};
use crate::error::{Error, Result};
use crate::export::write_atomic;
use crate::scene::{Method, Overrides, Scene};

/// The plan's description, read back by `collect`.
pub const PLAN_FILE: &str = "plan.json";

/// One run of the plan.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Job {
    /// The array task index (0-based, the line of `jobs.tsv` after its header).
    pub task: usize,
    /// The run's folder name under `runs/` and its log's name under `logs/`.
    pub id: String,
    /// "iisph" or "wcsph".
    pub solver: String,
    /// "eta=0.001" or "c=24.3".
    pub setting: String,
    /// η (IISPH) or c in m/s (WCSPH).
    pub value: f64,
    pub cfl: f64,
    /// What the run changes in the scene.
    pub overrides: Overrides,
}

/// A sweep's runs and how to start each.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Plan {
    /// The scene as `wgsph run` takes it: a preset's name or a scene file's absolute path.
    pub scene: String,
    pub scene_name: String,
    /// Simulated end time of every run (s).
    pub end_time: f64,
    /// Particle spacing (m), for the report's deviation in spacings.
    pub spacing: f64,
    /// The report's line on how the sweep was made.
    pub machine: String,
    /// `--backend` of every run.
    pub backend: String,
    /// `--adapter` of every run; without it each task picks from the scheduler's variables.
    pub adapter: Option<String>,
    /// Simulated seconds between a run's checkpoints (a cut run resumes from the last).
    pub checkpoint_every: f64,
    /// The `wgsph` binary the commands call.
    pub program: PathBuf,
    pub jobs: Vec<Job>,
}

/// The array job's resources.
#[derive(Clone, Debug)]
pub struct Slurm {
    pub partition: Option<String>,
    /// `--time` of each task (Slurm's D-HH:MM:SS forms).
    pub time: String,
    pub gres: Option<String>,
    pub cpus_per_task: u32,
}

impl Default for Slurm {
    fn default() -> Slurm {
        Slurm {
            partition: None,
            time: "01:00:00".into(),
            gres: None,
            cpus_per_task: 4,
        }
    }
}

/// A shell word: as it is when it is safe, else in single quotes.
fn quote(word: &str) -> String {
    let safe = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if safe {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

impl Plan {
    /// The grid over `scene` (its end time and radius as the sweep runs them): IISPH's η × CFL
    /// and WCSPH's c × CFL, each run writing no frames (its stats, summary and checkpoint
    /// only) and stepping to the end as the in-process sweep always did (fps = 1 / end).
    pub fn new(
        spec: &str,
        scene: &Scene,
        quick: bool,
        backend: &str,
        adapter: Option<String>,
        machine: String,
        program: PathBuf,
    ) -> Plan {
        let v_ref = scene.drop_speed().max(0.01);
        let end = scene.time.end;
        let jobs = grid(quick)
            .into_iter()
            .enumerate()
            .map(|(task, c)| {
                let iisph = c.solver == "iisph";
                let value = if iisph { c.value } else { c.value * v_ref };
                let setting = if iisph {
                    format!("eta={value}")
                } else {
                    format!("c={value:.1}")
                };
                let overrides = Overrides {
                    end_time: Some(end),
                    particle_radius: Some(scene.physics.particle_radius),
                    method: Some(if iisph { Method::Iisph } else { Method::Wcsph }),
                    eta: iisph.then_some(value),
                    speed_of_sound: (!iisph).then_some(value),
                    cfl: Some(c.cfl),
                    fps: Some(1.0 / end),
                    formats: Some(Vec::new()),
                    attributes: None,
                    lattice: None,
                };
                Job {
                    task,
                    id: format!(
                        "{task:03}-{}-{}-cfl{}",
                        c.solver,
                        setting.replace('=', ""),
                        c.cfl
                    ),
                    solver: c.solver.into(),
                    setting,
                    value,
                    cfl: c.cfl,
                    overrides,
                }
            })
            .collect();
        let scene_arg = match std::fs::canonicalize(spec) {
            Ok(p) if p.is_file() => p.to_string_lossy().into_owned(),
            _ => spec.to_string(),
        };
        Plan {
            scene: scene_arg,
            scene_name: scene.name.clone(),
            end_time: end,
            spacing: scene.spacing(),
            machine,
            backend: backend.into(),
            adapter,
            checkpoint_every: end / 10.0,
            program,
            jobs,
        }
    }

    /// The folder a job's run writes into.
    pub fn run_dir(dir: &Path, job: &Job) -> PathBuf {
        dir.join("runs").join(&job.id)
    }

    /// The job's `wgsph run` arguments (after the program), its run folder in `dir`.
    pub fn args(&self, dir: &Path, job: &Job) -> Vec<String> {
        let mut a = vec![
            "run".to_string(),
            self.scene.clone(),
            "--out".into(),
            Plan::run_dir(dir, job).to_string_lossy().into_owned(),
            "--continue".into(),
            "--backend".into(),
            self.backend.clone(),
            "--checkpoint-every".into(),
            format!("{}", self.checkpoint_every),
        ];
        if let Some(ad) = &self.adapter {
            a.push("--adapter".into());
            a.push(ad.clone());
        }
        a.extend(job.overrides.to_args());
        a
    }

    /// The job's command line, quoted for a POSIX shell.
    pub fn command(&self, dir: &Path, job: &Job) -> String {
        std::iter::once(self.program.to_string_lossy().into_owned())
            .chain(self.args(dir, job))
            .map(|w| quote(&w))
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// Writes the plan's files into `dir` (an absolute, existing folder) and its `logs/` and
    /// `runs/` folders.
    pub fn write(&self, dir: &Path, slurm: &Slurm) -> Result<()> {
        for sub in ["logs", "runs"] {
            let p = dir.join(sub);
            std::fs::create_dir_all(&p).map_err(|e| Error::io("cannot create", &p, e))?;
        }
        let json = serde_json::to_string_pretty(self).expect("a plan serialises");
        write_atomic(&dir.join(PLAN_FILE), json.as_bytes())?;
        let mut tsv = String::from("task\tid\tcommand\n");
        for j in &self.jobs {
            tsv += &format!("{}\t{}\t{}\n", j.task, j.id, self.command(dir, j));
        }
        write_atomic(&dir.join("jobs.tsv"), tsv.as_bytes())?;
        let task = dir.join("task.sh");
        write_atomic(&task, TASK_SCRIPT.as_bytes())?;
        executable(&task)?;
        let n = self.jobs.len();
        let d = quote(&dir.to_string_lossy());
        let mut sb = format!(
            "#!/bin/sh\n#SBATCH --job-name=wgsph-sweep-{}\n#SBATCH --array=0-{}\n#SBATCH --time={}\n#SBATCH --cpus-per-task={}\n",
            self.scene_name,
            n.saturating_sub(1),
            slurm.time,
            slurm.cpus_per_task
        );
        if let Some(p) = &slurm.partition {
            sb += &format!("#SBATCH --partition={p}\n");
        }
        if let Some(g) = &slurm.gres {
            sb += &format!("#SBATCH --gres={g}\n");
        }
        sb += &format!(
            "#SBATCH --output={}/logs/slurm-%A_%a.out\n\
             # A minute before --time runs out the task is asked to stop (SIGTERM): it writes a\n\
             # checkpoint, and submitting this file again resumes it; finished runs do nothing.\n\
             #SBATCH --signal=B:TERM@60\n\
             export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-{}}}\"\n\
             exec sh {d}/task.sh \"$SLURM_ARRAY_TASK_ID\"\n",
            dir.to_string_lossy(),
            slurm.cpus_per_task
        );
        write_atomic(&dir.join("sweep.sbatch"), sb.as_bytes())?;
        let readme = format!(
            "A sweep of '{scene}' to t = {end} s: {n} runs, planned by `wgsph sweep --plan`.\n\n\
             Submit the array job (each task runs one line of jobs.tsv into runs/<id>/):\n\n    sbatch {d}/sweep.sbatch\n\n\
             Or run the tasks here, two at a time:\n\n    seq 0 {last} | xargs -P 2 -n 1 sh {d}/task.sh\n\n\
             Collect the finished runs into sweep.csv, sweep.md and speed_vs_error.png (it names\n\
             the runs that are missing or failed, and why):\n\n    wgsph sweep --collect {d}\n\n\
             Submitting again redoes only what did not finish: a finished run does nothing, a run cut\n\
             by a time limit resumes from its checkpoint. Each task's output is in logs/<id>.log.\n",
            scene = self.scene_name,
            end = self.end_time,
            last = n.saturating_sub(1),
        );
        write_atomic(&dir.join("README.txt"), readme.as_bytes())
    }

    /// Reads the plan in `dir`.
    pub fn read(dir: &Path) -> Result<Plan> {
        let path = dir.join(PLAN_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| Error::Output {
            path: path.clone(),
            message: format!(
                "cannot be read ({e}): --collect needs a folder `wgsph sweep --plan` wrote"
            ),
        })?;
        serde_json::from_str(&text).map_err(|e| Error::Output {
            path,
            message: format!("is not a sweep plan ({e})"),
        })
    }
}

/// `task.sh K`: runs task K (line K of jobs.tsv after its header) with its output appended to
/// logs/<id>.log, under a line that marks the attempt; the task's exit status is the run's.
const TASK_SCRIPT: &str = r#"#!/bin/sh
# Runs one task of this sweep's plan: sh task.sh K (K defaults to $SLURM_ARRAY_TASK_ID).
set -u
k="${1:-${SLURM_ARRAY_TASK_ID:-}}"
here="$(cd "$(dirname "$0")" && pwd)"
if [ -z "$k" ]; then
  echo "task.sh: give the task index (0 to the last line of $here/jobs.tsv less one)" >&2
  exit 2
fi
line="$(awk -F '\t' -v k="$k" 'NR > 1 && $1 == k' "$here/jobs.tsv")"
if [ -z "$line" ]; then
  echo "task.sh: task $k is not in $here/jobs.tsv" >&2
  exit 2
fi
id="$(printf '%s\n' "$line" | cut -f 2)"
command="$(printf '%s\n' "$line" | cut -f 3-)"
mkdir -p "$here/logs"
exec >> "$here/logs/$id.log" 2>&1
echo "== wgsph task $k ($id) started $(date -u '+%Y-%m-%dT%H:%M:%SZ') on $(hostname)"
eval "exec $command"
"#;

#[cfg(unix)]
fn executable(path: &Path) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
        .map_err(|e| Error::io("cannot make executable", path, e))
}

#[cfg(not(unix))]
fn executable(_: &Path) -> Result<()> {
    Ok(())
}

/// A collected plan: the finished runs' rows (in plan order) and the missing ones.
pub struct Collected {
    pub plan: Plan,
    pub rows: Vec<SweepRow>,
    /// Each run that did not finish: its id and why, from its folder and its log.
    pub missing: Vec<(String, String)>,
}

/// The row of one job's finished run in `dir`, or why it has none.
pub fn row(dir: &Path, plan: &Plan, job: &Job) -> std::result::Result<SweepRow, String> {
    super::collect::row(dir, plan, job)
}

/// Reads every run of the plan in `dir`.
pub fn collect(dir: &Path) -> Result<Collected> {
    let plan = Plan::read(dir)?;
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    for job in &plan.jobs {
        match row(dir, &plan, job) {
            Ok(r) => rows.push(r),
            Err(why) => missing.push((job.id.clone(), why)),
        }
    }
    super::finish(&mut rows);
    Ok(Collected {
        plan,
        rows,
        missing,
    })
}

/// The error a collect with missing runs ends in, after the report is written.
pub fn missing_error(c: &Collected) -> Option<Error> {
    (!c.missing.is_empty()).then(|| {
        Error::Unsupported(format!(
            "{} of {} runs are missing from the report: {}. Submit the plan again (or run those tasks) to redo only these, then collect again",
            c.missing.len(),
            c.plan.jobs.len(),
            c.missing
                .iter()
                .map(|(id, why)| format!("{id} ({why})"))
                .collect::<Vec<_>>()
                .join("; ")
        ))
    })
}
