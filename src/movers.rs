//! A scene's moving samples, path-neutral: which obstacles move and what drives them (a
//! prescribed `Motion` or a floating `RigidBody`), the samples placed at their poses, and the
//! fixed obstacles the bodies meet. The CPU path (`cpu/motion.rs`) and the GPU path
//! (`gpu/motion.rs`) each keep one and place from it with the same code, so both sort the same
//! samples into the same grid (`docs/method.md#moving-obstacles`).

use std::ops::Range;

use glam::{DVec3, Vec3};

use crate::bodies::{Fixed, RigidBody, RigidState, WallFrame};
use crate::grid::Grid;
use crate::motion::{place_samples, Motion, Pose};
use crate::sampling::Sampled;

/// Which contact list a moving obstacle is in: the boxes (`Sampled::obstacles`) or the mesh
/// fields (`Sampled::sdfs`), by index, or the domain's walls.
#[derive(Clone, Copy, Debug)]
pub enum Slot {
    Box(usize),
    Field(usize),
    Domain,
}

/// What moves a body: its prescribed motion, or the fluid and gravity.
#[derive(Clone, Debug)]
pub enum Driver {
    Prescribed(Motion),
    Floating(RigidBody),
}

/// One moving body: its samples (sampling order), its driver and its contact slot.
#[derive(Clone, Debug)]
pub struct Mover {
    pub samples: Range<usize>,
    pub driver: Driver,
    pub slot: Slot,
}

/// The body index of a sample that belongs to no floating body.
pub const NOT_FLOATING: u32 = u32::MAX;

/// The moving bodies and the samples' state in sampling order.
#[derive(Clone, Debug)]
pub struct Movers {
    pub movers: Vec<Mover>,
    /// Every sample where the scene places it, and where it is now with its velocity.
    reference: Vec<Vec3>,
    pub placed: Vec<Vec3>,
    pub placed_velocity: Vec<Vec3>,
    ids: Vec<u32>,
    /// Per sample, the floating body it belongs to (by its index among the floating bodies),
    /// `NOT_FLOATING` for the others.
    pub owner: Vec<u32>,
    /// The boxes and mesh fields of the scene (for the pose arrays), and the fixed ones the
    /// bodies meet.
    pub boxes: usize,
    pub fields: usize,
    fixed_boxes: Vec<(Vec3, Vec3)>,
    fixed_fields: Vec<crate::geometry::SdfGrid>,
    /// The fastest sample of the last placement (m/s), for the time step.
    pub max_speed: f32,
}

impl Movers {
    /// The scene's moving bodies, or `None` when nothing moves.
    pub fn of(sampled: &Sampled) -> Option<Movers> {
        if sampled.motions.iter().all(Option::is_none)
            && sampled.floating.iter().all(Option::is_none)
            && sampled.domain_motion.is_none()
        {
            return None;
        }
        let (mut boxes, mut fields) = (0, 0);
        let mut movers = Vec::new();
        let (mut fixed_boxes, mut fixed_fields) = (Vec::new(), Vec::new());
        for (k, motion) in sampled.motions.iter().enumerate() {
            let slot = if sampled.mesh_obstacle[k] {
                fields += 1;
                Slot::Field(fields - 1)
            } else {
                boxes += 1;
                Slot::Box(boxes - 1)
            };
            // What the floating bodies meet: the obstacles that stand still, in the world or,
            // moving as the domain does (riding it), in its frame (`bodies::Fixed::walls`).
            let fixed = sampled.floating[k].is_none()
                && (motion.is_none() || motion.as_ref() == sampled.domain_motion.as_ref());
            if fixed {
                match slot {
                    Slot::Box(b) => fixed_boxes.push(sampled.obstacles[b]),
                    Slot::Field(f) => fixed_fields.push(sampled.sdfs[f].clone()),
                    Slot::Domain => {}
                }
            }
            let driver = match (motion, &sampled.floating[k]) {
                (Some(motion), _) => Driver::Prescribed(motion.clone()),
                (None, Some(body)) => Driver::Floating(body.clone()),
                (None, None) => continue,
            };
            movers.push(Mover {
                samples: sampled.obstacle_samples[k].clone(),
                driver,
                slot,
            });
        }
        let n = sampled.boundary_positions.len();
        if let Some(motion) = &sampled.domain_motion {
            let walls = sampled.obstacle_samples.first().map_or(n, |r| r.start);
            movers.push(Mover {
                samples: 0..walls,
                driver: Driver::Prescribed(motion.clone()),
                slot: Slot::Domain,
            });
        }
        let mut floating = 0;
        let mut owner = vec![NOT_FLOATING; n];
        for m in &movers {
            if let Driver::Floating(_) = m.driver {
                owner[m.samples.clone()].fill(floating);
                floating += 1;
            }
        }
        Some(Movers {
            movers,
            reference: sampled.boundary_positions.clone(),
            placed: sampled.boundary_positions.clone(),
            placed_velocity: vec![Vec3::ZERO; n],
            ids: (0..n as u32).collect(),
            owner,
            boxes,
            fields,
            fixed_boxes,
            fixed_fields,
            max_speed: 0.0,
        })
    }

