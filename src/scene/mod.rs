//! Scene files (TOML): the types a scene parses into, with their defaults. Loading and the
//! built-in presets are in `load.rs`, the checks in `validate.rs`.
//!
//! Every section but `domain`, `fluid` and `physics.particle_radius` has defaults; unknown keys
//! are an error that names them. `Scene::validate` turns a parsed file into errors that say
//! which field holds which bad value and what would work.

use serde::{Deserialize, Serialize};

pub mod footprint;
mod load;
mod moving;
mod overrides;
mod settings;
mod sites;
mod validate;

pub use load::{Preset, PRESETS};
pub use overrides::Overrides;
pub use settings::*;
pub use validate::MAX_PARTICLES;

/// Layers of boundary samples behind each wall plane. The support radius is 2d, so a fluid
/// particle on its lattice site (½d from the wall) reaches 1.5d behind the plane; the third
/// layer covers particles pressed closer to the wall.
pub const WALL_LAYERS: usize = 3;

/// An axis-aligned box (m).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    pub fn extent(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| self.max[a] - self.min[a])
    }

    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }
}

/// The domain: a box whose faces are walls, except those listed `open` ("-x", "+x", "-y",
/// "+y", "-z", "+z"), which have no wall samples: fluid that leaves through them is removed.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    pub min: [f64; 3],
    pub max: [f64; 3],
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub open: Vec<String>,
    /// A translation of the whole tank, its walls and what they hold; `min` and
    /// `max` are where it stands at t = 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<crate::motion::Motion>,
}

/// The face names `domain.open` takes, in the order of `Domain::open_faces`.
pub const FACES: [&str; 6] = ["-x", "+x", "-y", "+y", "-z", "+z"];

impl Domain {
    pub fn extent(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| self.max[a] - self.min[a])
    }

    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }

    pub fn aabb(&self) -> Aabb {
        Aabb {
            min: self.min,
            max: self.max,
        }
    }

    /// Whether each face is open: [-x, +x, -y, +y, -z, +z].
    pub fn open_faces(&self) -> [bool; 6] {
        FACES.map(|f| self.open.iter().any(|o| o == f))
    }
}

/// A nozzle (`[[emitter]]`): whole layers of fluid on the run's lattice leave its face, a
/// rectangle (`size = [w, h]`) or a circle (`size = [diameter]`) centred on `center` across
/// `normal`, at `speed` along the normal from `start` to `end`. Not a wall: it stands anywhere
/// in the domain.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Emitter {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub center: [f64; 3],
    pub normal: [f64; 3],
    #[serde(default = "default_shape")]
    pub shape: String,
    pub size: Vec<f64>,
    pub speed: f64,
    #[serde(default)]
    pub start: f64,
    /// Default: the run's end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end: Option<f64>,
}

fn default_shape() -> String {
    "rect".into()
}

/// A box (`[[sink]]`) whose fluid is removed at the end of every step.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Sink {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// Fluid filled on a lattice of spacing 2r: a box (`min`, `max`), or the inside of a closed
/// mesh (`mesh`, placed as an obstacle's): the lattice sites inside its surface.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FluidBlock {
    #[serde(default)]
    pub min: [f64; 3],
    #[serde(default)]
    pub max: [f64; 3],
    /// Initial velocity (m/s, default 0).
    #[serde(default)]
    pub velocity: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<String>,
    #[serde(default)]
    pub translate: [f64; 3],
    #[serde(default)]
    pub rotate: [f64; 3],
    #[serde(default)]
    pub scale: Scale,
    /// The loaded, placed and checked mesh.
    #[serde(skip)]
    pub geometry: Option<std::sync::Arc<crate::geometry::TriMesh>>,
}

impl FluidBlock {
    /// The box, or the placed mesh's bounds.
    pub fn aabb(&self) -> Aabb {
        box_or_bounds(&self.geometry, self.min, self.max)
    }
}

