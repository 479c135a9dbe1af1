//! A plan's runs read back: a finished run's row from its `summary.json` and the final state in
//! its checkpoint; for a run that did not finish, why, from its folder and its log.

use std::path::Path;

use super::plan::{Job, Plan};
use super::{front, profile, state_hash, SweepRow};
use crate::export::checkpoint;
use crate::export::stats::Summary;
use crate::scene::Scene;
use crate::simulation::TIME_TOLERANCE;

/// The row of `job`'s finished run in the plan folder `dir`, or why there is none.
pub fn row(dir: &Path, plan: &Plan, job: &Job) -> Result<SweepRow, String> {
    let run = Plan::run_dir(dir, job);
    let summary: Option<Summary> = std::fs::read_to_string(run.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let finished = summary
        .as_ref()
        .filter(|s| !s.interrupted && s.sim_time >= plan.end_time - TIME_TOLERANCE);
    let Some(s) = finished else {
        return Err(why_missing(dir, job, &run, summary.as_ref(), plan.end_time));
    };
    let ck = checkpoint::read(&run).map_err(|e| format!("finished, but {e}"))?;
    let scene = Scene::from_toml(&ck.scene_toml, &run.to_string_lossy())
        .map_err(|e| format!("finished, but its checkpoint's scene: {e}"))?;
    let positions = &ck.solver.positions;
    let mut xs: Vec<f32> = positions.iter().map(|p| p.x).collect();
    Ok(SweepRow {
        solver: job.solver.clone(),
        setting: job.setting.clone(),
        value: job.value,
        cfl: job.cfl,
        steps: s.steps,
        dt_mean: s.dt_mean,
        iterations_mean: s.iterations_mean,
        iterations_max: s.iterations_max,
        density_error_mean: s.compression_mean,
        density_error_max: s.compression_max,
        deviation: 0.0,
        wall_per_sim_second: s.wall_seconds / s.sim_time,
        escaped: s.escaped_particles,
        front: front(&mut xs),
        same_as: None,
        profile: profile(positions, &scene),
        state: state_hash(positions),
    })
}

/// Why `job` has no finished run: its last attempt's error, a scheduler's cancellation, how
/// far its checkpoint got, or that it never started.
fn why_missing(dir: &Path, job: &Job, run: &Path, summary: Option<&Summary>, end: f64) -> String {
    let log = std::fs::read_to_string(dir.join("logs").join(format!("{}.log", job.id)))
        .unwrap_or_default();
    // The last attempt: what follows the last line task.sh marks an attempt with.
    let attempt = log.rsplit("== wgsph task ").next().unwrap_or("");
    if let Some(e) = attempt.lines().rev().find(|l| l.starts_with("error:")) {
        return format!("failed: {}", e.trim_start_matches("error:").trim());
    }
    let scheduler = slurm_note(dir, job.task);
    let at = checkpoint::read(run)
        .ok()
        .map(|ck| ck.run.reached.max(ck.solver.time));
    let state = match (summary, at) {
        (Some(s), Some(t)) if s.interrupted => {
            format!("stopped at t = {t:.4} s of {end} s with a checkpoint: resubmitting resumes it")
        }
        (_, Some(t)) => {
            format!("cut at t = {t:.4} s of {end} s with a checkpoint: resubmitting resumes it")
        }
        (_, None) if run.join("stats.csv").is_file() => {
            "cut before its first checkpoint: resubmitting starts it again".into()
        }
        _ if !log.is_empty() => {
            let last = attempt.lines().last().unwrap_or("").trim();
            format!("started but wrote no run (its log ends: {last})")
        }
        _ => "not run yet (no output, no log)".into(),
    };
    match scheduler {
        Some(note) => format!("{state}; {note}"),
        None => state,
    }
}

/// A Slurm cancellation or time limit in the task's output file, if one was written.
fn slurm_note(dir: &Path, task: usize) -> Option<String> {
    let suffix = format!("_{task}.out");
    let mut files: Vec<_> = std::fs::read_dir(dir.join("logs"))
        .ok()?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("slurm-") && n.ends_with(&suffix))
        })
        .collect();
    files.sort();
    let text = std::fs::read_to_string(files.last()?).ok()?;
    text.lines()
        .rev()
        .find(|l| l.contains("CANCELLED") || l.contains("DUE TO TIME LIMIT"))
        .map(|l| format!("Slurm: {}", l.trim().trim_start_matches("slurmstepd: ")))
}
