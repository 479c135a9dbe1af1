//! `wgsph mesh`: surface meshes of a run's frames, by splashsurf_lib's marching cubes over the
//! particles' SPH density, for rendering in Houdini or Blender.
//!
//! The defaults come from the run's particle radius r (in `summary.json`):
//! - the kernel's compact support is 4 r, wgsph's own (2 d);
//! - the marching-cubes cell is 0.75 r;
//! - the iso-surface is at 0.6 of the rest density (splashsurf's default);
//! - the particle volume is wgsph's lattice volume d³: splashsurf takes the volume of a sphere
//!   of the radius it is given, so it is given the radius of the sphere of volume d³,
//!   (3/(4π))^(1/3) d ≈ 1.24 r. With r itself the bulk would read 0.52 of the rest density,
//!   below the iso-surface.
//!
//! Frames are read from the run's PLY frames (`frames/frame_NNNNN.ply`, any attributes) and
//! meshed in parallel, one frame per thread; each mesh goes to `meshes/frame_NNNNN.<ext>`,
//! written atomically.

use std::path::{Path, PathBuf};

use glam::Vec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::export::write_atomic;

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MeshFormat {
    /// Wavefront OBJ (text): `v` and `f` lines.
    Obj,
    /// Binary little-endian PLY: float vertices, int faces.
    Ply,
    /// Legacy binary VTK, an unstructured grid of triangles (ParaView, meshio).
    Vtk,
}

impl MeshFormat {
    pub fn extension(self) -> &'static str {
        match self {
            MeshFormat::Obj => "obj",
            MeshFormat::Ply => "ply",
            MeshFormat::Vtk => "vtk",
        }
    }
}

/// The reconstruction's settings (absolute lengths, m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceSettings {
    pub particle_radius: f32,
    pub compact_support: f32,
    pub cube_size: f32,
    /// Of the rest density.
    pub iso_threshold: f32,
}

impl SurfaceSettings {
    /// The defaults for particles of radius `r` on wgsph's lattice (module docs).
    pub fn for_radius(r: f32) -> SurfaceSettings {
        SurfaceSettings {
            particle_radius: r,
            compact_support: 4.0 * r,
            cube_size: 0.75 * r,
            iso_threshold: 0.6,
        }
    }
}

/// A triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// The enclosed volume (m³): the divergence theorem over the triangles, positive for
    /// outward-facing triangles.
    pub fn volume(&self) -> f64 {
        crate::geometry::enclosed_volume(&self.triangles, |k| self.vertices[k as usize].as_dvec3())
    }

    /// Edges that do not have exactly two triangles (0 for a closed mesh).
    pub fn unpaired_edges(&self) -> usize {
        crate::geometry::edge_tally(&self.triangles)
            .values()
            .filter(|e| e.0 != 2)
            .count()
    }

    fn encode(&self, format: MeshFormat) -> Vec<u8> {
        match format {
            MeshFormat::Obj => {
                let mut s = String::from("# wgsph surface mesh\n");
                for v in &self.vertices {
                    s += &format!("v {} {} {}\n", v.x, v.y, v.z);
                }
                for t in &self.triangles {
                    s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
                }
                s.into_bytes()
            }
            MeshFormat::Ply => {
                let mut out = format!(
                    "ply\nformat binary_little_endian 1.0\ncomment wgsph surface mesh\n\
                     element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
                     element face {}\nproperty list uchar int vertex_indices\nend_header\n",
                    self.vertices.len(),
                    self.triangles.len()
                )
                .into_bytes();
                for v in &self.vertices {
                    for c in v.to_array() {
                        out.extend_from_slice(&c.to_le_bytes());
                    }
                }
                for t in &self.triangles {
                    out.push(3);
                    for k in t {
                        out.extend_from_slice(&(*k as i32).to_le_bytes());
                    }
                }
                out
            }
            MeshFormat::Vtk => {
                let (nv, nt) = (self.vertices.len(), self.triangles.len());
                let mut out = format!(
                    "# vtk DataFile Version 3.0\nwgsph surface mesh\nBINARY\n\
                     DATASET UNSTRUCTURED_GRID\nPOINTS {nv} float\n"
                )
                .into_bytes();
                for v in &self.vertices {
                    for c in v.to_array() {
                        out.extend_from_slice(&c.to_be_bytes());
                    }
                }
                out.extend_from_slice(format!("\nCELLS {nt} {}\n", 4 * nt).as_bytes());
                for t in &self.triangles {
                    out.extend_from_slice(&3i32.to_be_bytes());
                    for k in t {
                        out.extend_from_slice(&(*k as i32).to_be_bytes());
                    }
                }
                out.extend_from_slice(format!("\nCELL_TYPES {nt}\n").as_bytes());
                for _ in 0..nt {
                    // VTK_TRIANGLE
                    out.extend_from_slice(&5i32.to_be_bytes());
                }
                out.push(b'\n');
                out
            }
        }
    }

    /// Writes the mesh atomically in `format`.
    pub fn write(&self, path: &Path, format: MeshFormat) -> Result<()> {
        write_atomic(path, &self.encode(format))
    }
}