/// The box [min, max], or a mesh's bounds when there is one.
fn box_or_bounds(
    mesh: &Option<std::sync::Arc<crate::geometry::TriMesh>>,
    min: [f64; 3],
    max: [f64; 3],
) -> Aabb {
    match mesh {
        Some(m) => {
            let (lo, hi) = m.bounds();
            Aabb {
                min: lo.to_array(),
                max: hi.to_array(),
            }
        }
        None => Aabb { min, max },
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Physics {
    /// Particle radius r (m); spacing d = 2r, support radius 2 d (2.4 d on `lattice = "bcc"`).
    /// Required.
    pub particle_radius: f64,
    /// Rest density ρ0 (kg/m³, default 1000).
    #[serde(default = "default_rest_density")]
    pub rest_density: f64,
    /// Gravity (m/s², default [0, −9.81, 0]).
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Kinematic viscosity ν (m²/s, default 0: the viscosity pass is off).
    #[serde(default)]
    pub viscosity: f64,
    /// The smoothing kernel: "wendland" (Wendland C2, default) or "cubic" (the cubic spline).
    #[serde(default)]
    pub kernel: KernelShape,
    /// The crystal the particles start on: "cubic" (default) or "bcc" (`lattice::Lattice`).
    #[serde(default)]
    pub lattice: crate::lattice::Lattice,
    /// The Smagorinsky constant C_s of an eddy viscosity ν_t = (C_s d)² |S| added to ν where
    /// the flow shears (default 0: off; 0.12 is the literature's,
    /// `docs/wall-pressure.md#a-smagorinsky-eddy-viscosity`).
    #[serde(default)]
    pub smagorinsky: f64,
}

/// A static solid inside the domain: a box (`min`, `max`, m) or a closed triangle mesh
/// (`mesh`, an STL or OBJ file relative to the scene file, placed by `scale`, `rotate` and
/// `translate`; `invert` makes it a container whose inside holds the fluid). Force probes name
/// it.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// A box's corners (a mesh's bounds are its own, `aabb`).
    #[serde(default)]
    pub min: [f64; 3],
    #[serde(default)]
    pub max: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<String>,
    /// Mesh placement: moved by this (m) after the rotation.
    #[serde(default)]
    pub translate: [f64; 3],
    /// Mesh placement: degrees about x, then y, then z, after the scaling.
    #[serde(default)]
    pub rotate: [f64; 3],
    /// Mesh placement: one factor or one per axis (default 1).
    #[serde(default)]
    pub scale: Scale,
    /// Mesh: the solid is outside the mesh (a container holding the fluid inside).
    #[serde(default)]
    pub invert: bool,
    /// Prescribed motion; the placement above is its pose at t = 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<crate::motion::Motion>,
    /// The loaded, placed and checked mesh.
    #[serde(skip)]
    pub geometry: Option<std::sync::Arc<crate::geometry::TriMesh>>,
}

/// A floating rigid body: a solid box (`min`, `max`) or closed mesh (`mesh`, placed as an
/// obstacle's) of uniform `density` (kg/m³), starting at `velocity` (m/s), moved by the fluid's
/// pressure and by gravity, and stopped by the walls and the fixed boxes (`crate::bodies`).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(default)]
    pub min: [f64; 3],
    #[serde(default)]
    pub max: [f64; 3],
    pub density: f64,
    #[serde(default)]
    pub velocity: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<String>,
    #[serde(default)]
    pub translate: [f64; 3],
    #[serde(default)]
    pub rotate: [f64; 3],
    #[serde(default)]
    pub scale: Scale,
    /// The loaded, placed and checked mesh.
    #[serde(skip)]
    pub geometry: Option<std::sync::Arc<crate::geometry::TriMesh>>,
}

impl Body {
    /// The body as an obstacle where the scene places it (how it is sampled).
    pub fn as_obstacle(&self) -> Obstacle {
        Obstacle {
            name: self.name.clone(),
            min: self.min,
            max: self.max,
            mesh: self.mesh.clone(),
            translate: self.translate,
            rotate: self.rotate,
            scale: self.scale,
            invert: false,
            motion: None,
            geometry: self.geometry.clone(),
        }
    }

    /// Its name in messages and outputs: its `name`, else `body K` (from 1).
    pub fn label(&self, k: usize) -> String {
        self.name
            .clone()
            .unwrap_or_else(|| format!("body{}", k + 1))
    }
}

/// A mesh's scale: one factor or one per axis.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum Scale {
    Uniform(f64),
    Axes([f64; 3]),
}

impl Default for Scale {
    fn default() -> Self {
        Scale::Uniform(1.0)
    }
}

impl Scale {
    pub fn axes(&self) -> [f64; 3] {
        match *self {
            Scale::Uniform(s) => [s; 3],
            Scale::Axes(a) => a,
        }
    }
}

impl Obstacle {
    /// The box, or the placed mesh's bounds.
    pub fn aabb(&self) -> Aabb {
        box_or_bounds(&self.geometry, self.min, self.max)
    }
}

/// What a probe measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ProbeKind {
    /// The pressure the fluid exerts at a point or on a sensor disc on a face (Pa).
    Pressure,
    /// The free-surface height above the floor along the vertical line through a point (m).
    Height,
    /// The interpolated fluid velocity at a point (m/s, three columns).
    Velocity,
    /// The pressure force on a named obstacle (N, three columns).
    Force,
}

