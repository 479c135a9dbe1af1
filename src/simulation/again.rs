//! `wgsph run --continue`: a run folder that may already hold this run, finished or cut
//! (a job array's task resubmitted, a time limit reached). Finished: nothing to do. Cut after
//! a checkpoint: resume from it. Cut before its first checkpoint, or empty: start afresh. A
//! folder holding a different run is refused, so a plan's folders cannot be mixed up.

use std::path::Path;

use crate::error::{Error, Result};
use crate::export::checkpoint;
use crate::export::stats::Summary;
use crate::scene::Scene;

use super::{Backend, Simulation, TIME_TOLERANCE};
use crate::export::checkpoint::RunState;

/// What a run folder holds for a scene.
#[derive(Debug)]
pub enum Found {
    /// Nothing of this run that can be continued: start it (replacing what a cut run left).
    Start,
    /// This run, cut after a checkpoint (read here, for `Simulation::resume_from`): resume it
    /// to its end.
    Resume(Box<checkpoint::Checkpoint>),
    /// This run, finished.
    Finished(Box<Summary>),
}

/// The scene a checkpoint ran, as TOML, in the same spelling `Scene` serialises to.
fn canonical(scene: &Scene) -> String {
    toml::to_string(scene).unwrap_or_default()
}

/// What `folder` holds for `scene` (the scene after its overrides, as it would run).
pub fn find(folder: &Path, scene: &Scene) -> Result<Found> {
    let empty = std::fs::read_dir(folder).map_or(true, |mut d| d.next().is_none());
    if empty {
        return Ok(Found::Start);
    }
    let ck_path = checkpoint::path_in(folder);
    if !ck_path.is_file() {
        // A run cut before its first checkpoint leaves stats.csv (and frames) only.
        return if folder.join("stats.csv").is_file() && !folder.join("summary.json").is_file() {
            Ok(Found::Start)
        } else {
            Err(Error::Output {
                path: folder.to_path_buf(),
                message: "holds no run that --continue can finish (no checkpoint): pass --overwrite to replace it, or choose another --out".into(),
            })
        };
    }
    let ck = checkpoint::read(folder)?;
    let origin = format!("the checkpoint in {}", folder.display());
    let mut ran = Scene::from_toml(&ck.scene_toml, &origin)?;
    // The end time is what a continued run may change; the rest must be this run's.
    ran.time.end = scene.time.end;
    if canonical(&ran) != canonical(scene) {
        return Err(Error::Output {
            path: folder.to_path_buf(),
            message: format!(
                "holds a run of other settings than this one (its checkpoint ran scene '{}'): pass --overwrite to replace it, or choose another --out",
                ran.name
            ),
        });
    }
    let reached = ck.run.reached.max(ck.solver.time);
    let summary: Option<Summary> = std::fs::read_to_string(folder.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    match summary {
        Some(s)
            if !s.interrupted
                && reached >= scene.time.end - TIME_TOLERANCE
                && s.sim_time >= scene.time.end - TIME_TOLERANCE =>
        {
            Ok(Found::Finished(Box::new(s)))
        }
        // Killed between its last checkpoint and its summary: nothing left to resume to.
        _ if reached >= scene.time.end - TIME_TOLERANCE => Ok(Found::Start),
        _ => Ok(Found::Resume(Box::new(ck))),
    }
}

impl Simulation {
    /// Reopens a run folder's checkpoint: the scene it ran (with `end_time` if given), the
    /// solver state restored on `backend`, and the run-loop state to pass to `run_with`.
    pub fn resume(
        folder: &std::path::Path,
        backend: Backend,
        end_time: Option<f64>,
    ) -> Result<(Simulation, RunState)> {
        Simulation::resume_from(folder, checkpoint::read(folder)?, backend, end_time)
    }

    /// `resume` from the checkpoint `ck` already read from `folder`.
    pub fn resume_from(
        folder: &std::path::Path,
        ck: checkpoint::Checkpoint,
        backend: Backend,
        end_time: Option<f64>,
    ) -> Result<(Simulation, RunState)> {
        let origin = format!("the checkpoint in {}", folder.display());
        let mut scene = Scene::from_toml(&ck.scene_toml, &origin)?;
        if let Some(t) = end_time {
            scene.time.end = t;
        }
        scene.validate(&origin)?;
        let reached = ck.run.reached.max(ck.solver.time);
        if scene.time.end <= reached + TIME_TOLERANCE {
            return Err(crate::Error::Scene {
                origin,
                message: format!(
                    "the run already reached t = {reached:.6} s; pass --end-time with a later time"
                ),
            });
        }
        let mut sim = Simulation::new(scene, backend)?;
        sim.solver.restore(&ck.solver)?;
        Ok((sim, ck.run))
    }
}
