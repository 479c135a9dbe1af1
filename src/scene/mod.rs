//! Scene files (TOML): the types a scene parses into, with their defaults. Loading and the
//! built-in presets are in `load.rs`, the checks in `validate.rs`.
//!
//! Every section but `domain`, `fluid` and `physics.particle_radius` has defaults; unknown keys
//! are an error that names them. `Scene::validate` turns a parsed file into errors that say
//! which field holds which bad value and what would work.

use serde::{Deserialize, Serialize};

mod load;
mod validate;

pub use load::{Preset, PRESETS};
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
    /// Particle radius r (m); spacing is 2r, support radius 4r. Required.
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
}

/// The smoothing kernel (`kernel::Kernel`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum KernelShape {
    /// Wendland C2: its lattice is stable under pressure, so inviscid still water stays at rest.
    #[default]
    Wendland,
    /// The cubic spline (SPlisHSPlasH's default); an inviscid column at rest does not stay so.
    Cubic,
}

/// What the Jacobi loop compares with η.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ErrorMeasure {
    /// (1/N) Σ_i max(e_i, 0) over all fluid particles, e_i = ((Ap)_i − s_i)/ρ0 for the current
    /// pressures: expansion never cancels compression (the default).
    #[default]
    Compression,
    /// SPlisHSPlasH 2.19's measure, for like-for-like comparisons: (1/N) Σ e_i, signed, over
    /// the particles whose pressure is non-zero after the update, with e_i estimated from the
    /// updated p_i alone. Stops 1.5–1.7× sooner on the double dam break.
    Signed,
}

/// The pressure model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Global pressure: the PPE by relaxed Jacobi (the default).
    #[default]
    Iisph,
    /// Local pressure from a state equation.
    Wcsph,
}

impl Method {
    /// The scene-file spelling ("iisph", "wcsph").
    pub fn name(self) -> &'static str {
        match self {
            Method::Iisph => "iisph",
            Method::Wcsph => "wcsph",
        }
    }
}

/// WCSPH's state equation; p is clamped at 0.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Equation {
    /// p = B((ρ/ρ0)^7 − 1), B = ρ0 c²/7 (the default).
    #[default]
    Tait,
    /// p = k(ρ/ρ0 − 1), k = ρ0 c².
    Linear,
}

/// A frame format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Binary little-endian PLY.
    Ply,
    /// Legacy binary VTK.
    Vtk,
    /// Houdini's classic bgeo, gzipped (as SPlisHSPlasH writes it).
    Bgeo,
    /// An offline render.
    Png,
}

/// The quantity the PNG renderer colours particles by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColorBy {
    #[default]
    Speed,
    Pressure,
    Density,
}

/// Pressure solver settings.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// "iisph" (global pressure: the PPE by relaxed Jacobi, the default) or "wcsph" (local
    /// pressure from a state equation).
    pub method: Method,
    /// η: stop when the mean compression over all fluid particles is at most this fraction of
    /// the rest density (default 0.001 = 0.1 %).
    pub max_density_error: f64,
    /// Iterations always done per step (default 2).
    pub min_iterations: u32,
    /// Iteration cap per step (default 100).
    pub max_iterations: u32,
    /// Jacobi relaxation ω (default 0.5).
    pub omega: f64,
    /// Factor on the previous step's pressure used as the initial guess (default 1: the whole
    /// pressure). Jacobi converges the smooth, hydrostatic part of the pressure slowest and the
    /// stopping rule barely sees it, so the warm start must carry it: with Ihmsen et al.'s 0.5
    /// a resting 30-layer column needed 60 iterations per step and still ended 47 % off
    /// ρ0 g (H − y); with 1 (and the hydrostatic first guess and the pressure time-step limit
    /// that keep it stable) it needs 2.
    pub warm_start: f64,
    /// "compression" (default) or "signed" (SPlisHSPlasH's), see `ErrorMeasure`.
    pub error_measure: ErrorMeasure,
    /// WCSPH: "tait" (p = B((ρ/ρ0)^7 − 1), B = ρ0 c²/7, the default) or "linear"
    /// (p = k(ρ/ρ0 − 1), k = ρ0 c²); p is clamped at 0.
    pub equation: Equation,
    /// WCSPH: the numerical speed of sound c (m/s); default 10 √(2 g H) for the tallest fluid
    /// block (the usual rule for ~1 % compression).
    pub speed_of_sound: Option<f64>,
    /// WCSPH: the stiffness (B for Tait, k for linear, in Pa) given directly instead of c.
    pub stiffness: Option<f64>,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            method: Method::Iisph,
            max_density_error: 0.001,
            min_iterations: 2,
            max_iterations: 100,
            omega: 0.5,
            warm_start: 1.0,
            error_measure: ErrorMeasure::Compression,
            equation: Equation::Tait,
            speed_of_sound: None,
            stiffness: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeSettings {
    /// Simulated end time (s, default 2).
    pub end: f64,
    /// CFL number λ in Δt = λ · 2r / max|v| (default 0.4).
    pub cfl: f64,
    /// Smallest time step (s, default 1e-5).
    pub dt_min: f64,
    /// Largest time step (s, default 0.005).
    pub dt_max: f64,
    /// λ_p in Δt ≤ λ_p · 2r / √(2 p̄ / ρ0), p̄ the mean pressure of the last step (default
    /// 0.4; IISPH only). √(p/ρ0) is the speed at which the pressure's stiffness acts on the
    /// particle lattice: steps past about 0.6 spacings per such time let a deep column at rest
    /// grow a lattice mode at its floor by 1.5–2× per step (measured: unstable at 4–5 ms in
    /// 30 layers, 3 ms in 60, stable at 5 ms in 10). 2 p̄ is the deepest pressure of a column
    /// at rest, and unlike the largest pressure it does not jump with a single splash.
    pub pressure_cfl: f64,
    /// Fixed time step (s); when set, CFL is not used (default: unset).
    pub dt: Option<f64>,
}

