//! Mesh obstacles: a closed triangle mesh read from STL or OBJ, placed by `translate`, `rotate`
//! and `scale`, and its signed distance field on a grid, the one description of the solid that
//! the sampling, the fluid's removal and the wall contact all use (on both paths).
//!
//! The field φ is positive on the fluid's side and negative in the solid (inside the mesh, or
//! outside it with `invert = true`, a container). It is the distance to the nearest triangle,
//! signed by the mesh's winding number, on grid nodes a quarter spacing apart, over the mesh's
//! box grown by `SDF_MARGIN` spacings; between nodes it is trilinear (`SdfGrid::sample`, the
//! twin of `sdf_sample` in `obstacles.wgsl`). Outside the grid a point reads the nearest
//! node's value.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

mod sdf;
pub use sdf::SdfGrid;

/// Grid nodes per particle spacing.
pub const SDF_NODES_PER_SPACING: f64 = 4.0;
/// How far the grid reaches beyond the mesh's box, in particle spacings: past the three layers
/// of samples inside, and past a kernel support outside.
pub const SDF_MARGIN: f64 = 4.0;

/// Meshes built into the binary, for presets and quick scenes: `mesh = "builtin:NAME"`.
pub const BUILTIN_MESHES: &[(&str, &[u8])] = &[
    (
        "sphere.obj",
        include_bytes!("../../assets/meshes/sphere.obj"),
    ),
    ("cube.stl", include_bytes!("../../assets/meshes/cube.stl")),
];

/// A placed, checked, closed triangle mesh (f64, m).
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// How a mesh is placed: scaled, then rotated about x, then y, then z (degrees), then moved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub translate: [f64; 3],
    pub rotate: [f64; 3],
    pub scale: [f64; 3],
}

impl Placement {
    fn apply(&self, p: DVec3) -> DVec3 {
        let s = DVec3::from_array(self.scale) * p;
        let [ax, ay, az] = self.rotate.map(f64::to_radians);
        let q = glam::DQuat::from_rotation_z(az)
            * glam::DQuat::from_rotation_y(ay)
            * glam::DQuat::from_rotation_x(ax);
        q * s + DVec3::from_array(self.translate)
    }
}

impl TriMesh {
    /// Reads an STL (ASCII or binary) or OBJ file and places it.
    pub fn load(path: &Path, placement: &Placement) -> Result<TriMesh, String> {
        let bytes =
            std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        TriMesh::from_bytes(&path.display().to_string(), &bytes, placement)
    }

    /// A built-in mesh (`BUILTIN_MESHES`) by name, placed.
    pub fn builtin(name: &str, placement: &Placement) -> Result<TriMesh, String> {
        let names: Vec<&str> = BUILTIN_MESHES.iter().map(|m| m.0).collect();
        let (_, bytes) = BUILTIN_MESHES.iter().find(|m| m.0 == name).ok_or_else(|| {
            format!("no built-in mesh {name:?}; the built-in meshes are {names:?}")
        })?;
        TriMesh::from_bytes(name, bytes, placement)
    }

