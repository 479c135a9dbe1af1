//! Prescribed motion of obstacles (`[obstacle.motion]`): a sine translation and a sine swing
//! about an axis, each with its own period and phase. The box or mesh the scene gives is where
//! the obstacle is at t = 0, so a phase shifts the oscillation, not the start:
//!   offset(t) = A (sin(2πt/T + φ) − sin φ),
//!   angle(t)  = θ (sin(2πt/T_r + φ_r) − sin φ_r)  about `axis` through `center` (moving with
//!               the offset).
//! With `cycles` a motion stops after that many periods of each part and holds its pose (a
//! pulse, then rest). The domain may move too (`[domain.motion]`: a tank that sloshes or pitches).
//! Path-neutral: both paths move the samples with `Pose` (`place_samples`), and their contact
//! works in the body's frame (`docs/method.md#moving-obstacles`).

use glam::{DVec3, Mat3, Vec3};
use serde::{Deserialize, Serialize};

mod pose;
pub use pose::{place_samples, Pose};

/// An obstacle's motion; either part may be left out.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translate: Option<Oscillation>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotate: Option<Swing>,
    /// Periods of each part after which it stops and holds its pose (default: it never stops).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles: Option<f64>,
    /// Keyframes instead of sines: a CSV of rows `t, x, y, z, rx, ry, rz` (s, m, degrees about
    /// x, then y, then z, about the body's centre), linear in between, held before the first and
    /// after the last; the offset and angles are taken relative to the path's pose at t = 0.
    /// Relative to the scene file; made absolute when the scene loads.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// The path's rows, read when the scene loads.
    #[serde(skip)]
    pub keyframes: Vec<[f64; 7]>,
    /// The centre the path's angles turn about (the body's, set when the scene loads).
    #[serde(skip)]
    pub pivot: [f64; 3],
    /// The motion of the frame this one is given in (a moving domain's, for an obstacle that
    /// moves in it; `Scene::obstacle_motion`).
    #[serde(skip)]
    pub frame: Option<Box<Motion>>,
}

/// A sine translation: `amplitude` (m per axis), `period` (s), `phase` (radians).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Oscillation {
    pub amplitude: [f64; 3],
    pub period: f64,
    #[serde(default)]
    pub phase: f64,
}

/// A sine swing about `axis` through `center` (m, where it is at t = 0): `amplitude` (degrees),
/// `period` (s), `phase` (radians).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Swing {
    pub axis: [f64; 3],
    pub center: [f64; 3],
    pub amplitude: f64,
    pub period: f64,
    #[serde(default)]
    pub phase: f64,
}

fn angular(period: f64) -> f64 {
    2.0 * std::f64::consts::PI / period
}

impl Motion {
    /// The pose at time `t` (s).
    pub fn pose(&self, t: f64) -> Pose {
        let own = self.own_pose(t);
        match &self.frame {
            Some(frame) => own.within(&frame.pose(t)),
            None => own,
        }
    }

    /// The pose in the motion's own frame.
    fn own_pose(&self, t: f64) -> Pose {
        if !self.keyframes.is_empty() {
            return self.path_pose(t);
        }
        let v = |a: DVec3| a.as_vec3();
        // The time a part has run for, and whether it still runs.
        let run = |period: f64| match self.cycles {
            Some(n) if t >= n * period => (n * period, 0.0),
            _ => (t, 1.0),
        };
        let (mut offset, mut velocity) = (DVec3::ZERO, DVec3::ZERO);
        if let Some(o) = &self.translate {
            let (w, a) = (angular(o.period), DVec3::from_array(o.amplitude));
            let (t, moving) = run(o.period);
            offset = a * ((w * t + o.phase).sin() - o.phase.sin());
            velocity = a * (moving * w * (w * t + o.phase).cos());
        }
        let (mut rotation, mut center, mut spin) = (Mat3::IDENTITY, Vec3::ZERO, Vec3::ZERO);
        if let Some(s) = &self.rotate {
            let (w, amp) = (angular(s.period), s.amplitude.to_radians());
            let axis = DVec3::from_array(s.axis).normalize();
            let (t, moving) = run(s.period);
            let angle = amp * ((w * t + s.phase).sin() - s.phase.sin());
            let rate = moving * amp * w * (w * t + s.phase).cos();
            rotation = glam::DMat3::from_axis_angle(axis, angle).as_mat3();
            center = v(DVec3::from_array(s.center));
            spin = v(axis * rate);
        }
        Pose {
            rotation,
            center,
            offset: v(offset),
            velocity: v(velocity),
            spin,
        }
    }

