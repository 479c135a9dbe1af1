//! Checkpoints: the full state of a run (scene, solver state, run-loop counters) in one file,
//! `checkpoint.bin` in the run folder, replaced atomically.
//!
//! Layout (little-endian): the magic `WGSPH-CK`, the format version (u32), the byte length of
//! a JSON header (u64), the header, then positions, velocities (3 × f32 each), pressures
//! (f32) and ids (u32) of every fluid particle in id order; the header holds the next id and
//! the emitters' layers. Pressures are kept for the warm start and the
//! kernel-gradient scale for the neighbour sums, so a resumed run continues bit for bit. A
//! file with another magic, or of another version, is refused with a message that says which:
//! it is never read as this layout.

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::write_atomic;
use crate::error::{Error, Result};
use crate::state::SolverState;

const MAGIC: &[u8; 8] = b"WGSPH-CK";
/// The magic of format 1, which carried no version number.
const MAGIC_V1: &[u8; 8] = b"WGSPHCK1";
/// The format this build writes and reads. Bump it whenever the layout or the meaning of a
/// field changes.
pub const VERSION: u32 = 3;
pub const FILE: &str = "checkpoint.bin";
/// Bytes before the header: magic, version, header length.
const PREAMBLE: usize = 8 + 4 + 8;

/// Run-loop state besides the solver's.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RunState {
    /// The next frame to write.
    pub next_frame: usize,
    pub escaped: u64,
    pub wall_seconds: f64,
    /// How far the run that wrote the checkpoint had got (s). It is past the solver's time
    /// when the run ended between frames: the checkpoint then holds the state at the last
    /// frame (see `Simulation::run_with`).
    pub reached: f64,
    /// Accumulated step statistics, whole run and since the last frame (opaque to users).
    pub totals: serde_json::Value,
    pub interval: serde_json::Value,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    /// The wgsph version that wrote the file (for messages only).
    writer: String,
    scene_toml: String,
    backend: String,
    fluid_count: usize,
    time: f64,
    steps: u64,
    dt_prev: f32,
    gradient_scale: f32,
    next_id: u32,
    layers: Vec<u64>,
    /// The floating bodies' states (JSON numbers round-trip f64 exactly).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    bodies: Vec<crate::bodies::RigidState>,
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

impl Checkpoint {
    /// The same checkpoint, marked as written by a run that had reached `time`.
    pub fn reached(mut self, time: f64) -> Checkpoint {
        self.run.reached = time;
        self
    }
}

pub fn path_in(folder: &Path) -> PathBuf {
    folder.join(FILE)
}

/// The bytes of a checkpoint file.
pub fn encode(c: &Checkpoint) -> Vec<u8> {
    let s = &c.solver;
    let header = serde_json::to_vec(&Header {
        writer: env!("CARGO_PKG_VERSION").into(),
        scene_toml: c.scene_toml.clone(),
        backend: c.backend.clone(),
        fluid_count: s.positions.len(),
        time: s.time,
        steps: s.steps,
        dt_prev: s.dt_prev,
        gradient_scale: s.gradient_scale,
        next_id: s.next_id,
        layers: s.layers.clone(),
        bodies: s.bodies.clone(),
        run: c.run.clone(),
    })
    .expect("checkpoint header serialises");
    let n = s.positions.len();
    let mut out = Vec::with_capacity(PREAMBLE + header.len() + n * 32);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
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
    for id in &s.ids {
        out.extend_from_slice(&id.to_le_bytes());
    }
    out
}

pub fn write(folder: &Path, c: &Checkpoint) -> Result<()> {
    write_atomic(&path_in(folder), &encode(c))
}

pub fn read(folder: &Path) -> Result<Checkpoint> {
    let path = path_in(folder);
    let bytes = std::fs::read(&path).map_err(|e| Error::Output {
        path: folder.to_path_buf(),
        message: format!("has no readable {FILE} ({e}): resume needs the folder of a run that wrote a checkpoint"),
    })?;
    decode(&bytes).map_err(|message| Error::Output { path, message })
}

