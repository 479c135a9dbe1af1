//! A rigid body's pose at one time, and the frames the contact and its checks work in.

use glam::{Mat3, Vec3};

/// A rigid body's pose and velocity at one time: x = offset + center + R (x₀ − center) for a
/// point x₀ of the body as the scene places it, moving at velocity + spin × (x − center −
/// offset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub rotation: Mat3,
    pub center: Vec3,
    pub offset: Vec3,
    pub velocity: Vec3,
    pub spin: Vec3,
}

impl Pose {
    /// Where the body's point `x0` (scene placement) is.
    #[inline]
    pub fn place(&self, x0: Vec3) -> Vec3 {
        self.offset + self.center + self.rotation * (x0 - self.center)
    }

    /// The body's velocity at the point `x` (where it is now).
    #[inline]
    pub fn velocity_at(&self, x: Vec3) -> Vec3 {
        self.velocity + self.spin.cross(x - self.center - self.offset)
    }

    /// The point `x` in the body's frame: where it would be had the body not moved.
    #[inline]
    pub fn to_body(&self, x: Vec3) -> Vec3 {
        self.center + self.rotation.transpose() * (x - self.center - self.offset)
    }

    /// A direction (a velocity) from the world into the body's frame, and back.
    #[inline]
    pub fn dir_to_body(&self, v: Vec3) -> Vec3 {
        self.rotation.transpose() * v
    }

    #[inline]
    pub fn dir_from_body(&self, v: Vec3) -> Vec3 {
        self.rotation * v
    }

    /// The point `x` in the body's frame where the body is after a further `dt` at its
    /// velocity (to first order: the body's point at x now was at x − dt v_b(x) a step ago):
    /// the frame a step's end is checked in. Its way back is `from_step_end`.
    #[inline]
    pub fn to_step_end(&self, x: Vec3, dt: f32) -> Vec3 {
        self.to_body(x - dt * self.velocity_at(x))
    }

    /// The world point of `xl` in the body's frame `dt` on (`to_step_end`'s inverse to first
    /// order in dt).
    #[inline]
    pub fn from_step_end(&self, xl: Vec3, dt: f32) -> Vec3 {
        let y = self.place(xl);
        y + dt * self.velocity_at(y)
    }

    /// This pose given in the frame of a body at `outer`, as one pose in the world: x = D(O(x₀))
    /// with D the outer placement, moving with both.
    pub fn within(&self, outer: &Pose) -> Pose {
        let offset = outer.offset
            + outer.center
            + outer.rotation * (self.offset + self.center - outer.center)
            - self.center;
        let moved = self.center + offset;
        Pose {
            rotation: outer.rotation * self.rotation,
            center: self.center,
            offset,
            velocity: outer.velocity_at(moved) + outer.rotation * self.velocity,
            spin: outer.spin + outer.rotation * self.spin,
        }
    }

    /// A velocity `v` at `x` after `f` has acted on it in the body's frame, where the body is
    /// at rest: f(x in the body's frame, v relative to the body there, in its axes).
    #[inline]
    pub fn relative(&self, x: Vec3, v: Vec3, f: impl FnOnce(Vec3, Vec3) -> Vec3) -> Vec3 {
        let vb = self.velocity_at(x);
        self.dir_from_body(f(self.to_body(x), self.dir_to_body(v - vb))) + vb
    }
}

/// Places a body's samples `reference` (where the scene put them) at `pose` into `placed`,
/// with their velocities; returns the fastest one's speed. Both paths place their moving
/// samples with it.
pub fn place_samples(
    pose: &Pose,
    reference: &[Vec3],
    placed: &mut [Vec3],
    velocity: &mut [Vec3],
) -> f32 {
    use rayon::prelude::*;
    placed
        .par_iter_mut()
        .zip(velocity.par_iter_mut())
        .zip(reference.par_iter())
        .map(|((x, v), &x0)| {
            *x = pose.place(x0);
            *v = pose.velocity_at(*x);
            v.length()
        })
        .reduce(|| 0.0f32, f32::max)
}
