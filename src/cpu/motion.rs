//! Moving obstacles on the CPU path (`motion.rs` has the poses): before each step's lists the
//! moving obstacles' samples are placed at their pose for the step's start, given its
//! velocity, and all samples are sorted into their grid again. A scene without motion keeps
//! its samples sorted once and pays nothing here. The velocities enter the source term, the
//! no-slip viscosity and the wall contact (`docs/method.md#moving-obstacles`).

use std::ops::Range;

use glam::Vec3;
use rayon::prelude::*;

use super::iisph::CpuIisph;
use crate::grid::permute;
use crate::motion::{Motion, Pose};
use crate::sampling::Sampled;

/// Which contact list a moving obstacle is in: the boxes (`Sampled::obstacles`) or the mesh
/// fields (`Sampled::sdfs`), by index.
#[derive(Clone, Copy, Debug)]
enum Slot {
    Box(usize),
    Field(usize),
    Domain,
}

#[derive(Clone, Debug)]
struct Body {
    samples: Range<usize>,
    motion: Motion,
    slot: Slot,
}

/// The moving obstacles and the samples' state in sampling order.
#[derive(Clone, Debug)]
pub struct MovingBoundary {
    bodies: Vec<Body>,
    /// Every sample where the scene places it, in sampling order.
    reference: Vec<Vec3>,
    /// Every sample where it is now and its velocity, in sampling order.
    placed: Vec<Vec3>,
    placed_velocity: Vec<Vec3>,
    ids: Vec<u32>,
    /// The samples' velocities in their grid's order (as `CpuIisph::xb`).
    pub velocities: Vec<Vec3>,
    /// The pose of each box and each mesh field at the step's start (`None`: it stands
    /// still), for the wall contact.
    pub box_poses: Vec<Option<Pose>>,
    pub field_poses: Vec<Option<Pose>>,
    /// The domain's pose (a translation), for its wall planes.
    pub domain_pose: Option<Pose>,
    /// The fastest sample (m/s), for the time step.
    pub max_speed: f32,
}

impl MovingBoundary {
    /// The scene's moving obstacles, or `None` when nothing moves.
    pub fn of(sampled: &Sampled) -> Option<MovingBoundary> {
        if sampled.motions.iter().all(Option::is_none) && sampled.domain_motion.is_none() {
            return None;
        }
        let (mut boxes, mut fields) = (0, 0);
        let mut bodies = Vec::new();
        for (k, motion) in sampled.motions.iter().enumerate() {
            let slot = if sampled.mesh_obstacle[k] {
                fields += 1;
                Slot::Field(fields - 1)
            } else {
                boxes += 1;
                Slot::Box(boxes - 1)
            };
            if let Some(motion) = motion {
                bodies.push(Body {
                    samples: sampled.obstacle_samples[k].clone(),
                    motion: motion.clone(),
                    slot,
                });
            }
        }
        let n = sampled.boundary_positions.len();
        if let Some(motion) = &sampled.domain_motion {
            let walls = sampled.obstacle_samples.first().map_or(n, |r| r.start);
            bodies.push(Body {
                samples: 0..walls,
                motion: motion.clone(),
                slot: Slot::Domain,
            });
        }
        Some(MovingBoundary {
            bodies,
            reference: sampled.boundary_positions.clone(),
            placed: sampled.boundary_positions.clone(),
            placed_velocity: vec![Vec3::ZERO; n],
            ids: (0..n as u32).collect(),
            velocities: vec![Vec3::ZERO; n],
            box_poses: vec![None; boxes],
            field_poses: vec![None; fields],
            domain_pose: None,
            max_speed: 0.0,
        })
    }
}

impl CpuIisph {
    /// Places the moving obstacles at their pose for `self.time` and sorts every sample into
    /// the boundary grid again; nothing without motion.
    pub(super) fn move_bodies(&mut self) {
        let Some(m) = self.moving.as_mut() else {
            return;
        };
        let t = self.time;
        m.max_speed = 0.0;
        for body in &m.bodies {
            let pose = body.motion.pose(t);
            match body.slot {
                Slot::Box(k) => m.box_poses[k] = Some(pose),
                Slot::Field(k) => m.field_poses[k] = Some(pose),
                Slot::Domain => m.domain_pose = Some(pose),
            }
            let r = body.samples.clone();
            let (placed, velocity) = (&mut m.placed[r.clone()], &mut m.placed_velocity[r.clone()]);
            let reference = &m.reference[r];
            let speed = placed
                .par_iter_mut()
                .zip(velocity.par_iter_mut())
                .zip(reference.par_iter())
                .map(|((x, v), &x0)| {
                    *x = pose.place(x0);
                    *v = pose.velocity_at(*x);
                    v.length()
                })
                .reduce(|| 0.0f32, f32::max);
            m.max_speed = m.max_speed.max(speed);
        }
        self.bgrid.build(&m.placed, &m.ids);
        // (The grid's origin and size leave room for a moving domain's travel, `Params::new`.)
        permute(&self.bgrid.order, &m.placed, &mut self.xb);
        permute(&self.bgrid.order, &m.placed_velocity, &mut m.velocities);
        self.bgrid
            .order
            .iter_mut()
            .enumerate()
            .for_each(|(k, o)| *o = k as u32);
    }
}

impl CpuIisph {
    /// How far a moving domain is from where it started at the end of a step of `dt`, and its
    /// velocity (zero for a still one).
    pub(super) fn domain_shift(&self, dt: f32) -> (Vec3, Vec3) {
        match self.moving.as_ref().and_then(|m| m.domain_pose.as_ref()) {
            Some(p) => (p.offset + dt * p.velocity, p.velocity),
            None => (Vec3::ZERO, Vec3::ZERO),
        }
    }
}

/// `f` applied to a velocity `v` at `x` in the frame of an obstacle with `pose` (`None`: at
/// rest, the world's frame): the contact rules of a resting box or field then hold for a
/// moving one, on the velocity relative to it.
#[inline]
pub(super) fn in_frame(
    pose: Option<&Pose>,
    x: Vec3,
    v: Vec3,
    f: impl FnOnce(Vec3, Vec3) -> Vec3,
) -> Vec3 {
    match pose {
        None => f(x, v),
        Some(p) => p.relative(x, v, f),
    }
}

/// A step from `x` to `*xn` with velocity `*vn` (of `dt`), stopped by `stop` in the frame of
/// an obstacle with `pose`; returns what `stop` returns (the overshoot).
#[inline]
pub(super) fn stop_in_frame(
    pose: Option<&Pose>,
    dt: f32,
    x: Vec3,
    xn: &mut Vec3,
    vn: &mut Vec3,
    stop: impl FnOnce(Vec3, &mut Vec3, &mut Vec3) -> f32,
) -> f32 {
    let Some(p) = pose else {
        return stop(x, xn, vn);
    };
    let vb = p.velocity_at(x);
    let xl = p.to_body(x);
    let mut vl = p.dir_to_body(*vn - vb);
    let mut xnl = xl + dt * vl;
    let depth = stop(xl, &mut xnl, &mut vl);
    if depth > 0.0 {
        *vn = p.dir_from_body(vl) + vb;
        *xn = x + dt * *vn;
    }
    depth
}
