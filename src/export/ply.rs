//! Binary little-endian PLY frames: vertex properties `x y z vx vy vz density pressure` (float)
//! and `id` (uint), fluid particles in id order; `output.attributes` can leave out any but the
//! positions.

use std::path::Path;

use glam::Vec3;

use super::{write_atomic, Attributes};
use crate::error::Result;
use crate::state::Snapshot;

/// Encodes a snapshot as a PLY file with every attribute.
pub fn encode(snapshot: &Snapshot) -> Vec<u8> {
    encode_with(snapshot, &Attributes::ALL)
}

/// Encodes a snapshot as a PLY file with the chosen attributes.
pub fn encode_with(snapshot: &Snapshot, a: &Attributes) -> Vec<u8> {
    let n = snapshot.positions.len();
    let mut header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment wgsph frame\nelement vertex {n}\n\
         property float x\nproperty float y\nproperty float z\n"
    );
    if a.velocity {
        header += "property float vx\nproperty float vy\nproperty float vz\n";
    }
    if a.density {
        header += "property float density\n";
    }
    if a.pressure {
        header += "property float pressure\n";
    }
    if a.id {
        header += "property uint id\n";
    }
    header += "end_header\n";
    let mut out = Vec::with_capacity(header.len() + n * 36);
    out.extend_from_slice(header.as_bytes());
    for i in 0..n {
        let x = snapshot.positions[i];
        for f in x.to_array() {
            out.extend_from_slice(&f.to_le_bytes());
        }
        if a.velocity {
            for f in snapshot.velocities[i].to_array() {
                out.extend_from_slice(&f.to_le_bytes());
            }
        }
        if a.density {
            out.extend_from_slice(&snapshot.densities[i].to_le_bytes());
        }
        if a.pressure {
            out.extend_from_slice(&snapshot.pressures[i].to_le_bytes());
        }
        if a.id {
            out.extend_from_slice(&snapshot.ids[i].to_le_bytes());
        }
    }
    out
}

/// Writes a frame atomically.
pub fn write(path: &Path, snapshot: &Snapshot, attributes: &Attributes) -> Result<()> {
    write_atomic(path, &encode_with(snapshot, attributes))
}

/// The particle positions of a PLY frame with any of wgsph's attributes (x, y, z first, every
/// property 4 bytes).
pub fn positions(bytes: &[u8]) -> Option<Vec<Vec3>> {
    let (header, end, n) = split_header(bytes)?;
    if !header.contains("format binary_little_endian 1.0") {
        return None;
    }
    let props: Vec<&str> = header
        .lines()
        .filter_map(|l| l.strip_prefix("property "))
        .collect();
    if props.len() < 3 || !props[..3].iter().all(|p| p.starts_with("float ")) {
        return None;
    }
    let stride = 4 * props.len();
    let body = bytes.get(end..end + n * stride)?;
    Some(
        body.chunks_exact(stride)
            .map(|c| {
                let f = |k: usize| f32::from_le_bytes(c[4 * k..4 * k + 4].try_into().unwrap());
                Vec3::new(f(0), f(1), f(2))
            })
            .collect(),
    )
}

/// A PLY file's header text, where its body starts, and its vertex count.
fn split_header(bytes: &[u8]) -> Option<(&str, usize, usize)> {
    let marker = b"end_header\n";
    let end = bytes.windows(marker.len()).position(|w| w == marker)? + marker.len();
    let header = std::str::from_utf8(&bytes[..end]).ok()?;
    let n: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))?
        .trim()
        .parse()
        .ok()?;
    Some((header, end, n))
}

/// A decoded frame (for tests and tools): per-vertex rows of the nine properties.
#[derive(Debug, Clone, PartialEq)]
pub struct PlyFrame {
    pub rows: Vec<([f32; 8], u32)>,
}

/// Decodes a file written by `encode`; returns None when the header is not ours.
pub fn decode(bytes: &[u8]) -> Option<PlyFrame> {
    let (_, end, n) = split_header(bytes)?;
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
