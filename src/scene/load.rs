//! Loading a scene: from TOML text, a file, or a built-in preset (`scenes/*.toml`).

use std::path::Path;

use super::Scene;
use crate::error::{Error, Result};

/// A built-in scene: name, one-line description, TOML text.
pub struct Preset {
    pub name: &'static str,
    pub description: &'static str,
    pub toml: &'static str,
}

/// The built-in presets, embedded from `scenes/*.toml`. The first is the default.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "dam-break",
        description: "Lobovsky et al. 2014: a 0.3 m x 0.6 m water column collapsing in a 1.61 m tank (slab)",
        toml: include_str!("../../scenes/dam-break.toml"),
    },
    Preset {
        name: "hydrostatic",
        description: "a 0.3 m deep water column (30 layers) settling to rest in a narrow tank",
        toml: include_str!("../../scenes/hydrostatic.toml"),
    },
    Preset {
        name: "double-dam-break",
        description: "SPlisHSPlasH's DoubleDamBreak: two blocks in opposite corners of a 3.1 m box colliding (r = 0.025 m)",
        toml: include_str!("../../scenes/double-dam-break.toml"),
    },
    Preset {
        name: "lobovsky",
        description: "Lobovsky et al. 2014 in the full 0.15 m wide tank, with their pressure sensors and height gauges as probes",
        toml: include_str!("../../scenes/lobovsky.toml"),
    },
    Preset {
        name: "pour",
        description: "water poured from a nozzle onto a sphere (a mesh obstacle) on a tank's floor, and drained",
        toml: include_str!("../../scenes/pour.toml"),
    },
    Preset {
        name: "fill-and-drain",
        description: "a tank filled from above while an orifice in its floor drains it into a sink",
        toml: include_str!("../../scenes/fill-and-drain.toml"),
    },
    Preset {
        name: "wave-tank",
        description: "a piston wave maker sending waves down a 1.5 m flume past three height gauges",
        toml: include_str!("../../scenes/wave-tank.toml"),
    },
    Preset {
        name: "slosh",
        description: "a tank moved one sine cycle sideways, then held: it rings at its first sloshing mode",
        toml: include_str!("../../scenes/slosh.toml"),
    },
    Preset {
        name: "floating-crate",
        description: "a crate of half the water's density dropped into a pool: it bobs and floats level",
        toml: include_str!("../../scenes/floating-crate.toml"),
    },
    Preset {
        name: "drop",
        description: "a cube of water falling into a shallow pool",
        toml: include_str!("../../scenes/drop.toml"),
    },
];

impl Scene {
    /// Parses TOML text; `origin` names the file or preset in errors. Mesh paths are relative
    /// to the current folder.
    pub fn from_toml(text: &str, origin: &str) -> Result<Scene> {
        Scene::from_toml_in(text, origin, None)
    }

    /// Parses TOML text whose mesh paths are relative to `base` (the scene file's folder).
    pub fn from_toml_in(text: &str, origin: &str, base: Option<&Path>) -> Result<Scene> {
        let mut scene: Scene = toml::from_str(text).map_err(|e| Error::Scene {
            origin: origin.to_string(),
            message: describe_toml_error(text, &e),
        })?;
        scene.load_meshes(origin, base)?;
        scene.load_paths(origin, base)?;
        scene.validate(origin)?;
        Ok(scene)
    }

    /// Reads a scene file.
    pub fn from_file(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::io("cannot read scene file", path, e))?;
        Scene::from_toml_in(&text, &path.display().to_string(), path.parent())
    }

    /// A preset by name.
    pub fn preset(name: &str) -> Option<Scene> {
        PRESETS
            .iter()
            .find(|p| p.name == name)
            .map(|p| Scene::from_toml(p.toml, p.name).expect("built-in presets are valid"))
    }

    /// A preset name or a path to a TOML file.
    pub fn load(spec: &str) -> Result<Scene> {
        if let Some(scene) = Scene::preset(spec) {
            return Ok(scene);
        }
        let path = Path::new(spec);
        if path.exists() {
            return Scene::from_file(path);
        }
        let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
        Err(Error::Scene {
            origin: spec.to_string(),
            message: format!(
                "no such preset or file; presets are {} (or give a path to a .toml file)",
                names.join(", ")
            ),
        })
    }

    /// Reads every motion's keyframed path (`Motion::load_path`), an obstacle's turning about
    /// its box's centre, the domain's about its own.
    fn load_paths(&mut self, origin: &str, base: Option<&Path>) -> Result<()> {
        let fail = |message: String| Error::Scene {
            origin: origin.to_string(),
            message,
        };
        let centre = |b: super::Aabb| std::array::from_fn(|a| 0.5 * (b.min[a] + b.max[a]));
        for (k, o) in self.obstacle.iter_mut().enumerate() {
            let pivot = centre(o.aabb());
            if let Some(m) = o.motion.as_mut() {
                m.load_path(base, pivot)
                    .map_err(|e| fail(format!("obstacle[{k}].{e}")))?;
            }
        }
        let pivot = centre(self.domain.aabb());
        if let Some(m) = self.domain.motion.as_mut() {
            m.load_path(base, pivot)
                .map_err(|e| fail(format!("domain.{e}")))?;
        }
        Ok(())
    }

    /// Reads, places and checks every mesh obstacle's, fluid block's and body's mesh; its path becomes
    /// absolute (so a checkpoint's copy of the scene finds it again).
    fn load_meshes(&mut self, origin: &str, base: Option<&Path>) -> Result<()> {
        for (k, o) in self.obstacle.iter_mut().enumerate() {
            let label = match &o.name {
                Some(n) => format!("obstacle[{k}] ({n:?})"),
                None => format!("obstacle[{k}]"),
            };
            let place = MeshPlace {
                mesh: &mut o.mesh,
                min: o.min,
                max: o.max,
                translate: o.translate,
                rotate: o.rotate,
                scale: o.scale,
                invert: o.invert,
            };
            o.geometry = load_mesh(place, origin, &label, base)?;
        }
        for (k, f) in self.fluid.iter_mut().enumerate() {
            let place = MeshPlace {
                mesh: &mut f.mesh,
                min: f.min,
                max: f.max,
                translate: f.translate,
                rotate: f.rotate,
                scale: f.scale,
                invert: false,
            };
            f.geometry = load_mesh(place, origin, &format!("fluid[{k}]"), base)?;
        }
        for (k, b) in self.body.iter_mut().enumerate() {
            let label = format!("body[{k}] ({})", b.label(k));
            let place = MeshPlace {
                mesh: &mut b.mesh,
                min: b.min,
                max: b.max,
                translate: b.translate,
                rotate: b.rotate,
                scale: b.scale,
                invert: false,
            };
            b.geometry = load_mesh(place, origin, &label, base)?;
        }
        Ok(())
    }
}