    /// Parses an STL (ASCII or binary) or OBJ file's bytes (by the name's extension) and places
    /// the mesh.
    pub fn from_bytes(name: &str, bytes: &[u8], placement: &Placement) -> Result<TriMesh, String> {
        let ext = Path::new(name)
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let (vertices, triangles): (Vec<DVec3>, Vec<[u32; 3]>) = match ext.as_deref() {
            Some("stl") => {
                let m = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
                    .map_err(|e| format!("{name} is not a readable STL file: {e}"))?;
                (
                    m.vertices
                        .iter()
                        .map(|v| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64))
                        .collect(),
                    m.faces
                        .iter()
                        .map(|f| f.vertices.map(|k| k as u32))
                        .collect(),
                )
            }
            Some("obj") => {
                let options = tobj::LoadOptions {
                    triangulate: true,
                    single_index: true,
                    ..Default::default()
                };
                let mut reader = std::io::BufReader::new(bytes);
                let (models, _) = tobj::load_obj_buf(&mut reader, &options, |_| {
                    Err(tobj::LoadError::OpenFileFailed)
                })
                .map_err(|e| format!("{name} is not a readable OBJ file: {e}"))?;
                let (mut v, mut t) = (Vec::new(), Vec::new());
                for m in models {
                    let base = v.len() as u32;
                    v.extend(
                        m.mesh
                            .positions
                            .chunks_exact(3)
                            .map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)),
                    );
                    t.extend(
                        m.mesh
                            .indices
                            .chunks_exact(3)
                            .map(|c| [base + c[0], base + c[1], base + c[2]]),
                    );
                }
                (v, t)
            }
            _ => return Err(format!("{name}: a mesh must be an .stl or .obj file")),
        };
        let mut mesh = TriMesh {
            vertices: vertices.into_iter().map(|p| placement.apply(p)).collect(),
            triangles,
        };
        mesh.weld();
        mesh.check()?;
        Ok(mesh)
    }

    /// Merges vertices at the same position (an OBJ's or STL's copies of one corner), so that
    /// closedness is a matter of shared edges.
    fn weld(&mut self) {
        let mut at: HashMap<[u64; 3], u32> = HashMap::new();
        let mut map = Vec::with_capacity(self.vertices.len());
        let mut kept = Vec::new();
        for v in &self.vertices {
            let key = v.to_array().map(f64::to_bits);
            let k = *at.entry(key).or_insert_with(|| {
                kept.push(*v);
                (kept.len() - 1) as u32
            });
            map.push(k);
        }
        self.vertices = kept;
        for t in &mut self.triangles {
            *t = t.map(|k| map[k as usize]);
        }
    }

    /// The unit cube [0, 1]³: 8 corners (corner k at the bits of k, x lowest), 12 triangles
    /// facing outward.
    pub fn unit_cube() -> TriMesh {
        let vertices = (0..8)
            .map(|k| DVec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64))
            .collect();
        let triangles = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        TriMesh {
            vertices,
            triangles,
        }
    }

    /// The mesh's bounds.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.vertices.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        )
    }

    /// The enclosed volume, positive when the triangles face outward.
    pub fn volume(&self) -> f64 {
        enclosed_volume(&self.triangles, |k| self.vertices[k as usize])
    }

    /// Closed (every edge in exactly two triangles, in opposite directions), not degenerate
    /// (no triangle without area, a volume), facing outward.
    fn check(&self) -> Result<(), String> {
        if self.triangles.is_empty() {
            return Err("the mesh has no triangles".into());
        }
        let (lo, hi) = self.bounds();
        let size = (hi - lo).max_element();
        if !(size.is_finite() && size > 0.0) {
            return Err("the mesh is degenerate: its vertices do not span a volume".into());
        }
        for (k, t) in self.triangles.iter().enumerate() {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            if (b - a).cross(c - a).length() <= 1e-12 * size * size {
                return Err(format!(
                    "the mesh is degenerate: triangle {k} has no area (its corners are {a:?}, {b:?}, {c:?})"
                ));
            }
        }
        let edges = edge_tally(&self.triangles);
        let open = edges.values().filter(|e| e.0 != 2).count();
        if open > 0 {
            return Err(format!(
                "the mesh is not closed: {open} of its {} edges do not have exactly two triangles; close its holes (a solid needs a watertight surface)",
                edges.len()
            ));
        }
        let flipped = edges.values().filter(|e| e.1 != 0).count();
        if flipped > 0 {
            return Err(format!(
                "the mesh's triangles are not consistently oriented ({flipped} edges run the same way in both of their triangles)"
            ));
        }
        let v = self.volume();
        if v.abs() <= 1e-9 * size * size * size {
            return Err("the mesh is degenerate: it encloses no volume".into());
        }
        if v < 0.0 {
            return Err(
                "the mesh is inside out: its triangles face inward (reverse their winding; for a container that holds the fluid inside, keep it facing outward and set invert = true)"
                    .into(),
            );
        }
        Ok(())
    }
}

/// Each edge of `triangles` (its two vertices, lower first): how many triangles have it, and
/// the sum of its directions in them (+1 running from the lower vertex, −1 back), which is 0
/// when its two triangles are consistently oriented.
pub fn edge_tally(triangles: &[[u32; 3]]) -> HashMap<(u32, u32), (u32, i32)> {
    let mut edges: HashMap<(u32, u32), (u32, i32)> = HashMap::new();
    for t in triangles {
        for e in 0..3 {
            let (i, j) = (t[e], t[(e + 1) % 3]);
            let tally = edges.entry((i.min(j), i.max(j))).or_default();
            tally.0 += 1;
            tally.1 += if i < j { 1 } else { -1 };
        }
    }
    edges
}

