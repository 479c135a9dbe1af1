//! Scene files (TOML) and the built-in presets.
//!
//! Every section but `domain`, `fluid` and `physics.particle_radius` has defaults; unknown keys
//! are an error that names them. `Scene::validate` turns a parsed file into errors that say
//! which field holds which bad value and what would work.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::{Error, Result};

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

/// A block of fluid filled on a lattice of spacing 2r.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FluidBlock {
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// Initial velocity (m/s, default 0).
    #[serde(default)]
    pub velocity: [f64; 3],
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
    /// Frame formats: any of "ply", "vtk", "png" (default ["ply"]).
    pub formats: Vec<Format>,
    /// Point attributes written besides positions in PLY and VTK frames: any of "velocity",
    /// "density", "pressure", "id" (default all four).
    pub attributes: Vec<String>,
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
        }
    }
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
    pub obstacle: Vec<Aabb>,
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
        toml: include_str!("../scenes/dam-break.toml"),
    },
    Preset {
        name: "hydrostatic",
        description: "a 0.3 m deep water column (30 layers) settling to rest in a narrow tank",
        toml: include_str!("../scenes/hydrostatic.toml"),
    },
    Preset {
        name: "double-dam-break",
        description: "SPlisHSPlasH's DoubleDamBreak: two blocks in opposite corners of a 3.1 m box colliding (r = 0.025 m)",
        toml: include_str!("../scenes/double-dam-break.toml"),
    },
    Preset {
        name: "drop",
        description: "a cube of water falling into a shallow pool",
        toml: include_str!("../scenes/drop.toml"),
    },
];

/// The largest number of particles (fluid + boundary) a scene may ask for on the CPU path;
/// beyond it the neighbour lists alone pass ~10 GiB.
pub const MAX_PARTICLES: usize = 20_000_000;

