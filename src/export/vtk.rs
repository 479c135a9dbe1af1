//! Legacy binary VTK frames (big-endian, `UNSTRUCTURED_GRID` with one vertex cell per particle:
//! the variant ParaView, meshio and splashsurf all read), with point data `velocity` (vector),
//! `density`, `pressure` (float) and `id` (int) as chosen, and a `frames.vtk.series` file that
//! ParaView opens as one time series.

use std::path::Path;

use serde::Serialize;

use super::{write_atomic, Attributes};
use crate::error::Result;
use crate::state::Snapshot;

fn f32s(out: &mut Vec<u8>, values: impl IntoIterator<Item = f32>) {
    for v in values {
        out.extend_from_slice(&v.to_be_bytes());
    }
    out.push(b'\n');
}

fn i32s(out: &mut Vec<u8>, values: impl IntoIterator<Item = i32>) {
    for v in values {
        out.extend_from_slice(&v.to_be_bytes());
    }
    out.push(b'\n');
}

/// Encodes a snapshot at simulated time `time` as a legacy binary VTK file.
pub fn encode(snapshot: &Snapshot, time: f64, a: &Attributes) -> Vec<u8> {
    let n = snapshot.positions.len();
    let mut out = Vec::with_capacity(64 + n * 48);
    out.extend_from_slice(
        format!("# vtk DataFile Version 3.0\nwgsph frame, t = {time:.6} s\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS {n} float\n")
            .as_bytes(),
    );
    f32s(
        &mut out,
        snapshot.positions.iter().flat_map(|p| p.to_array()),
    );
    out.extend_from_slice(format!("CELLS {n} {}\n", 2 * n).as_bytes());
    i32s(&mut out, (0..n as i32).flat_map(|i| [1, i]));
    out.extend_from_slice(format!("CELL_TYPES {n}\n").as_bytes());
    // VTK_VERTEX = 1.
    i32s(&mut out, (0..n).map(|_| 1));
    let any = a.velocity || a.density || a.pressure || a.id;
    if any {
        out.extend_from_slice(format!("POINT_DATA {n}\n").as_bytes());
    }
    if a.velocity {
        out.extend_from_slice(b"VECTORS velocity float\n");
        f32s(
            &mut out,
            snapshot.velocities.iter().flat_map(|v| v.to_array()),
        );
    }
    if a.density {
        out.extend_from_slice(b"SCALARS density float 1\nLOOKUP_TABLE default\n");
        f32s(&mut out, snapshot.densities.iter().copied());
    }
    if a.pressure {
        out.extend_from_slice(b"SCALARS pressure float 1\nLOOKUP_TABLE default\n");
        f32s(&mut out, snapshot.pressures.iter().copied());
    }
    if a.id {
        out.extend_from_slice(b"SCALARS id int 1\nLOOKUP_TABLE default\n");
        i32s(&mut out, snapshot.ids.iter().map(|&id| id as i32));
    }
    out
}

pub fn write(path: &Path, snapshot: &Snapshot, time: f64, a: &Attributes) -> Result<()> {
    write_atomic(path, &encode(snapshot, time, a))
}

/// ParaView's file-series description: frame files (relative to the series file) and times.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Series {
    #[serde(rename = "file-series-version")]
    version: &'static str,
    files: Vec<SeriesEntry>,
}

#[derive(Clone, Debug, Serialize)]
struct SeriesEntry {
    name: String,
    time: f64,
}

impl Series {
    pub fn new() -> Series {
        Series {
            version: "1.0",
            files: Vec::new(),
        }
    }

    /// Adds a frame and rewrites the series file atomically, so an interrupted run still
    /// leaves a series of the frames written so far.
    pub fn push(&mut self, path: &Path, file_name: &str, time: f64) -> Result<()> {
        self.files.retain(|f| f.name != file_name);
        self.files.push(SeriesEntry {
            name: file_name.into(),
            time,
        });
        let text = serde_json::to_string_pretty(self).expect("series serialises");
        write_atomic(path, text.as_bytes())
    }

    /// The entries of an existing series file (to continue it on resume).
    pub fn load(path: &Path) -> Series {
        let mut s = Series::new();
        if let Ok(text) = std::fs::read_to_string(path) {
            if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
                for f in v["files"].as_array().into_iter().flatten() {
                    if let (Some(name), Some(time)) = (f["name"].as_str(), f["time"].as_f64()) {
                        s.files.push(SeriesEntry {
                            name: name.into(),
                            time,
                        });
                    }
                }
            }
        }
        s
    }
}

/// The particle positions of a frame this module wrote (for `wgsph mesh`); None for any other
/// file.
pub fn positions(bytes: &[u8]) -> Option<Vec<glam::Vec3>> {
    let key = b"\nPOINTS ";
    let at = bytes.windows(key.len()).position(|w| w == key)? + key.len();
    let end = at + bytes[at..].iter().position(|&b| b == b'\n')?;
    let line = std::str::from_utf8(&bytes[at..end]).ok()?;
    let mut words = line.split_whitespace();
    let n: usize = words.next()?.parse().ok()?;
    if words.next()? != "float" {
        return None;
    }
    let data = bytes.get(end + 1..end + 1 + 12 * n)?;
    let f = |k: usize| f32::from_be_bytes(data[4 * k..4 * k + 4].try_into().unwrap());
    Some(
        (0..n)
            .map(|i| glam::Vec3::new(f(3 * i), f(3 * i + 1), f(3 * i + 2)))
            .collect(),
    )
}