/// What places a mesh, and the box fields it excludes.
struct MeshPlace<'a> {
    mesh: &'a mut Option<String>,
    min: [f64; 3],
    max: [f64; 3],
    translate: [f64; 3],
    rotate: [f64; 3],
    scale: super::Scale,
    invert: bool,
}

/// The placed, checked mesh of an obstacle or fluid block (`label` in errors); None for a box.
fn load_mesh(
    p: MeshPlace,
    origin: &str,
    label: &str,
    base: Option<&Path>,
) -> Result<Option<std::sync::Arc<crate::geometry::TriMesh>>> {
    let fail = |message: String| Error::Scene {
        origin: origin.to_string(),
        message: format!("{label}: {message}"),
    };
    let Some(mesh) = p.mesh.clone() else {
        let placed = p.translate != [0.0; 3]
            || p.rotate != [0.0; 3]
            || p.scale != super::Scale::default()
            || p.invert;
        if placed {
            return Err(fail(
                "translate, rotate, scale and invert place a mesh: add mesh = \"FILE.stl\" or leave them out of a box".into(),
            ));
        }
        return Ok(None);
    };
    if p.min != [0.0; 3] || p.max != [0.0; 3] {
        return Err(fail(format!(
            "has both a mesh ({mesh:?}) and min / max: a mesh's bounds come from the mesh, so leave min and max out"
        )));
    }
    let scale = p.scale.axes();
    if !scale.iter().all(|s| s.is_finite() && *s > 0.0)
        || !p.translate.iter().chain(&p.rotate).all(|v| v.is_finite())
    {
        return Err(fail(
            "scale must be positive and translate and rotate finite".into(),
        ));
    }
    let placement = crate::geometry::Placement {
        translate: p.translate,
        rotate: p.rotate,
        scale,
    };
    if let Some(name) = mesh.strip_prefix("builtin:") {
        let tri = crate::geometry::TriMesh::builtin(name, &placement)
            .map_err(|e| fail(format!("mesh {mesh:?}: {e}")))?;
        return Ok(Some(std::sync::Arc::new(tri)));
    }
    let mut path = std::path::PathBuf::from(&mesh);
    if path.is_relative() {
        if let Some(b) = base {
            path = b.join(path);
        }
    }
    if !path.is_file() {
        return Err(fail(format!(
            "mesh {mesh:?}: no such file ({}); mesh paths are relative to the scene file",
            path.display()
        )));
    }
    let tri = crate::geometry::TriMesh::load(&path, &placement)
        .map_err(|e| fail(format!("mesh {mesh:?}: {e}")))?;
    *p.mesh = Some(
        std::fs::canonicalize(&path)
            .unwrap_or(path)
            .display()
            .to_string(),
    );
    Ok(Some(std::sync::Arc::new(tri)))
}

/// toml's message says line and column over several lines; fold it into one line that also
/// quotes the offending source line.
fn describe_toml_error(text: &str, e: &toml::de::Error) -> String {
    let msg = e.to_string();
    let head = msg
        .lines()
        .next()
        .unwrap_or("invalid TOML")
        .trim()
        .to_string();
    let detail = msg
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .trim()
        .to_string();
    let quoted = e
        .span()
        .and_then(|span| {
            let start = text[..span.start.min(text.len())]
                .rfind('\n')
                .map_or(0, |i| i + 1);
            text[start..].lines().next().map(|l| l.trim().to_string())
        })
        .filter(|l| !l.is_empty())
        .map(|l| format!(" (`{l}`)"))
        .unwrap_or_default();
    if detail.is_empty() || head == detail {
        format!("{head}{quoted}")
    } else {
        format!("{head}{quoted}: {detail}")
    }
}
