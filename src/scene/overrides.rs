//! Settings given on the command line over a scene's own: what `wgsph run` takes as flags and
//! what a sweep's plan writes into each job's command (`Overrides::to_args` is the inverse of
//! the flags' parse, so a planned run is the run the in-process sweep makes).

use serde::{Deserialize, Serialize};

use super::{Format, Method, Scene};

/// Each `Some` replaces the scene's setting.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Overrides {
    /// `time.end` (s).
    pub end_time: Option<f64>,
    /// `physics.particle_radius` (m).
    pub particle_radius: Option<f64>,
    /// `solver.method`.
    pub method: Option<Method>,
    /// `physics.lattice`.
    #[serde(default)]
    pub lattice: Option<crate::lattice::Lattice>,
    /// `solver.max_density_error` (η, a fraction).
    pub eta: Option<f64>,
    /// `solver.speed_of_sound` (m/s); clears `solver.stiffness`, which would take precedence.
    pub speed_of_sound: Option<f64>,
    /// `time.cfl`.
    pub cfl: Option<f64>,
    /// `output.fps`.
    pub fps: Option<f64>,
    /// `output.formats`; an empty list writes no frame files (stats.csv keeps its rows).
    pub formats: Option<Vec<Format>>,
    /// `output.attributes`.
    pub attributes: Option<Vec<String>>,
}

impl Overrides {
    /// Applies every override to `scene`.
    pub fn apply(&self, scene: &mut Scene) {
        if let Some(t) = self.end_time {
            scene.time.end = t;
        }
        if let Some(r) = self.particle_radius {
            scene.physics.particle_radius = r;
        }
        if let Some(m) = self.method {
            scene.solver.method = m;
        }
        if let Some(l) = self.lattice {
            scene.physics.lattice = l;
        }
        if let Some(eta) = self.eta {
            scene.solver.max_density_error = eta;
        }
        if let Some(c) = self.speed_of_sound {
            scene.solver.speed_of_sound = Some(c);
            scene.solver.stiffness = None;
        }
        if let Some(c) = self.cfl {
            scene.time.cfl = c;
        }
        if let Some(f) = self.fps {
            scene.output.fps = f;
        }
        if let Some(f) = &self.formats {
            scene.output.formats = f.clone();
        }
        if let Some(a) = &self.attributes {
            scene.output.attributes = a.clone();
        }
    }

    /// The `wgsph run` flags that give these overrides (f64 in Rust's shortest round-trip
    /// form, so the parse gives back the same bits).
    pub fn to_args(&self) -> Vec<String> {
        let mut a = Vec::new();
        let mut num = |flag: &str, v: Option<f64>| {
            if let Some(v) = v {
                a.push(flag.to_string());
                a.push(format!("{v}"));
            }
        };
        num("--end-time", self.end_time);
        num("--particle-radius", self.particle_radius);
        num("--eta", self.eta);
        num("--speed-of-sound", self.speed_of_sound);
        num("--cfl", self.cfl);
        num("--fps", self.fps);
        if let Some(m) = self.method {
            a.push("--method".into());
            a.push(m.name().into());
        }
        if let Some(l) = self.lattice {
            a.push("--lattice".into());
            a.push(l.name().into());
        }
        match self.formats.as_deref() {
            Some([]) => a.push("--no-frames".into()),
            Some(f) => {
                a.push("--format".into());
                let names: Vec<String> = f
                    .iter()
                    .map(|f| {
                        serde_json::to_value(f)
                            .ok()
                            .and_then(|v| v.as_str().map(String::from))
                            .unwrap_or_default()
                    })
                    .collect();
                a.push(names.join(","));
            }
            None => {}
        }
        if let Some(at) = &self.attributes {
            a.push("--attributes".into());
            a.push(at.join(","));
        }
        a
    }
}