/// The surface of the fluid at `positions` (splashsurf_lib's reconstruction, single-threaded:
/// `mesh_run` runs frames in parallel instead).
pub fn surface(positions: &[Vec3], s: &SurfaceSettings) -> Result<Mesh> {
    use splashsurf_lib::nalgebra::Vector3;
    if positions.is_empty() {
        return Ok(Mesh::default());
    }
    let points: Vec<Vector3<f32>> = positions
        .iter()
        .map(|p| Vector3::new(p.x, p.y, p.z))
        .collect();
    // The radius of the sphere of volume d³ (module docs).
    let d = 2.0 * s.particle_radius;
    let volume_radius = d * (3.0 / (4.0 * std::f32::consts::PI)).cbrt();
    let mut params = splashsurf_lib::Parameters::new(volume_radius, s.compact_support, s.cube_size);
    params.iso_surface_threshold = s.iso_threshold;
    params.enable_multi_threading = false;
    let result = splashsurf_lib::reconstruct_surface::<i64, f32>(&points, &params)
        .map_err(|e| Error::Unsupported(format!("surface reconstruction failed: {e}")))?;
    let tri: splashsurf_lib::mesh::TriMesh3d<f32> = result.into();
    Ok(Mesh {
        vertices: tri
            .vertices
            .iter()
            .map(|v| Vec3::new(v.x, v.y, v.z))
            .collect(),
        triangles: tri.triangles.iter().map(|t| t.map(|k| k as u32)).collect(),
    })
}

/// What `mesh_run` made.
#[derive(Clone, Debug)]
pub struct MeshedFrame {
    pub frame: usize,
    pub path: PathBuf,
    pub vertices: usize,
    pub triangles: usize,
    pub volume: f64,
}

/// The particle radius a run folder's `summary.json` records.
pub fn run_particle_radius(run: &Path) -> Result<f32> {
    let path = run.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::Output {
        path: run.to_path_buf(),
        message: format!(
            "has no readable summary.json ({e}): wgsph mesh needs the folder of a finished run, \
             such as out/dam-break after `wgsph run`"
        ),
    })?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::Output {
        path: path.clone(),
        message: format!("is not a run summary: {e}"),
    })?;
    v["particle_radius"]
        .as_f64()
        .filter(|r| *r > 0.0)
        .map(|r| r as f32)
        .ok_or_else(|| Error::Output {
            path,
            message: "records no particle_radius".into(),
        })
}

/// The frame formats `wgsph mesh` reads, in the order it prefers them: the extension and
/// the reader of a frame's positions.
const FRAME_READERS: [(&str, fn(&[u8]) -> Option<Vec<Vec3>>); 3] = [
    ("ply", crate::export::ply::positions),
    ("vtk", crate::export::vtk::positions),
    ("bgeo", crate::export::bgeo::positions),
];

/// The frame numbers of a run's frames in `extension`, ascending.
fn frames_in(run: &Path, extension: &str) -> Vec<usize> {
    let suffix = format!(".{extension}");
    let mut frames: Vec<usize> = std::fs::read_dir(run.join("frames"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            name.strip_prefix("frame_")?
                .strip_suffix(suffix.as_str())?
                .parse()
                .ok()
        })
        .collect();
    frames.sort_unstable();
    frames
}

/// The frame numbers of a run's frames, ascending, in the first of PLY, VTK and bgeo it has,
/// with that format's index in `FRAME_READERS`.
pub fn run_frames(run: &Path) -> (Vec<usize>, usize) {
    for (k, (extension, _)) in FRAME_READERS.iter().enumerate() {
        let frames = frames_in(run, extension);
        if !frames.is_empty() {
            return (frames, k);
        }
    }
    (Vec::new(), 0)
}

