//! Houdini's classic binary geometry (`.bgeo`, version 5), gzipped as SPlisHSPlasH writes it
//! (through Partio): a points-only file, one point per fluid particle in id order, big-endian.
//!
//! Layout: the magic `Bgeo`, `V`, then ten i32 (version 5, points, primitives 0, point
//! groups 0, primitive groups 0, point attributes, vertex, primitive and detail attributes
//! 0); each point attribute's definition (u16 name length, the name, u16 components, i32
//! type: 0 float, 1 int, 5 vector, then one zero default per component); every point as
//! P = (x, y, z, 1) and its attributes' values; the end marker 0x00 0xff.
//!
//! Attributes, with the names Houdini's particle tools expect: `v` (vector, m/s), `pscale`
//! (the particle radius, m), `id` (int), and `density` (kg/m³) and `pressure` (Pa).
//! `output.attributes` can leave out `v`, `density`, `pressure` and `id`.

use std::io::Write;
use std::path::Path;

use super::{write_atomic, Attributes};
use crate::error::Result;
use crate::state::Snapshot;

const FLOAT: i32 = 0;
const INT: i32 = 1;
const VECTOR: i32 = 5;

/// The uncompressed file for `snapshot` with the chosen attributes.
pub fn encode_raw(snapshot: &Snapshot, a: &Attributes, particle_radius: f32) -> Vec<u8> {
    let n = snapshot.positions.len();
    let mut defs: Vec<(&str, u16, i32)> = Vec::new();
    if a.velocity {
        defs.push(("v", 3, VECTOR));
    }
    defs.push(("pscale", 1, FLOAT));
    if a.id {
        defs.push(("id", 1, INT));
    }
    if a.density {
        defs.push(("density", 1, FLOAT));
    }
    if a.pressure {
        defs.push(("pressure", 1, FLOAT));
    }
    let per_point: usize = 4 + defs.iter().map(|d| d.1 as usize).sum::<usize>();
    let mut out = Vec::with_capacity(64 + 16 * defs.len() + 4 * per_point * n);
    out.extend_from_slice(b"BgeoV");
    let header = [5, n as i32, 0, 0, 0, defs.len() as i32, 0, 0, 0];
    for v in header {
        out.extend_from_slice(&v.to_be_bytes());
    }
    for &(name, size, ty) in &defs {
        out.extend_from_slice(&(name.len() as u16).to_be_bytes());
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(&size.to_be_bytes());
        out.extend_from_slice(&ty.to_be_bytes());
        for _ in 0..size {
            out.extend_from_slice(&0i32.to_be_bytes());
        }
    }
    let f = |out: &mut Vec<u8>, v: f32| out.extend_from_slice(&v.to_be_bytes());
    for i in 0..n {
        let x = snapshot.positions[i];
        for c in [x.x, x.y, x.z, 1.0] {
            f(&mut out, c);
        }
        if a.velocity {
            for c in snapshot.velocities[i].to_array() {
                f(&mut out, c);
            }
        }
        f(&mut out, particle_radius);
        if a.id {
            out.extend_from_slice(&(snapshot.ids[i] as i32).to_be_bytes());
        }
        if a.density {
            f(&mut out, snapshot.densities[i]);
        }
        if a.pressure {
            f(&mut out, snapshot.pressures[i]);
        }
    }
    out.extend_from_slice(&[0x00, 0xff]);
    out
}

/// The gzipped file.
pub fn encode(snapshot: &Snapshot, a: &Attributes, particle_radius: f32) -> Vec<u8> {
    let raw = encode_raw(snapshot, a, particle_radius);
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(&raw).expect("writing to memory");
    gz.finish().expect("writing to memory")
}

/// Writes a frame atomically.
pub fn write(path: &Path, snapshot: &Snapshot, a: &Attributes, particle_radius: f32) -> Result<()> {
    write_atomic(path, &encode(snapshot, a, particle_radius))
}

/// The particle positions of a (gzipped) frame this module wrote (for `wgsph mesh`); None for
/// any other file.
pub fn positions(bytes: &[u8]) -> Option<Vec<glam::Vec3>> {
    let mut raw = Vec::new();
    std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(bytes), &mut raw).ok()?;
    let mut at = 0usize;
    let mut take = |len: usize| -> Option<&[u8]> {
        let s = raw.get(at..at + len)?;
        at += len;
        Some(s)
    };
    if take(5)? != b"BgeoV" {
        return None;
    }
    let mut header = [0i32; 9];
    for h in &mut header {
        *h = i32::from_be_bytes(take(4)?.try_into().ok()?);
    }
    let (n, attributes) = (usize::try_from(header[1]).ok()?, header[5]);
    let mut per_point = 4usize;
    for _ in 0..attributes {
        let len = u16::from_be_bytes(take(2)?.try_into().ok()?) as usize;
        take(len)?;
        let size = u16::from_be_bytes(take(2)?.try_into().ok()?) as usize;
        take(4 + 4 * size)?;
        per_point += size;
    }
    let data = take(4 * per_point * n)?;
    let f = |k: usize| f32::from_be_bytes(data[4 * k..4 * k + 4].try_into().unwrap());
    Some(
        (0..n)
            .map(|i| {
                let p = i * per_point;
                glam::Vec3::new(f(p), f(p + 1), f(p + 2))
            })
            .collect(),
    )
}
