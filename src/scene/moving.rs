//! The checks of moving obstacles and a moving domain (`motion.rs` has the motions).

use super::Scene;

impl Scene {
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
        let Some(motion) = &dom.motion else {
            return None;
        };
        if let Some(problem) = motion.problem() {
            return Some(format!("domain.motion: {problem}"));
        }
        let turns = motion
            .keyframes
            .first()
            .is_some_and(|f| motion.keyframes.iter().any(|r| r[4..] != f[4..]));
        if motion.rotate.is_some() || turns {
            return Some(
                "domain.motion: the domain can only translate so far; remove rotate (a swinging tank is not supported yet)".into(),
            );
        }
        if !dom.open.is_empty() || !self.emitter.is_empty() || !self.sink.is_empty() {
            return Some(
                "domain.motion: a moving domain cannot have open faces, emitters or sinks yet; remove them or the motion".into(),
            );
        }
        if self.obstacle.iter().any(|o| o.motion.is_some()) {
            return Some(
                "domain.motion: a moving domain with moving obstacles is not supported yet; move one or the other".into(),
            );
        }
        None
    }
}
