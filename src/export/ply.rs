//! Binary little-endian PLY frames: vertex properties `x y z vx vy vz density pressure` (float)
//! and `id` (uint), fluid particles in id order.

use std::path::Path;

use super::write_atomic;
use crate::error::Result;
use crate::solver::Snapshot;

/// Encodes a snapshot as a PLY file.
pub fn encode(snapshot: &Snapshot) -> Vec<u8> {
    let n = snapshot.positions.len();
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment wgsph frame\nelement vertex {n}\n\
         property float x\nproperty float y\nproperty float z\n\
         property float vx\nproperty float vy\nproperty float vz\n\
         property float density\nproperty float pressure\nproperty uint id\nend_header\n"
    );
    let mut out = Vec::with_capacity(header.len() + n * 36);
    out.extend_from_slice(header.as_bytes());
    for i in 0..n {
        let x = snapshot.positions[i];
        let v = snapshot.velocities[i];
        for f in [
            x.x,
            x.y,
            x.z,
            v.x,
            v.y,
            v.z,
            snapshot.densities[i],
            snapshot.pressures[i],
        ] {
            out.extend_from_slice(&f.to_le_bytes());
        }
        out.extend_from_slice(&(i as u32).to_le_bytes());
    }
    out
}

/// Writes a frame atomically.
pub fn write(path: &Path, snapshot: &Snapshot) -> Result<()> {
    write_atomic(path, &encode(snapshot))
}

/// A decoded frame (for tests and tools): per-vertex rows of the nine properties.
#[derive(Debug, Clone, PartialEq)]
pub struct PlyFrame {
    pub rows: Vec<([f32; 8], u32)>,
}

/// Decodes a file written by `encode`; returns None when the header is not ours.
pub fn decode(bytes: &[u8]) -> Option<PlyFrame> {
    let marker = b"end_header\n";
    let end = bytes.windows(marker.len()).position(|w| w == marker)? + marker.len();
    let header = std::str::from_utf8(&bytes[..end]).ok()?;
    let n: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))?
        .trim()
        .parse()
        .ok()?;
    let body = &bytes[end..];
    if body.len() != n * 36 {
        return None;
    }
    let rows = body
        .chunks_exact(36)
        .map(|c| {
            let f = |k: usize| f32::from_le_bytes(c[4 * k..4 * k + 4].try_into().unwrap());
            (
                [f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7)],
                u32::from_le_bytes(c[32..36].try_into().unwrap()),
            )
        })
        .collect();
    Some(PlyFrame { rows })
}