    /// The path's (offset, rotation) at `t` relative to its pose at t = 0, in f64.
    fn path_place(&self, t: f64) -> (DVec3, glam::DMat3) {
        let at = |t: f64| -> [f64; 6] {
            let k = &self.keyframes;
            let i = k.partition_point(|r| r[0] <= t);
            if i == 0 {
                return std::array::from_fn(|c| k[0][c + 1]);
            }
            if i == k.len() {
                return std::array::from_fn(|c| k[i - 1][c + 1]);
            }
            let (a, b) = (&k[i - 1], &k[i]);
            let f = (t - a[0]) / (b[0] - a[0]);
            std::array::from_fn(|c| a[c + 1] + f * (b[c + 1] - a[c + 1]))
        };
        let rot = |r: [f64; 6]| {
            glam::DMat3::from_rotation_z(r[5].to_radians())
                * glam::DMat3::from_rotation_y(r[4].to_radians())
                * glam::DMat3::from_rotation_x(r[3].to_radians())
        };
        let (p0, p) = (at(0.0), at(t));
        let offset = DVec3::new(p[0] - p0[0], p[1] - p0[1], p[2] - p0[2]);
        (offset, rot(p) * rot(p0).transpose())
    }

    /// The pose on the path, its velocities the path's rates (central differences of 1 ms
    /// within a segment, so a pose between keyframes moves at the segment's speed).
    fn path_pose(&self, t: f64) -> Pose {
        let h = 5e-4;
        let (offset, rotation) = self.path_place(t);
        let ((o1, r1), (o0, r0)) = (self.path_place(t + h), self.path_place(t - h));
        let velocity = (o1 - o0) / (2.0 * h);
        // ω from Ṙ Rᵀ, whose skew part is [ω]×.
        let w = (r1 - r0) * rotation.transpose() / (2.0 * h);
        let spin = DVec3::new(
            w.y_axis.z - w.z_axis.y,
            w.z_axis.x - w.x_axis.z,
            w.x_axis.y - w.y_axis.x,
        ) * 0.5;
        Pose {
            rotation: rotation.as_mat3(),
            center: DVec3::from_array(self.pivot).as_vec3(),
            offset: offset.as_vec3(),
            velocity: velocity.as_vec3(),
            spin: spin.as_vec3(),
        }
    }