/// Meshes the run's frames (PLY, else VTK, else bgeo) within `range` (inclusive; all without one) into
/// `meshes/frame_NNNNN.<ext>`, in parallel over frames; `progress` is called once per frame
/// done. Meshes already there are refused unless `overwrite`, as `wgsph run` refuses a used
/// folder. Returns the frames made, in order.
pub fn mesh_run(
    run: &Path,
    range: Option<(usize, usize)>,
    format: MeshFormat,
    settings: Option<SurfaceSettings>,
    overwrite: bool,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<MeshedFrame>> {
    let r = run_particle_radius(run)?;
    let s = settings.unwrap_or_else(|| SurfaceSettings::for_radius(r));
    let (all, reader) = run_frames(run);
    let (extension, read_positions) = FRAME_READERS[reader];
    if all.is_empty() {
        return Err(Error::Output {
            path: run.to_path_buf(),
            message: "has no particle frames (frames/frame_NNNNN.ply, .vtk or .bgeo): run the \
                      scene with \"ply\" (the default), \"vtk\" or \"bgeo\" in output.formats"
                .into(),
        });
    }
    let frames: Vec<usize> = all
        .iter()
        .copied()
        .filter(|f| range.is_none_or(|(a, b)| (a..=b).contains(f)))
        .collect();
    if frames.is_empty() {
        let (a, b) = range.unwrap();
        return Err(Error::Output {
            path: run.to_path_buf(),
            message: format!(
                "has no frames in {a}..{b}: its frames are {}..{}",
                all[0],
                all[all.len() - 1]
            ),
        });
    }
    let out = run.join("meshes");
    let target = |frame: usize| out.join(format!("frame_{frame:05}.{}", format.extension()));
    let existing = frames.iter().filter(|&&f| target(f).exists()).count();
    if existing > 0 && !overwrite {
        return Err(Error::Output {
            path: out.clone(),
            message: format!(
                "already holds {existing} of these {} meshes: pass --overwrite to replace them, \
                 or --frames to mesh others",
                frames.len()
            ),
        });
    }
    std::fs::create_dir_all(&out).map_err(|e| Error::Output {
        path: out.clone(),
        message: format!("cannot be created ({e}): wgsph mesh writes the meshes there"),
    })?;
    frames
        .par_iter()
        .map(|&frame| {
            let src = run
                .join("frames")
                .join(format!("frame_{frame:05}.{extension}"));
            let bytes = std::fs::read(&src).map_err(|e| Error::io("read", &src, e))?;
            let positions = read_positions(&bytes).ok_or_else(|| Error::Output {
                path: src.clone(),
                message: format!("is not a {extension} frame of wgsph's"),
            })?;
            let mesh = surface(&positions, &s)?;
            let path = target(frame);
            mesh.write(&path, format)?;
            progress();
            Ok(MeshedFrame {
                frame,
                path,
                vertices: mesh.vertices.len(),
                triangles: mesh.triangles.len(),
                volume: mesh.volume(),
            })
        })
        .collect()
}

/// Parses `--frames`: `A..B` (both included), `A..`, `..B` or one frame `N`.
pub fn parse_frames(text: &str) -> std::result::Result<(usize, usize), String> {
    let bad = || format!("--frames {text:?}: expected A..B (both included), A.., ..B or N");
    let num = |s: &str| s.trim().parse::<usize>().map_err(|_| bad());
    match text.split_once("..") {
        None => {
            let n = num(text)?;
            Ok((n, n))
        }
        Some((a, b)) => {
            let a = if a.trim().is_empty() { 0 } else { num(a)? };
            let b = if b.trim().is_empty() {
                usize::MAX
            } else {
                num(b)?
            };
            if a > b {
                return Err(format!(
                    "--frames {text:?}: the first frame is after the last"
                ));
            }
            Ok((a, b))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_ranges_parse() {
        assert_eq!(parse_frames("3..7"), Ok((3, 7)));
        assert_eq!(parse_frames("5"), Ok((5, 5)));
        assert_eq!(parse_frames("4.."), Ok((4, usize::MAX)));
        assert_eq!(parse_frames("..2"), Ok((0, 2)));
        assert!(parse_frames("7..3").is_err());
        assert!(parse_frames("a..b").is_err());
    }

    /// A unit cube's 12 triangles: volume 1, every edge paired.
    #[test]
    fn a_cube_is_closed_with_volume_one() {
        let cube = crate::geometry::TriMesh::unit_cube();
        let v: Vec<Vec3> = cube.vertices.iter().map(|p| p.as_vec3()).collect();
        let t = cube.triangles;
        let mut m = Mesh {
            vertices: v,
            triangles: t,
        };
        assert!((m.volume() - 1.0).abs() < 1e-12, "{}", m.volume());
        assert_eq!(m.unpaired_edges(), 0);
        m.triangles.pop();
        assert_eq!(m.unpaired_edges(), 3);
    }
}