impl ProbeKind {
    pub const NAMES: [&'static str; 4] = ["pressure", "height", "velocity", "force"];

    pub fn parse(s: &str) -> Option<ProbeKind> {
        Some(match s {
            "pressure" => ProbeKind::Pressure,
            "height" => ProbeKind::Height,
            "velocity" => ProbeKind::Velocity,
            "force" => ProbeKind::Force,
            _ => return None,
        })
    }
}

impl Probe {
    /// The probe's kind (validated scenes always have one).
    pub fn kind(&self) -> ProbeKind {
        ProbeKind::parse(&self.kind).expect("a validated scene's probe kind")
    }
}

/// A sensor (`[[probe]]`), sampled every step or every `output.probe_dt`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Unique; letters, digits, '_' and '-'.
    pub name: String,
    /// "pressure", "height", "velocity" or "force" (`Probe::kind`; read as text so that a
    /// wrong one is an error naming the probe).
    pub kind: String,
    /// The point (pressure, velocity), or a point on the vertical line (height); unused for
    /// force.
    #[serde(default)]
    pub at: [f64; 3],
    /// Pressure on a face: the face's normal, into the fluid (only fluid on that side counts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 3]>,
    /// Pressure: the sensor disc's radius (m; default one particle spacing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Force: the obstacle whose pressure force is summed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub obstacle: Option<String>,
    /// Force: also the torque of that force about this point (N m, three more columns).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub about: Option<[f64; 3]>,
}

/// A whole scene as read from TOML.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    #[serde(default = "default_name")]
    pub name: String,
    /// The box; its walls (all six unless some are `open`) are sampled with boundary
    /// particles.
    pub domain: Domain,
    #[serde(default)]
    pub fluid: Vec<FluidBlock>,
    /// Nozzles that pour fluid in.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub emitter: Vec<Emitter>,
    /// Boxes that remove the fluid entering them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sink: Vec<Sink>,
    /// Static boxes inside the domain, sampled like the walls.
    #[serde(default)]
    pub obstacle: Vec<Obstacle>,
    /// Floating rigid boxes and meshes, moved by the fluid and gravity.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub body: Vec<Body>,
    /// Sensors sampled during the run into `probes.csv`.
    #[serde(default)]
    pub probe: Vec<Probe>,
    pub physics: Physics,
    #[serde(default)]
    pub solver: SolverSettings,
    #[serde(default)]
    pub time: TimeSettings,
    #[serde(default)]
    pub output: OutputSettings,
    #[serde(default)]
    pub render: RenderSettings,
}

fn default_name() -> String {
    "scene".into()
}
fn default_rest_density() -> f64 {
    1000.0
}
fn default_gravity() -> [f64; 3] {
    [0.0, -9.81, 0.0]
}

impl Scene {
    /// The speed scale of the scene's flow (m/s): the drop speed of its tallest fluid block,
    /// or of an emitter's stream falling from its nozzle to the floor, whichever is faster.
    pub fn speed_scale(&self) -> f64 {
        let g = self.gravity_norm();
        self.emitter
            .iter()
            .map(|e| {
                (e.speed * e.speed + 2.0 * g * (e.center[1] - self.domain.min[1]).max(0.0)).sqrt()
            })
            .fold(self.drop_speed(), f64::max)
    }

    /// |g| (m/s²).
    pub fn gravity_norm(&self) -> f64 {
        self.physics
            .gravity
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt()
    }

    /// √(2 |g| H) for the tallest fluid block: the speed scale of a collapsing column (m/s).
    pub fn drop_speed(&self) -> f64 {
        let g = self.gravity_norm();
        let h = self
            .fluid
            .iter()
            .map(|b| b.aabb().max[1] - b.aabb().min[1])
            .fold(0.0, f64::max);
        (2.0 * g * h).sqrt()
    }

    /// Fluid plus boundary particle count estimated from volumes, before sampling.
    pub fn estimated_particles(&self) -> f64 {
        let d = self.spacing();
        let e = self.domain.extent();
        let layers = WALL_LAYERS as f64;
        let outer: f64 = (0..3).map(|a| e[a] / d + 2.0 * layers).product();
        let inner: f64 = (0..3).map(|a| e[a] / d).product();
        self.estimated_fluid_particles() + (outer - inner)
    }

    /// The fluid blocks' lattice sites, before overlaps and obstacles are taken out.
    pub fn estimated_fluid_particles(&self) -> f64 {
        let d = self.spacing();
        self.fluid
            .iter()
            .map(|f| {
                let b = f.aabb();
                (0..3)
                    .map(|a| ((b.max[a] - b.min[a]) / d).max(0.0))
                    .product::<f64>()
            })
            .sum()
    }
}
