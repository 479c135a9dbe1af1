//! A moving domain's walls for a floating body: the body taken into the frame they stand
//! still in, and back (`RigidBody::advance`).

use glam::{DQuat, DVec3};

use super::{d3, RigidBody};
use crate::motion::Pose;

/// A moving domain's pose where a step ends, in f64: x = offset + center + R (x₀ − center),
/// moving at velocity + spin × (x − center − offset), as `Pose`.
#[derive(Clone, Copy, Debug)]
pub struct WallFrame {
    turn: DQuat,
    center: DVec3,
    offset: DVec3,
    velocity: DVec3,
    spin: DVec3,
}

impl WallFrame {
    pub fn of(p: &Pose) -> WallFrame {
        WallFrame {
            turn: DQuat::from_mat3(&p.rotation.as_dmat3()).normalize(),
            center: p.center.as_dvec3(),
            offset: p.offset.as_dvec3(),
            velocity: p.velocity.as_dvec3(),
            spin: p.spin.as_dvec3(),
        }
    }

    fn velocity_at(&self, x: DVec3) -> DVec3 {
        self.velocity + self.spin.cross(x - self.center - self.offset)
    }
}

impl RigidBody {
    /// The state seen from the walls' frame `f` (where they stand as the scene placed them),
    /// its velocities relative to theirs; `from_frame` is the way back.
    pub(super) fn to_frame(&mut self, f: &WallFrame) {
        let (x, v, w) = (
            d3(self.state.position),
            d3(self.state.velocity),
            self.spin(),
        );
        let back = f.turn.conjugate();
        let relative = v - f.velocity_at(x);
        self.set_state(
            f.center + back * (x - f.center - f.offset),
            back * relative,
            back * self.orientation(),
            back * (w - f.spin),
        );
    }

    pub(super) fn from_frame(&mut self, f: &WallFrame) {
        let (x, v, w) = (
            d3(self.state.position),
            d3(self.state.velocity),
            self.spin(),
        );
        let x = f.offset + f.center + f.turn * (x - f.center);
        self.set_state(
            x,
            f.turn * v + f.velocity_at(x),
            f.turn * self.orientation(),
            f.turn * w + f.spin,
        );
    }

    /// Puts the centre at `x` moving at `v`, the orientation `q` spinning at `w`.
    fn set_state(&mut self, x: DVec3, v: DVec3, q: DQuat, w: DVec3) {
        let q = q.normalize();
        self.state.position = x.to_array();
        self.state.velocity = v.to_array();
        self.state.orientation = [q.w, q.x, q.y, q.z];
        let r = self.rotation();
        self.state.angular_momentum = (r * self.inertia * r.transpose() * w).to_array();
    }
}
