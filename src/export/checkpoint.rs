//! Checkpoints: the full state of a run (scene, solver state, run-loop counters) in one file,
//! `checkpoint.bin` in the run folder, replaced atomically. Layout: the magic `WGSPHCK1`, the
//! byte length of a JSON header (u64 little-endian), the header, then positions, velocities
//! (3 × f32 each) and pressures (f32) of every fluid particle in id order, little-endian.
//! Pressures are kept for the warm start, so a resumed run continues bit for bit on the CPU.

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::write_atomic;
use crate::error::{Error, Result};
use crate::solver::SolverState;

const MAGIC: &[u8; 8] = b"WGSPHCK1";
pub const FILE: &str = "checkpoint.bin";

/// Run-loop state besides the solver's.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RunState {
    /// The next frame to write.
    pub next_frame: usize,
    pub escaped: u64,
    pub wall_seconds: f64,
    /// Accumulated step statistics, whole run and since the last frame (opaque to users).
    pub totals: serde_json::Value,
    pub interval: serde_json::Value,
}

#[derive(Serialize, Deserialize)]
struct Header {
    scene_toml: String,
    backend: String,
    fluid_count: usize,
    time: f64,
    steps: u64,
    dt_prev: f32,
    run: RunState,
}

/// What a checkpoint holds.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    /// The scene as TOML (with the overrides the run used).
    pub scene_toml: String,
    /// The backend that wrote it ("cpu" or "gpu").
    pub backend: String,
    pub solver: SolverState,
    pub run: RunState,
}

pub fn path_in(folder: &Path) -> PathBuf {
    folder.join(FILE)
}

pub fn write(folder: &Path, c: &Checkpoint) -> Result<()> {
    let s = &c.solver;
    let header = serde_json::to_vec(&Header {
        scene_toml: c.scene_toml.clone(),
        backend: c.backend.clone(),
        fluid_count: s.positions.len(),
        time: s.time,
        steps: s.steps,
        dt_prev: s.dt_prev,
        run: c.run.clone(),
    })
    .expect("checkpoint header serialises");
    let n = s.positions.len();
    let mut out = Vec::with_capacity(16 + header.len() + n * 28);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(header.len() as u64).to_le_bytes());
    out.extend_from_slice(&header);
    for v in s.positions.iter().chain(&s.velocities) {
        for f in v.to_array() {
            out.extend_from_slice(&f.to_le_bytes());
        }
    }
    for p in &s.pressures {
        out.extend_from_slice(&p.to_le_bytes());
    }
    write_atomic(&path_in(folder), &out)
}

pub fn read(folder: &Path) -> Result<Checkpoint> {
    let path = path_in(folder);
    let bytes = std::fs::read(&path).map_err(|e| Error::Output {
        path: folder.to_path_buf(),
        message: format!("has no readable {FILE} ({e}): resume needs the folder of a run that wrote a checkpoint"),
    })?;
    let bad = |why: &str| Error::Output {
        path: path.clone(),
        message: format!("is not a wgsph checkpoint ({why})"),
    };
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(bad("wrong magic"));
    }
    let hlen = u64::from_le_bytes(bytes[8..16].try_into().unwrap()) as usize;
    let body = bytes
        .get(16..16 + hlen)
        .ok_or_else(|| bad("truncated header"))?;
    let h: Header = serde_json::from_slice(body).map_err(|e| bad(&format!("header: {e}")))?;
    let n = h.fluid_count;
    let data = &bytes[16 + hlen..];
    if data.len() != n * 28 {
        return Err(bad(&format!("{} data bytes for {n} particles", data.len())));
    }
    let f = |k: usize| f32::from_le_bytes(data[4 * k..4 * k + 4].try_into().unwrap());
    let vec = |base: usize, i: usize| {
        Vec3::new(f(base + 3 * i), f(base + 3 * i + 1), f(base + 3 * i + 2))
    };
    Ok(Checkpoint {
        scene_toml: h.scene_toml,
        backend: h.backend,
        solver: SolverState {
            time: h.time,
            steps: h.steps,
            dt_prev: h.dt_prev,
            positions: (0..n).map(|i| vec(0, i)).collect(),
            velocities: (0..n).map(|i| vec(3 * n, i)).collect(),
            pressures: (0..n).map(|i| f(6 * n + i)).collect(),
        },
        run: h.run,
    })
}
