//! The scene's geometry as the rows the device buffers hold (`data.rs` uploads them): points,
//! the obstacles' boxes, the probe points and the mesh obstacles' fields.

use glam::Vec3;

use crate::sampling::Sampled;

/// Points as the vec4 rows the device stores them in (w = 0).
pub(super) fn vec4s(v: &[Vec3]) -> Vec<[f32; 4]> {
    v.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect()
}

/// The obstacles' boxes as (lower, upper) vec4 pairs for `obstacles.wgsl`; without obstacles
/// one empty box (lower = upper = 0, inside nothing), as a binding cannot be empty.
pub(super) fn obstacle_boxes(sampled: &Sampled) -> Vec<[f32; 4]> {
    if sampled.obstacles.is_empty() {
        return vec![[0.0; 4]; 2];
    }
    sampled
        .obstacles
        .iter()
        .flat_map(|&(lo, hi)| vec4s(&[lo, hi]))
        .collect()
}

/// The probe points as (at, normal) vec4 pairs for `probes.wgsl`; without probes, one
/// point that no pass reads.
pub(super) fn probe_point_rows(sampled: &Sampled) -> Vec<[f32; 4]> {
    if sampled.probe_points.is_empty() {
        return vec![[0.0; 4]; 2];
    }
    sampled
        .probe_points
        .iter()
        .flat_map(|p| vec4s(&[p.at, p.normal]))
        .collect()
}

/// The mesh obstacles' fields as `obstacles.wgsl` reads them: the count, 8 header words per
/// field (origin and cell as f32 bits, the node counts, the first value's word), the values.
pub(super) fn sdf_words(sampled: &Sampled) -> Vec<u32> {
    let fields = &sampled.sdfs;
    let mut words = vec![fields.len() as u32];
    let mut next = 1 + 8 * fields.len() as u32;
    for f in fields {
        words.extend([f.origin.x, f.origin.y, f.origin.z, f.cell].map(f32::to_bits));
        words.extend(f.dims);
        words.push(next);
        next += f.values.len() as u32;
    }
    for f in fields {
        words.extend(f.values.iter().map(|v| v.to_bits()));
    }
    words
}
