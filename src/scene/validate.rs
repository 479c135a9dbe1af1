//! The checks a parsed scene must pass: each names the field, the value and what would work.

use super::*;
use crate::error::{Error, Result};

/// The most particles (fluid + boundary) a run can index, whatever the memory; below it a
/// scene is held to this machine's memory (`crate::footprint`).
pub const MAX_PARTICLES: usize = 1 << 31;

impl Scene {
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
        if !(p.smagorinsky.is_finite() && (0.0..=1.0).contains(&p.smagorinsky)) {
            return fail(format!(
                "physics.smagorinsky = {} must lie in [0, 1] (0: off; 0.12 is the usual constant)",
                p.smagorinsky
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
        if self.fluid.is_empty() && self.emitter.is_empty() {
            return fail("no [[fluid]] block and no [[emitter]]: add at least one".into());
        }
        let eps = 1e-9 * (1.0 + dom.extent().iter().fold(0.0f64, |m, &x| m.max(x.abs())));
        for (k, block) in self.fluid.iter().enumerate() {
            let b = block.aabb();
            let f = &b;
            if !finite3(&f.min) || !finite3(&f.max) || !finite3(&block.velocity) {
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
            let o_box = o.aabb();
            let o = &o_box;
            let mesh = &self.obstacle[k].mesh;
            if !finite3(&o.min) || !finite3(&o.max) {
                return fail(format!("obstacle[{k}]: min and max must be finite"));
            }
            for a in 0..3 {
                if o.max[a] <= o.min[a] {
                    return fail(format!("obstacle[{k}]: max must exceed min on every axis"));
                }
                if o.min[a] < dom.min[a] - eps || o.max[a] > dom.max[a] + eps {
                    if let Some(mesh) = mesh {
                        let axis = "xyz".as_bytes()[a] as char;
                        return fail(format!(
                            "obstacle[{k}]: mesh {mesh:?} as placed spans {axis} = [{:.4}, {:.4}] but the domain is [{}, {}]: the mesh is larger than the domain or placed outside it; scale or translate it",
                            o.min[a], o.max[a], dom.min[a], dom.max[a]
                        ));
                    }
                    return fail(format!(
                        "obstacle[{k}] reaches outside the domain: keep obstacles inside it"
                    ));
                }
            }
        }
        if let Some(problem) = self.motion_problem() {
            return fail(problem);
        }
        let valid_name = |n: &str| {
            !n.is_empty()
                && n.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        let mut obstacle_names = std::collections::HashSet::new();
        for (k, o) in self.obstacle.iter().enumerate() {
            if let Some(n) = &o.name {
                if !valid_name(n) {
                    return fail(format!(
                        "obstacle[{k}].name = {n:?}: use letters, digits, '_' and '-'"
                    ));
                }
                if !obstacle_names.insert(n.as_str()) {
                    return fail(format!(
                        "obstacle[{k}].name = {n:?} is used twice: give each obstacle its own name"
                    ));
                }
            }
        }
        let mut probe_names = std::collections::HashSet::new();
        for (k, pr) in self.probe.iter().enumerate() {
            let n = &pr.name;
            if !valid_name(n) {
                return fail(format!(
                    "probe[{k}].name = {n:?}: use letters, digits, '_' and '-' (e.g. \"P1\")"
                ));
            }
            if !probe_names.insert(n.as_str()) {
                return fail(format!(
                    "probe {n:?} is named twice: give each probe its own name"
                ));
            }
            let Some(kind) = ProbeKind::parse(&pr.kind) else {
                return fail(format!(
                    "probe {n:?}: kind = {:?} is not one of {:?}",
                    pr.kind,
                    ProbeKind::NAMES
                ));
            };
            if kind != ProbeKind::Force {
                if !finite3(&pr.at) {
                    return fail(format!("probe {n:?}: `at` must be finite"));
                }
                // A height gauge's line only needs x and z inside.
                let axes: &[usize] = if kind == ProbeKind::Height {
                    &[0, 2]
                } else {
                    &[0, 1, 2]
                };
                for &a in axes {
                    if pr.at[a] < dom.min[a] - eps || pr.at[a] > dom.max[a] + eps {
                        return fail(format!(
                            "probe {n:?}: at = {:?} is outside the domain ({:?} to {:?}): put it inside",
                            pr.at, dom.min, dom.max
                        ));
                    }
                }
            } else {
                match &pr.obstacle {
                    None => {
                        return fail(format!(
                            "probe {n:?} is a force probe but names no obstacle: add obstacle = \"NAME\" and give that obstacle the name"
                        ))
                    }
                    Some(o) if !obstacle_names.contains(o.as_str()) => {
                        let known: Vec<&str> = obstacle_names.iter().copied().collect();
                        return fail(format!(
                            "probe {n:?} names obstacle {o:?}, which no obstacle is called (named obstacles: {known:?})"
                        ));
                    }
                    _ => {}
                }
            }
            if let Some(nv) = pr.normal {
                let len = nv.iter().map(|c| c * c).sum::<f64>().sqrt();
                if !(len.is_finite() && len > 0.0) {
                    return fail(format!(
                        "probe {n:?}: normal = {nv:?} must be a non-zero direction (into the fluid)"
                    ));
                }
            }
            if let Some(c) = pr.about {
                if kind != ProbeKind::Force || !c.iter().all(|v| v.is_finite()) {
                    return fail(format!(
                        "probe {n:?}: about = {c:?} is the point a force probe's torque is taken about: give it to a force probe, with finite coordinates"
                    ));
                }
            }
            if let Some(r) = pr.radius {
                if !(r.is_finite() && r > 0.0) {
                    return fail(format!(
                        "probe {n:?}: radius = {r} must be a positive length (m)"
                    ));
                }
            }
        }
        if let Some(message) = self.flows_problem() {
            return fail(message);
        }
        let pdt = self.output.probe_dt;
        if !(pdt.is_finite() && pdt >= 0.0) {
            return fail(format!(
                "output.probe_dt = {pdt} must be 0 (every step) or a positive time (s)"
            ));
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
        for (name, v, what) in [
            (
                "shifting",
                s.shifting,
                "a coefficient (6 by default, 0 for none)",
            ),
            (
                "expansion_time",
                s.expansion_time,
                "a time in seconds (1 by default, 0 for never)",
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return fail(format!("solver.{name} = {v} must be {what}"));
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
        if let Some(available) = super::footprint::available_memory() {
            let f = super::footprint::Footprint::of(self, 1);
            if f.host_bytes > available {
                return fail(format!(
                    "about {:.0} fluid + {:.0} wall particles at particle_radius = {} m need about {} of memory, and this machine has {} available: use a larger radius (particle_radius = {:.2e} m fits) or a smaller domain",
                    f.fluid,
                    f.boundary,
                    p.particle_radius,
                    super::footprint::bytes(f.host_bytes),
                    super::footprint::bytes(available),
                    f.radius_within(self, available)
                ));
            }
        }
        let estimate = self.estimated_particles();
        if estimate > MAX_PARTICLES as f64 {
            return fail(format!(
                "about {estimate:.0} particles at particle_radius = {} m exceeds the {MAX_PARTICLES} a run can index: use a larger radius or a smaller domain",
                p.particle_radius
            ));
        }
        Ok(())
    }
}

impl Scene {
    /// The first problem with `domain.open`, the emitters or the sinks, as a message naming it
    /// and what would work.
    fn flows_problem(&self) -> Option<String> {
        let dom = &self.domain;
        let d = self.spacing();
        for (k, face) in dom.open.iter().enumerate() {
            if !FACES.contains(&face.as_str()) {
                return Some(format!(
                    "domain.open[{k}] = {face:?} is not a face: use any of {FACES:?}"
                ));
            }
            if dom.open[..k].contains(face) {
                return Some(format!("domain.open names {face:?} twice"));
            }
        }
        if let Some(c) = self.crystal() {
            let s = crate::lattice::Crystal::unstretched_step(d);
            for a in 0..3 {
                let stretch = c.step[a] / s - 1.0;
                if stretch.abs() > crate::lattice::MAX_STRETCH {
                    let n = c.layers[a] as f64;
                    return Some(format!(
                        "physics.lattice = \"bcc\": the domain's {} extent ({} m) holds {n} layers of the crystal only stretched by {:+.1} %, past the {} % at which it stays stable under pressure: make it about {:.4} or {:.4} m, or use the default lattice (\"cubic\")",
                        ["x", "y", "z"][a],
                        dom.max[a] - dom.min[a],
                        100.0 * stretch,
                        100.0 * crate::lattice::MAX_STRETCH,
                        n * s,
                        (n + stretch.signum()) * s
                    ));
                }
            }
        }
        let finite3 = |v: &[f64; 3]| v.iter().all(|c| c.is_finite());
        for (k, e) in self.emitter.iter().enumerate() {
            let who = match &e.name {
                Some(n) => format!("emitter {n:?}"),
                None => format!("emitter[{k}]"),
            };
            if !finite3(&e.center) || !finite3(&e.normal) {
                return Some(format!("{who}: center and normal must be finite"));
            }
            let len = e.normal.iter().map(|c| c * c).sum::<f64>().sqrt();
            if len == 0.0 {
                return Some(format!(
                    "{who}: normal = {:?} must be a non-zero direction (the way the water leaves)",
                    e.normal
                ));
            }
            let wide = match (e.shape.as_str(), e.size.as_slice()) {
                ("rect", [w, h]) => w.min(*h),
                ("circle", [diameter]) => *diameter,
                ("rect" | "circle", _) => {
                    return Some(format!(
                        "{who}: size = {:?} does not fit shape = {:?}: a rect takes size = [w, h], a circle size = [diameter] (m)",
                        e.size, e.shape
                    ))
                }
                (other, _) => {
                    return Some(format!(
                        "{who}: shape = {other:?} is not one of [\"rect\", \"circle\"]"
                    ))
                }
            };
            if !(wide.is_finite() && wide >= d) {
                return Some(format!(
                    "{who}: size = {:?} must be at least one particle spacing (2r = {d} m) across, or the nozzle holds no particle",
                    e.size
                ));
            }
            if !(e.speed.is_finite() && e.speed > 0.0) {
                return Some(format!(
                    "{who}: speed = {} must be a positive speed (m/s)",
                    e.speed
                ));
            }
            let end = e.end.unwrap_or(self.time.end);
            if !(e.start.is_finite() && e.start >= 0.0 && end.is_finite() && end > e.start) {
                return Some(format!(
                    "{who}: start = {} and end = {end} must satisfy 0 ≤ start < end (s)",
                    e.start
                ));
            }
            if (0..3).any(|a| e.center[a] <= dom.min[a] || e.center[a] >= dom.max[a]) {
                return Some(format!(
                    "{who}: center = {:?} is outside the domain ({:?} to {:?}): put the nozzle inside",
                    e.center, dom.min, dom.max
                ));
            }
        }
        for (k, sink) in self.sink.iter().enumerate() {
            let who = match &sink.name {
                Some(n) => format!("sink {n:?}"),
                None => format!("sink[{k}]"),
            };
            if !finite3(&sink.min)
                || !finite3(&sink.max)
                || (0..3).any(|a| sink.min[a] >= sink.max[a])
            {
                return Some(format!(
                    "{who}: min = {:?} and max = {:?} must be finite with min < max on every axis",
                    sink.min, sink.max
                ));
            }
            if (0..3).any(|a| sink.max[a] <= dom.min[a] || sink.min[a] >= dom.max[a]) {
                return Some(format!(
                    "{who} lies wholly outside the domain ({:?} to {:?}): it would remove nothing",
                    dom.min, dom.max
                ));
            }
        }
        None
    }
}
