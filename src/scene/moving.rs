//! The checks of moving obstacles, floating bodies and a moving domain (`motion/` has the
//! motions, `bodies/` the bodies).

use super::Scene;

impl Scene {
    /// How the obstacle `o` of the scene moves: by its own motion (in a moving domain, given in
    /// the domain's frame), or, in a moving domain, with the domain (a fixed obstacle rides with
    /// its tank).
    pub fn obstacle_motion(&self, o: &super::Obstacle) -> Option<crate::motion::Motion> {
        let domain = self.domain.motion.as_ref();
        match (&o.motion, domain) {
            (Some(own), Some(frame)) => Some(crate::motion::Motion {
                frame: Some(Box::new(frame.clone())),
                ..own.clone()
            }),
            (Some(own), None) => Some(own.clone()),
            (None, frame) => frame.cloned(),
        }
    }

    /// Each obstacle's motion (`obstacle_motion`), of a scene whose obstacles after the first
    /// `fixed` are floating bodies' (which move by their own).
    pub fn obstacle_motions(&self, fixed: usize) -> Vec<Option<crate::motion::Motion>> {
        let own = |(k, o): (usize, &super::Obstacle)| match k < fixed {
            true => self.obstacle_motion(o),
            false => o.motion.clone(),
        };
        self.obstacle.iter().enumerate().map(own).collect()
    }

    /// The first problem with the scene's motions, as a message naming it and what would work.
    pub(super) fn motion_problem(&self) -> Option<String> {
        let (dom, eps) = (&self.domain, 1e-9);
        for (k, o) in self.obstacle.iter().enumerate() {
            let Some(motion) = &o.motion else { continue };
            if let Some(problem) = motion.problem() {
                return Some(format!("obstacle[{k}].motion: {problem}"));
            }
            if o.invert {
                return Some(format!(
                    "obstacle[{k}]: an inverted mesh (a container) cannot move yet; move the fluid's obstacles instead"
                ));
            }
            let b = o.aabb();
            let (below, above) = motion.reach();
            for a in 0..3 {
                if b.min[a] - below[a] < dom.min[a] - eps || b.max[a] + above[a] > dom.max[a] + eps
                {
                    let axis = "xyz".as_bytes()[a] as char;
                    return Some(format!(
                        "obstacle[{k}].motion: its translation takes it to {axis} = [{:.4}, {:.4}], outside the domain's [{}, {}]: shorten the stroke or move the obstacle in",
                        b.min[a] - below[a], b.max[a] + above[a], dom.min[a], dom.max[a]
                    ));
                }
            }
        }
        if let Some(problem) = self.body_problem() {
            return Some(problem);
        }
        let Some(motion) = &dom.motion else {
            return None;
        };
        if let Some(problem) = motion.problem() {
            return Some(format!("domain.motion: {problem}"));
        }
        if !dom.open.is_empty() || !self.emitter.is_empty() || !self.sink.is_empty() {
            return Some(
                "domain.motion: a moving domain cannot have open faces, emitters or sinks yet; remove them or the motion".into(),
            );
        }
        None
    }

    /// The first problem with the floating bodies: a box that is empty or leaves the domain,
    /// a density or velocity that is not a positive or finite number.
    fn body_problem(&self) -> Option<String> {
        let dom = &self.domain;
        for (k, body) in self.body.iter().enumerate() {
            let at = format!("body[{k}] ({})", body.label(k));
            let (b, density, velocity) = (body.as_obstacle().aabb(), body.density, body.velocity);
            if !(density.is_finite() && density > 0.0) {
                return Some(format!(
                    "{at}: density = {density} must be a positive number of kg/m³ (water is 1000)"
                ));
            }
            if velocity.iter().any(|v| !v.is_finite()) {
                return Some(format!("{at}: velocity {velocity:?} must be finite"));
            }
            for a in 0..3 {
                let axis = "xyz".as_bytes()[a] as char;
                if !(b.min[a] < b.max[a]) {
                    return Some(format!(
                        "{at}: min.{axis} = {} must be below max.{axis} = {}",
                        b.min[a], b.max[a]
                    ));
                }
                if b.min[a] < dom.min[a] || b.max[a] > dom.max[a] {
                    return Some(format!(
                        "{at}: its box [{}, {}] along {axis} leaves the domain's [{}, {}]: move it inside",
                        b.min[a], b.max[a], dom.min[a], dom.max[a]
                    ));
                }
            }
            let d = 2.0 * self.physics.particle_radius;
            let thinnest = (0..3)
                .map(|a| b.max[a] - b.min[a])
                .fold(f64::INFINITY, f64::min);
            if thinnest < 2.0 * d {
                return Some(format!(
                    "{at}: it is {thinnest} m thin, less than two particle spacings ({}): make it thicker or the particles smaller",
                    2.0 * d
                ));
            }
        }
        None
    }
}
