//! What a run hands on: the run folder, PLY / VTK / bgeo / PNG frames, `stats.csv`, `plots.png`,
//! `summary.json`, `probes.csv` and `probes.png`, and checkpoints.

pub mod bgeo;
pub mod chart;
pub mod checkpoint;
pub mod plots;
pub mod ply;
pub mod png;
pub mod preview;
pub mod probes;
pub mod stats;
pub mod vtk;

/// Which point attributes a PLY or VTK frame carries besides positions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Attributes {
    pub velocity: bool,
    pub density: bool,
    pub pressure: bool,
    pub id: bool,
}

impl Attributes {
    pub const ALL: Attributes = Attributes {
        velocity: true,
        density: true,
        pressure: true,
        id: true,
    };

    pub fn of(output: &crate::scene::OutputSettings) -> Attributes {
        Attributes {
            velocity: output.has_attribute("velocity"),
            density: output.has_attribute("density"),
            pressure: output.has_attribute("pressure"),
            id: output.has_attribute("id"),
        }
    }
}

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a rename, so a reader
/// (or an interrupted run) never sees half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut f = fs::File::create(&tmp).map_err(|e| Error::io("cannot create", &tmp, e))?;
    f.write_all(bytes)
        .map_err(|e| Error::io("cannot write", &tmp, e))?;
    f.sync_data().ok();
    drop(f);
    fs::rename(&tmp, path).map_err(|e| Error::io("cannot rename into", path, e))
}

/// A run folder: `frames/`, `stats.csv`, `summary.json`.
#[derive(Debug)]
pub struct RunFolder {
    pub root: PathBuf,
}

impl RunFolder {
    /// Opens `root` for a new run. An existing non-empty folder is refused unless `overwrite`,
    /// in which case the previous run's files (frames, stats, summary) are removed first.
    /// Nothing is touched when the answer is an error.
    pub fn create(root: &Path, overwrite: bool) -> Result<RunFolder> {
        if root.exists() {
            if !root.is_dir() {
                return Err(Error::Output {
                    path: root.to_path_buf(),
                    message: "exists and is not a folder: choose another --out".into(),
                });
            }
            let non_empty = fs::read_dir(root)
                .map_err(|e| Error::io("cannot read output folder", root, e))?
                .next()
                .is_some();
            if non_empty && !overwrite {
                return Err(Error::Output {
                    path: root.to_path_buf(),
                    message: "is not empty (an earlier run?): pass --overwrite to replace it, or --out to choose another folder".into(),
                });
            }
            if non_empty {
                let frames = root.join("frames");
                if frames.is_dir() {
                    fs::remove_dir_all(&frames)
                        .map_err(|e| Error::io("cannot clear", &frames, e))?;
                }
                for f in [
                    "stats.csv",
                    "summary.json",
                    "plots.png",
                    "contact_sheet.png",
                    checkpoint::FILE,
                ] {
                    let p = root.join(f);
                    if p.exists() {
                        fs::remove_file(&p).map_err(|e| Error::io("cannot remove", &p, e))?;
                    }
                }
            }
        }
        let frames = root.join("frames");
        fs::create_dir_all(&frames).map_err(|e| Error::Output {
            path: root.to_path_buf(),
            message: format!("cannot be created ({e}): choose a writable --out"),
        })?;
        // Probe writability now rather than after the first minutes of simulation.
        let probe = root.join(".wgsph-write-test");
        fs::write(&probe, b"").map_err(|e| Error::Output {
            path: root.to_path_buf(),
            message: format!("is not writable ({e}): choose a writable --out"),
        })?;
        fs::remove_file(&probe).ok();
        Ok(RunFolder {
            root: root.to_path_buf(),
        })
    }

    /// Reopens the folder of an earlier run to continue it (it must hold a checkpoint).
    pub fn open_existing(root: &Path) -> Result<RunFolder> {
        if !checkpoint::path_in(root).is_file() {
            return Err(Error::Output {
                path: root.to_path_buf(),
                message: format!(
                    "has no {}: --resume needs the folder of a run that wrote a checkpoint",
                    checkpoint::FILE
                ),
            });
        }
        let probe = root.join(".wgsph-write-test");
        fs::write(&probe, b"").map_err(|e| Error::Output {
            path: root.to_path_buf(),
            message: format!("is not writable ({e}): a resumed run writes into it"),
        })?;
        fs::remove_file(&probe).ok();
        Ok(RunFolder {
            root: root.to_path_buf(),
        })
    }

    pub fn frame_path(&self, frame: usize, extension: &str) -> PathBuf {
        self.root
            .join("frames")
            .join(format!("frame_{frame:05}.{extension}"))
    }
}