    /// Reads the path's CSV (`path`, resolved against `base`) into `keyframes`, with `pivot`
    /// the body's centre; the path becomes absolute. An error names the file and the row.
    pub fn load_path(
        &mut self,
        base: Option<&std::path::Path>,
        pivot: [f64; 3],
    ) -> Result<(), String> {
        let Some(path) = &self.path else {
            return Ok(());
        };
        let full = match base {
            Some(b) if std::path::Path::new(path).is_relative() => b.join(path),
            _ => std::path::PathBuf::from(path),
        };
        let text = std::fs::read_to_string(&full)
            .map_err(|e| format!("motion.path {path:?}: cannot read {} ({e})", full.display()))?;
        let mut rows = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty()
                || line.starts_with('#')
                || line.starts_with(|c: char| c.is_alphabetic())
            {
                continue;
            }
            let v: Vec<f64> = line
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| {
                    format!(
                        "motion.path {path:?}, line {}: not seven numbers: {line:?}",
                        n + 1
                    )
                })?;
            if v.len() != 7 || v.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "motion.path {path:?}, line {}: a row is t, x, y, z, rx, ry, rz (seven finite numbers): {line:?}",
                    n + 1
                ));
            }
            if rows.last().is_some_and(|r: &[f64; 7]| v[0] <= r[0]) {
                return Err(format!(
                    "motion.path {path:?}, line {}: times must increase",
                    n + 1
                ));
            }
            rows.push(std::array::from_fn(|c| v[c]));
        }
        if rows.len() < 2 {
            return Err(format!(
                "motion.path {path:?}: needs at least two keyframes"
            ));
        }
        self.path = Some(full.canonicalize().unwrap_or(full).display().to_string());
        self.keyframes = rows;
        self.pivot = pivot;
        Ok(())
    }

    /// What is wrong with the motion, if anything, as the end of a sentence that names it.
    pub fn problem(&self) -> Option<String> {
        if self.path.is_some() {
            if self.translate.is_some() || self.rotate.is_some() || self.cycles.is_some() {
                return Some(
                    "a path replaces translate, rotate and cycles: give one or the other".into(),
                );
            }
            return None;
        }
        let finite = |a: &[f64]| a.iter().all(|x| x.is_finite());
        if let Some(o) = &self.translate {
            if !(o.period.is_finite() && o.period > 0.0) {
                return Some(format!(
                    "translate.period = {} must be a positive time (s)",
                    o.period
                ));
            }
            if !finite(&o.amplitude) || !o.phase.is_finite() {
                return Some("translate: amplitude and phase must be finite".into());
            }
        }
        if let Some(s) = &self.rotate {
            if !(s.period.is_finite() && s.period > 0.0) {
                return Some(format!(
                    "rotate.period = {} must be a positive time (s)",
                    s.period
                ));
            }
            if !finite(&s.axis) || s.axis.iter().all(|&c| c == 0.0) {
                return Some(format!(
                    "rotate.axis = {:?} must be a finite, non-zero direction",
                    s.axis
                ));
            }
            if !finite(&s.center) || !s.amplitude.is_finite() || !s.phase.is_finite() {
                return Some("rotate: center, amplitude and phase must be finite".into());
            }
            if s.amplitude.abs() >= 90.0 {
                return Some(format!(
                    "rotate.amplitude = {}° swings a quarter turn or more each way: keep it below 90°",
                    s.amplitude
                ));
            }
        }
        if let Some(n) = self.cycles {
            if !(n.is_finite() && n > 0.0) {
                return Some(format!("cycles = {n} must be a positive number of periods"));
            }
        }
        if self.translate.is_none() && self.rotate.is_none() {
            return Some(
                "has neither translate nor rotate: give one, or remove [obstacle.motion]".into(),
            );
        }
        None
    }

    /// The farthest the translation takes the body from where it starts, per axis: (below,
    /// above), both ≥ 0.
    pub fn reach(&self) -> ([f64; 3], [f64; 3]) {
        let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
        if !self.keyframes.is_empty() {
            for t in self.keyframes.iter().map(|r| r[0]).chain([0.0]) {
                let o = self.path_place(t).0;
                for a in 0..3 {
                    hi[a] = f64::max(hi[a], o[a]);
                    lo[a] = f64::max(lo[a], -o[a]);
                }
            }
        }
        if let Some(o) = &self.translate {
            for a in 0..3 {
                let s = o.phase.sin();
                let (e1, e2) = (o.amplitude[a] * (1.0 - s), o.amplitude[a] * (-1.0 - s));
                hi[a] = e1.max(e2).max(0.0);
                lo[a] = (-e1.min(e2)).max(0.0);
            }
        }
        (lo, hi)
    }

    /// The farthest the translation takes the body from where it starts along any axis (m).
    pub fn reach_length(&self) -> f64 {
        let (lo, hi) = self.reach();
        (0..3).map(|a| lo[a].max(hi[a])).fold(0.0, f64::max)
    }

    /// The largest angle the motion turns the body from its start (radians), bounded above:
    /// a swing's angle is θ (sin(ωt + φ) − sin φ), at most θ (1 + |sin φ|); a path's relative
    /// rotation at most the sum of its rows' largest and its first row's |rx| + |ry| + |rz|.
    pub fn turn_bound(&self) -> f64 {
        if let Some(first) = self.keyframes.first() {
            let turn = |r: &[f64; 7]| r[4..].iter().map(|a| a.abs()).sum::<f64>();
            let most = self.keyframes.iter().map(turn).fold(0.0, f64::max);
            return (most + turn(first)).to_radians();
        }
        self.rotate.as_ref().map_or(0.0, |s| {
            (s.amplitude.abs() * (1.0 + s.phase.sin().abs())).to_radians()
        })
    }

    /// How far any point within `lo`, `hi` (the box at its start) can move under the motion
    /// (m): the translation's reach plus the turn's arc, ρ α for the corner farthest from the
    /// pivot (from a swing's axis), at most 2ρ. A rotating domain's grid is padded by it.
    pub fn sweep_length(&self, lo: [f64; 3], hi: [f64; 3]) -> f64 {
        // A point moves by offset + (R − I)(x₀ − c): the arc is about the pivot where the scene
        // places it, whatever the offset, and a swing's radius is the distance from its axis.
        let (pivot, axis) = match (&self.rotate, self.keyframes.is_empty()) {
            (Some(s), true) => (
                DVec3::from_array(s.center),
                DVec3::from_array(s.axis).normalize(),
            ),
            _ => (DVec3::from_array(self.pivot), DVec3::ZERO),
        };
        let rho = (0..8)
            .map(|c| {
                let pick = |a: usize| if c >> a & 1 == 0 { lo[a] } else { hi[a] };
                let r = DVec3::new(pick(0), pick(1), pick(2)) - pivot;
                (r - r.dot(axis) * axis).length()
            })
            .fold(0.0, f64::max);
        let turn = self.turn_bound();
        let arc = if turn >= std::f64::consts::PI {
            2.0 * rho
        } else {
            rho * turn
        };
        self.reach_length() + arc
    }
}

#[cfg(test)]
mod tests;