impl Scene {
    /// Parses TOML text; `origin` names the file or preset in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Scene> {
        let scene: Scene = toml::from_str(text).map_err(|e| Error::Scene {
            origin: origin.to_string(),
            message: describe_toml_error(text, &e),
        })?;
        scene.validate(origin)?;
        Ok(scene)
    }

    /// Reads a scene file.
    pub fn from_file(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::io("cannot read scene file", path, e))?;
        Scene::from_toml(&text, &path.display().to_string())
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

    /// Lattice spacing d = 2r (m).
    pub fn spacing(&self) -> f64 {
        2.0 * self.physics.particle_radius
    }

    /// Checks every value a run depends on; the message names the field, the value and what
    /// would work.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let fail = |message: String| {
            Err(Error::Scene {
                origin: origin.to_string(),
                message,
            })
        };
        let finite3 = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
        let p = &self.physics;
        if !(p.particle_radius.is_finite() && p.particle_radius > 0.0) {
            return fail(format!(
                "physics.particle_radius = {} must be a positive length in metres (e.g. 0.005)",
                p.particle_radius
            ));
        }
        if !(p.rest_density.is_finite() && p.rest_density > 0.0) {
            return fail(format!(
                "physics.rest_density = {} must be positive (kg/m³, water is 1000)",
                p.rest_density
            ));
        }
        if !finite3(&p.gravity) {
            return fail(format!("physics.gravity = {:?} must be finite", p.gravity));
        }
        if !(p.viscosity.is_finite() && p.viscosity >= 0.0) {
            return fail(format!(
                "physics.viscosity = {} must be zero or positive (m²/s)",
                p.viscosity
            ));
        }
        let d = self.spacing();
        let dom = &self.domain;
        if !finite3(&dom.min) || !finite3(&dom.max) {
            return fail("domain.min and domain.max must be finite".into());
        }
        for a in 0..3 {
            if dom.max[a] - dom.min[a] < d {
                return fail(format!(
                    "domain is {:.4} m along axis {} but must be at least one particle spacing (2r = {d} m) and max > min",
                    dom.max[a] - dom.min[a],
                    "xyz".as_bytes()[a] as char
                ));
            }
        }
        if self.fluid.is_empty() {
            return fail("no [[fluid]] block: add at least one".into());
        }
        let eps = 1e-9 * (1.0 + dom.extent().iter().fold(0.0f64, |m, &x| m.max(x.abs())));
        for (k, f) in self.fluid.iter().enumerate() {
            if !finite3(&f.min) || !finite3(&f.max) || !finite3(&f.velocity) {
                return fail(format!("fluid[{k}]: min, max and velocity must be finite"));
            }
            for a in 0..3 {
                let axis = "xyz".as_bytes()[a] as char;
                if f.min[a] < dom.min[a] - eps || f.max[a] > dom.max[a] + eps {
                    return fail(format!(
                        "fluid[{k}] spans {axis} = [{}, {}] but the domain is [{}, {}]: keep fluid blocks inside the domain",
                        f.min[a], f.max[a], dom.min[a], dom.max[a]
                    ));
                }
                if f.max[a] - f.min[a] < d * (1.0 - 1e-6) {
                    return fail(format!(
                        "fluid[{k}] is {:.4} m thick along {axis}, thinner than one particle spacing (2r = {d} m): it holds no particle",
                        f.max[a] - f.min[a]
                    ));
                }
            }
        }
        for (k, o) in self.obstacle.iter().enumerate() {
            if !finite3(&o.min) || !finite3(&o.max) {
                return fail(format!("obstacle[{k}]: min and max must be finite"));
            }
            for a in 0..3 {
                if o.max[a] <= o.min[a] {
                    return fail(format!("obstacle[{k}]: max must exceed min on every axis"));
                }
                if o.min[a] < dom.min[a] - eps || o.max[a] > dom.max[a] + eps {
                    return fail(format!(
                        "obstacle[{k}] reaches outside the domain: keep obstacles inside it"
                    ));
                }
            }
        }
        let s = &self.solver;
        if s.method == Method::Wcsph {
            if s.speed_of_sound.is_some() && s.stiffness.is_some() {
                return fail("give solver.speed_of_sound or solver.stiffness, not both".into());
            }
            for (name, v) in [
                ("speed_of_sound", s.speed_of_sound),
                ("stiffness", s.stiffness),
            ] {
                if let Some(v) = v {
                    if !(v.is_finite() && v > 0.0) {
                        return fail(format!("solver.{name} = {v} must be positive"));
                    }
                }
            }
        }
        if !(s.max_density_error.is_finite()
            && s.max_density_error > 0.0
            && s.max_density_error < 1.0)
        {
            return fail(format!(
                "solver.max_density_error = {} must be a fraction in (0, 1), e.g. 0.001 for 0.1 %",
                s.max_density_error
            ));
        }
        if s.max_iterations == 0 || s.min_iterations > s.max_iterations {
            return fail(format!(
                "solver.min_iterations = {} and max_iterations = {} need 1 ≤ max and min ≤ max",
                s.min_iterations, s.max_iterations
            ));
        }
        if !(s.omega.is_finite() && s.omega > 0.0 && s.omega <= 1.0) {
            return fail(format!(
                "solver.omega = {} must lie in (0, 1] (0.5 is the usual)",
                s.omega
            ));
        }
        if !(s.warm_start.is_finite() && (0.0..=1.0).contains(&s.warm_start)) {
            return fail(format!(
                "solver.warm_start = {} must lie in [0, 1]",
                s.warm_start
            ));
        }
        let t = &self.time;
        if !(t.end.is_finite() && t.end > 0.0) {
            return fail(format!(
                "time.end = {} must be a positive time in seconds",
                t.end
            ));
        }
        if !(t.pressure_cfl.is_finite() && t.pressure_cfl > 0.0 && t.pressure_cfl <= 1.0) {
            return fail(format!(
                "time.pressure_cfl = {} must lie in (0, 1] (0.4 is the default)",
                t.pressure_cfl
            ));
        }
        if !(t.cfl.is_finite() && t.cfl > 0.0 && t.cfl <= 1.0) {
            return fail(format!(
                "time.cfl = {} must lie in (0, 1] (0.4 is the default)",
                t.cfl
            ));
        }
        if !(t.dt_min.is_finite() && t.dt_min > 0.0 && t.dt_max.is_finite() && t.dt_min <= t.dt_max)
        {
            return fail(format!(
                "time.dt_min = {} and time.dt_max = {} need 0 < dt_min ≤ dt_max",
                t.dt_min, t.dt_max
            ));
        }
        if let Some(dt) = t.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return fail(format!(
                    "time.dt = {dt} must be a positive time step in seconds"
                ));
            }
        }
        let o = &self.output;
        if !(o.fps.is_finite() && o.fps > 0.0) {
            return fail(format!("output.fps = {} must be positive", o.fps));
        }
        for a in &o.attributes {
            if !ATTRIBUTES.contains(&a.as_str()) {
                return fail(format!(
                    "output.attributes has \"{a}\"; supported attributes: \"velocity\", \"density\", \"pressure\", \"id\""
                ));
            }
        }
        let r = &self.render;
        if !(16..=8192).contains(&r.width) || !(16..=8192).contains(&r.height) {
            return fail(format!(
                "render.width = {} and render.height = {} must be between 16 and 8192 pixels",
                r.width, r.height
            ));
        }
        if let Some([lo, hi]) = r.range {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return fail(format!(
                    "render.range = [{lo}, {hi}] needs finite min < max"
                ));
            }
        }
        if !(r.fov.is_finite() && r.fov > 1.0 && r.fov < 170.0) {
            return fail(format!(
                "render.fov = {} must be between 1 and 170 degrees",
                r.fov
            ));
        }
        let finite3 = |v: &Option<[f64; 3]>| v.is_none_or(|v| v.iter().all(|c| c.is_finite()));
        if !finite3(&r.eye) || !finite3(&r.target) {
            return fail("render.eye and render.target must be finite".into());
        }
        if let (Some(e), Some(t)) = (r.eye, r.target) {
            if e == t {
                return fail("render.eye and render.target must differ".into());
            }
        }
        let estimate = self.estimated_particles();
        if estimate > MAX_PARTICLES as f64 {
            return fail(format!(
                "about {:.0} particles at particle_radius = {} m exceeds the limit of {MAX_PARTICLES}: use a larger radius or a smaller domain",
                estimate, p.particle_radius
            ));
        }
        Ok(())
    }

    /// Fluid plus boundary particle count estimated from volumes, before sampling.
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
            .map(|b| b.max[1] - b.min[1])
            .fold(0.0, f64::max);
        (2.0 * g * h).sqrt()
    }

    pub fn estimated_particles(&self) -> f64 {
        let d = self.spacing();
        let fluid: f64 = self
            .fluid
            .iter()
            .map(|f| {
                (0..3)
                    .map(|a| ((f.max[a] - f.min[a]) / d).max(0.0))
                    .product::<f64>()
            })
            .sum();
        let e = self.domain.extent();
        let layers = crate::sampling::WALL_LAYERS as f64;
        let outer: f64 = (0..3).map(|a| e[a] / d + 2.0 * layers).product();
        let inner: f64 = (0..3).map(|a| e[a] / d).product();
        fluid + (outer - inner)
    }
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
