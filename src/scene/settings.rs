//! The settings sections of a scene: `[solver]`, `[time]`, `[output]`, `[render]`, and the
//! choices they name (kernel, pressure model, error measure, state equation, frame format).

use serde::{Deserialize, Serialize};

use super::Scene;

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
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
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
    /// pressure, which carries the smooth hydrostatic part that Jacobi converges slowest;
    /// `docs/method.md#still-water-at-the-default-settings`).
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
    /// IISPH: the particle-shifting coefficient A (default 0: off). After
    /// each step a particle moves by −A d |v| Δt ∇C down its concentration gradient, capped at
    /// 0.1 d, which keeps the arrangement regular and its pressure quiet
    /// (`docs/method.md#particle-shifting`).
    pub shifting: f64,
    /// IISPH: the time (s) over which interior fluid that has expanded is recompressed to its
    /// rest density (default 1; 0: never), so that water keeps its volume through a splash
    /// (`docs/method.md#volume-through-a-splash`).
    pub expansion_time: f64,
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
            shifting: 0.0,
            expansion_time: 1.0,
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
    /// 0.4; IISPH only): longer steps let a deep column's lattice go unstable at its floor
    /// (`docs/method.md#still-water-at-the-default-settings`).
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