    /// Places every moving body's samples at its pose for `time` (a floating body's where it
    /// is), handing each pose to `pose` with its slot, and sorts all samples into `grid`.
    pub fn place(&mut self, time: f64, grid: &mut Grid, mut pose: impl FnMut(Slot, Pose)) {
        self.max_speed = 0.0;
        for m in &self.movers {
            let p = match &m.driver {
                Driver::Prescribed(motion) => motion.pose(time),
                Driver::Floating(rigid) => rigid.pose(),
            };
            pose(m.slot, p);
            let r = m.samples.clone();
            let speed = place_samples(
                &p,
                &self.reference[r.clone()],
                &mut self.placed[r.clone()],
                &mut self.placed_velocity[r],
            );
            self.max_speed = self.max_speed.max(speed);
        }
        grid.build(&self.placed, &self.ids);
    }

    /// The floating bodies, in scene order.
    pub fn floating(&self) -> impl Iterator<Item = &RigidBody> {
        self.movers.iter().filter_map(|m| match &m.driver {
            Driver::Floating(r) => Some(r),
            Driver::Prescribed(_) => None,
        })
    }

    fn floating_mut(&mut self) -> impl Iterator<Item = &mut RigidBody> {
        floating_in(&mut self.movers)
    }

    /// The floating bodies' centres of mass, in scene order.
    pub fn centres(&self) -> Vec<DVec3> {
        self.floating()
            .map(|b| DVec3::from_array(b.state.position))
            .collect()
    }

    /// The floating bodies' states (for the checkpoint).
    pub fn floating_states(&self) -> Vec<RigidState> {
        self.floating().map(|b| b.state.clone()).collect()
    }

    /// Puts the floating bodies in `states` (a checkpoint's), in scene order; a checkpoint
    /// with another count of bodies leaves them as they are.
    pub fn set_floating_states(&mut self, states: &[RigidState]) {
        if states.len() == self.floating().count() {
            for (b, s) in self.floating_mut().zip(states) {
                b.state = s.clone();
            }
        }
    }

    /// Moves each floating body through the step of `dt` that ends at `end` (s) under its
    /// (force, torque) from the fluid and `gravity`, then meets the walls `lo`, `hi` (a moving
    /// domain's where they stand at `end`) and the fixed obstacles.
    pub fn advance_floating(
        &mut self,
        (dt, end): (f64, f64),
        pulls: &[(DVec3, DVec3)],
        gravity: DVec3,
        (lo, hi): (DVec3, DVec3),
    ) {
        let walls = self.movers.iter().find_map(|m| match (&m.slot, &m.driver) {
            (Slot::Domain, Driver::Prescribed(motion)) => Some(WallFrame::of(&motion.pose(end))),
            _ => None,
        });
        let fixed = Fixed {
            boxes: &self.fixed_boxes,
            fields: &self.fixed_fields,
            walls,
        };
        for (body, &(force, torque)) in floating_in(&mut self.movers).zip(pulls) {
            body.advance(dt, force, torque, gravity, lo, hi, fixed);
        }
    }
}

/// The floating bodies among `movers`, in scene order (apart from `Movers`, so the fixed
/// obstacles can be borrowed beside them).
fn floating_in(movers: &mut [Mover]) -> impl Iterator<Item = &mut RigidBody> {
    movers.iter_mut().filter_map(|m| match &mut m.driver {
        Driver::Floating(r) => Some(r),
        Driver::Prescribed(_) => None,
    })
}