/// Parses a checkpoint file's bytes; the error says why they are not one this build reads.
pub fn decode(bytes: &[u8]) -> std::result::Result<Checkpoint, String> {
    let rerun = "run the scene again from the start to make a new one";
    if bytes.len() >= 8 && &bytes[..8] == MAGIC_V1 {
        return Err(format!(
            "is a checkpoint of format 1, written by an older wgsph; this build reads format {VERSION} only: {rerun}"
        ));
    }
    if bytes.len() < PREAMBLE || &bytes[..8] != MAGIC {
        return Err(
            "is not a wgsph checkpoint (it does not start with the checkpoint magic)".into(),
        );
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if version != VERSION {
        let who = if version > VERSION {
            "a newer"
        } else {
            "an older"
        };
        return Err(format!(
            "is a checkpoint of format {version}, written by {who} wgsph; this build reads format {VERSION} only: {rerun}"
        ));
    }
    let bad = |why: String| format!("is a damaged wgsph checkpoint ({why}): {rerun}");
    let hlen = u64::from_le_bytes(bytes[12..20].try_into().unwrap());
    let body = usize::try_from(hlen)
        .ok()
        .and_then(|h| bytes.get(PREAMBLE..PREAMBLE.checked_add(h)?))
        .ok_or_else(|| bad("truncated header".into()))?;
    let h: Header = serde_json::from_slice(body).map_err(|e| bad(format!("header: {e}")))?;
    let n = h.fluid_count;
    let data = &bytes[PREAMBLE + body.len()..];
    if n.checked_mul(32) != Some(data.len()) {
        return Err(bad(format!("{} data bytes for {n} particles", data.len())));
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
            gradient_scale: h.gradient_scale,
            positions: (0..n).map(|i| vec(0, i)).collect(),
            velocities: (0..n).map(|i| vec(3 * n, i)).collect(),
            pressures: (0..n).map(|i| f(6 * n + i)).collect(),
            ids: (0..n)
                .map(|i| {
                    u32::from_le_bytes(
                        data[4 * (7 * n + i)..4 * (7 * n + i) + 4]
                            .try_into()
                            .unwrap(),
                    )
                })
                .collect(),
            next_id: h.next_id,
            layers: h.layers,
            bodies: h.bodies,
        },
        run: h.run,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        Checkpoint {
            scene_toml: "name = \"x\"".into(),
            backend: "cpu".into(),
            solver: SolverState {
                time: 0.2,
                steps: 42,
                dt_prev: 4.5e-3,
                gradient_scale: 0.9803,
                positions: vec![Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.5, 0.25)],
                velocities: vec![Vec3::new(0.1, -0.2, 0.3), Vec3::ZERO],
                pressures: vec![1234.5, 0.0],
                ids: vec![3, 17],
                next_id: 20,
                layers: vec![5],
                bodies: vec![crate::bodies::RigidState {
                    position: [0.1, 1.0 / 3.0, -2.5e-7],
                    velocity: [0.0, -0.7071067811865476, 1e-300],
                    orientation: [0.9999999999999999, 1.2e-17, 0.0, -0.0],
                    angular_momentum: [3.0e-9, 0.0, 7.0],
                    force: [0.0; 3],
                    torque: [1.0, 2.0, 3.0],
                }],
            },
            run: RunState {
                next_frame: 3,
                reached: 0.25,
                ..Default::default()
            },
        }
    }

    #[test]
    fn a_checkpoint_reads_back_bit_for_bit() {
        let c = sample();
        let back = decode(&encode(&c)).unwrap();
        assert_eq!(back.solver, c.solver);
        assert_eq!(back.scene_toml, c.scene_toml);
        assert_eq!((back.run.next_frame, back.run.reached), (3, 0.25));
    }

    #[test]
    fn other_versions_and_foreign_files_are_refused_by_name() {
        let good = encode(&sample());
        // Format 1 (no version field).
        let mut v1 = b"WGSPHCK1".to_vec();
        v1.extend_from_slice(&good[8..]);
        assert!(decode(&v1)
            .unwrap_err()
            .contains("format 1, written by an older"));
        for (version, who) in [(2u32, "an older"), (VERSION + 1, "a newer")] {
            let mut b = good.clone();
            b[8..12].copy_from_slice(&version.to_le_bytes());
            let e = decode(&b).unwrap_err();
            assert!(
                e.contains(&format!("format {version}, written by {who}")),
                "{e}"
            );
        }
        let e = decode(b"ply\nformat binary_little_endian 1.0\n").unwrap_err();
        assert!(e.contains("not a wgsph checkpoint"), "{e}");
        // Truncated data and a header length that overflows are damage, not a misread.
        let e = decode(&good[..good.len() - 4]).unwrap_err();
        assert!(e.contains("damaged") && e.contains("data bytes"), "{e}");
        let mut b = good.clone();
        b[12..20].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(decode(&b).unwrap_err().contains("truncated header"));
    }
}