impl Default for TimeSettings {
    fn default() -> Self {
        TimeSettings {
            end: 2.0,
            cfl: 0.4,
            dt_min: 1e-5,
            dt_max: 0.005,
            pressure_cfl: 0.4,
            dt: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSettings {
    /// Frames per simulated second (default 30).
    pub fps: f64,
    /// Frame formats: any of "ply", "vtk", "bgeo", "png" (default ["ply"]).
    pub formats: Vec<Format>,
    /// Point attributes written besides positions in PLY and VTK frames: any of "velocity",
    /// "density", "pressure", "id" (default all four).
    pub attributes: Vec<String>,
    /// Probes are sampled every this many simulated seconds (0: after every step).
    pub probe_dt: f64,
}

/// Point attributes a frame can carry.
pub const ATTRIBUTES: [&str; 4] = ["velocity", "density", "pressure", "id"];

impl OutputSettings {
    pub fn has_format(&self, f: Format) -> bool {
        self.formats.contains(&f)
    }
    pub fn has_attribute(&self, a: &str) -> bool {
        self.attributes.iter().any(|x| x == a)
    }
}

/// `[render]`: the offline PNG renderer's camera and colouring. Unset camera fields frame the
/// domain from the front (+z), slightly raised.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSettings {
    /// Image size in pixels (default 960 × 540).
    pub width: u32,
    pub height: u32,
    /// "speed" (default), "pressure" or "density".
    pub color_by: ColorBy,
    /// Colour scale [min, max] in the quantity's unit; default from the scene (speed: 0 to
    /// √(2 g H) of the tallest fluid block; pressure: 0 to ρ0 g H; density: ±1 % of ρ0).
    pub range: Option<[f64; 2]>,
    /// Camera position and the point it looks at (m).
    pub eye: Option<[f64; 3]>,
    pub target: Option<[f64; 3]>,
    /// Vertical field of view (degrees, default 35).
    pub fov: f64,
    /// Frames in the contact sheet (default 6; 0 for none).
    pub contact_sheet: usize,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 960,
            height: 540,
            color_by: ColorBy::Speed,
            range: None,
            eye: None,
            target: None,
            fov: 35.0,
            contact_sheet: 6,
        }
    }
}

impl SolverSettings {
    /// The WCSPH speed of sound for a scene: given, from a given stiffness, or 10 √(2 g H).
    pub fn sound_speed(&self, scene: &Scene) -> f64 {
        let rho0 = scene.physics.rest_density;
        let tait = self.equation == Equation::Tait;
        if let Some(c) = self.speed_of_sound {
            c
        } else if let Some(k) = self.stiffness {
            if tait {
                (7.0 * k / rho0).sqrt()
            } else {
                (k / rho0).sqrt()
            }
        } else {
            10.0 * scene.drop_speed().max(0.1)
        }
    }

    /// B (Tait) or k (linear) in Pa.
    pub fn eos_stiffness(&self, scene: &Scene) -> f64 {
        if let Some(k) = self.stiffness {
            return k;
        }
        let c = self.sound_speed(scene);
        let rho0 = scene.physics.rest_density;
        if self.equation == Equation::Linear {
            rho0 * c * c
        } else {
            rho0 * c * c / 7.0
        }
    }
}

impl Default for OutputSettings {
    fn default() -> Self {
        OutputSettings {
            fps: 30.0,
            formats: vec![Format::Ply],
            attributes: ATTRIBUTES.iter().map(|a| a.to_string()).collect(),
            probe_dt: 0.0,
        }
    }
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
    /// The loaded, placed and checked mesh.
    #[serde(skip)]
    pub geometry: Option<std::sync::Arc<crate::geometry::TriMesh>>,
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
}

/// A whole scene as read from TOML.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    #[serde(default = "default_name")]
    pub name: String,
    /// The closed box; its six walls are sampled with boundary particles.
    pub domain: Aabb,
    pub fluid: Vec<FluidBlock>,
    /// Static boxes inside the domain, sampled like the walls.
    #[serde(default)]
    pub obstacle: Vec<Obstacle>,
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
    /// Lattice spacing d = 2r (m).
    pub fn spacing(&self) -> f64 {
        2.0 * self.physics.particle_radius
    }

    /// √(2 |g| H) for the tallest fluid block: the speed scale of a collapsing column (m/s).
    pub fn drop_speed(&self) -> f64 {
        let g = self
            .physics
            .gravity
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt();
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
        let fluid: f64 = self
            .fluid
            .iter()
            .map(|f| {
                let b = f.aabb();
                (0..3)
                    .map(|a| ((b.max[a] - b.min[a]) / d).max(0.0))
                    .product::<f64>()
            })
            .sum();
        let e = self.domain.extent();
        let layers = WALL_LAYERS as f64;
        let outer: f64 = (0..3).map(|a| e[a] / d + 2.0 * layers).product();
        let inner: f64 = (0..3).map(|a| e[a] / d).product();
        fluid + (outer - inner)
    }
}