/// The volume `triangles` enclose (the divergence theorem), positive when they face outward;
/// `vertex` gives each vertex's position.
pub fn enclosed_volume(triangles: &[[u32; 3]], vertex: impl Fn(u32) -> DVec3) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(&vertex);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn cube(lo: f64, hi: f64) -> TriMesh {
        let mut m = TriMesh::unit_cube();
        for v in &mut m.vertices {
            *v = DVec3::splat(lo) + (hi - lo) * *v;
        }
        m
    }

    #[test]
    fn a_cube_passes_and_its_field_is_the_box_distance() {
        let m = cube(0.0, 1.0);
        assert!(m.check().is_ok());
        assert!((m.volume() - 1.0).abs() < 1e-12);
        let g = SdfGrid::of(&m, false, 0.1);
        // Inside, 0.2 from the nearest face; outside, 0.3 from it; beside an edge.
        for (p, want) in [
            (Vec3::new(0.5, 0.5, 0.2), -0.2),
            (Vec3::new(0.5, 1.3, 0.5), 0.3),
            (Vec3::new(1.2, 1.2, 0.5), 0.2828),
        ] {
            let (phi, grad) = g.sample(p);
            assert!((phi - want).abs() < 2e-3, "φ({p}) = {phi}, want {want}");
            assert!(
                (grad.length() - 1.0).abs() < 0.05,
                "|∇φ| = {}",
                grad.length()
            );
        }
        let inverted = SdfGrid::of(&m, true, 0.1);
        assert!((inverted.sample(Vec3::new(0.5, 0.5, 0.2)).0 - 0.2).abs() < 2e-3);
    }

    /// Placement scales, then rotates about x, y, z in that order, then moves; a binary STL and
    /// an OBJ of the same cube read as the same mesh.
    #[test]
    fn placement_and_both_file_kinds() {
        let p = Placement {
            translate: [1.0, 2.0, 3.0],
            rotate: [0.0, 0.0, 90.0],
            scale: [2.0, 1.0, 1.0],
        };
        // (1, 0, 0) → (2, 0, 0) → about z by 90° → (0, 2, 0) → + t.
        let q = p.apply(DVec3::X);
        assert!((q - DVec3::new(1.0, 4.0, 3.0)).length() < 1e-12, "{q}");
        let p = Placement {
            translate: [0.0; 3],
            rotate: [90.0, 90.0, 0.0],
            scale: [1.0; 3],
        };
        // y → about x → z → about y → x.
        assert!((p.apply(DVec3::Y) - DVec3::X).length() < 1e-12);

        let cube = TriMesh::unit_cube();
        let mut stl = vec![0u8; 80];
        stl.extend((cube.triangles.len() as u32).to_le_bytes());
        let mut obj = String::new();
        for v in &cube.vertices {
            obj += &format!("v {} {} {}\n", v.x, v.y, v.z);
        }
        for t in &cube.triangles {
            let [a, b, c] = t.map(|k| cube.vertices[k as usize]);
            let n = (b - a).cross(c - a).normalize();
            for v in [n, a, b, c] {
                for x in v.to_array() {
                    stl.extend((x as f32).to_le_bytes());
                }
            }
            stl.extend(0u16.to_le_bytes());
            obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        let id = Placement {
            translate: [0.0; 3],
            rotate: [0.0; 3],
            scale: [1.0; 3],
        };
        let a = TriMesh::from_bytes("cube.stl", &stl, &id).unwrap();
        let b = TriMesh::from_bytes("cube.obj", obj.as_bytes(), &id).unwrap();
        assert!((a.volume() - 1.0).abs() < 1e-9 && (b.volume() - 1.0).abs() < 1e-9);
        assert_eq!((a.vertices.len(), a.triangles.len()), (8, 12));
        assert_eq!((b.vertices.len(), b.triangles.len()), (8, 12));
        assert!(TriMesh::from_bytes("cube.ply", obj.as_bytes(), &id)
            .unwrap_err()
            .contains(".stl or .obj"));
    }

    #[test]
    fn open_inside_out_and_degenerate_meshes_are_refused() {
        let mut m = cube(0.0, 1.0);
        m.triangles.pop();
        assert!(m.check().unwrap_err().contains("not closed"));
        let mut m = cube(0.0, 1.0);
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
        assert!(m.check().unwrap_err().contains("inside out"));
        let mut m = cube(0.0, 1.0);
        for v in &mut m.vertices {
            v.z = 0.0;
        }
        assert!(m.check().unwrap_err().contains("degenerate"));
    }
}
