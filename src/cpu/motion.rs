//! Moving obstacles on the CPU path (`motion.rs` has the poses): before each step's lists the
//! moving obstacles' samples are placed at their pose for the step's start, given its
//! velocity, and all samples are sorted into their grid again. A scene without motion keeps
//! its samples sorted once and pays nothing here. The velocities enter the source term, the
//! no-slip viscosity and the wall contact (`docs/method.md#moving-obstacles`).

use std::ops::Range;

use glam::{DVec3, Vec3};

use super::iisph::CpuIisph;
use crate::bodies::RigidBody;
use crate::grid::permute;
use crate::motion::{place_samples, Motion, Pose};
use crate::sampling::Sampled;

/// Which contact list a moving obstacle is in: the boxes (`Sampled::obstacles`) or the mesh
/// fields (`Sampled::sdfs`), by index.
#[derive(Clone, Copy, Debug)]
enum Slot {
    Box(usize),
    Field(usize),
    Domain,
}

/// What moves a body: its prescribed motion, or the fluid and gravity.
#[derive(Clone, Debug)]
enum Driver {
    Prescribed(Motion),
    Floating(RigidBody),
}

#[derive(Clone, Debug)]
struct Body {
    samples: Range<usize>,
    driver: Driver,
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
    /// Per sample in sampling order and in the grid's, the floating body it belongs to
    /// (`NOT_FLOATING` otherwise), by its index among the floating bodies; and the fixed boxes
    /// the bodies collide with.
    sample_body: Vec<u32>,
    owner_sorted: Vec<u32>,
    fixed_boxes: Vec<(Vec3, Vec3)>,
    fixed_fields: Vec<crate::geometry::SdfGrid>,
    /// Per floating body, the no-slip viscous impulse the fluid handed it in this step's
    /// predict (N s) and its moment about the body's centre (N m s): the reaction to the
    /// walls' term of the viscosity (`CpuIisph::viscous_drag`).
    drag: Vec<(DVec3, DVec3)>,
}

/// The body index of a sample that belongs to no floating body.
const NOT_FLOATING: u32 = u32::MAX;

impl MovingBoundary {
    /// The scene's moving obstacles, or `None` when nothing moves.
    pub fn of(sampled: &Sampled) -> Option<MovingBoundary> {
        if sampled.motions.iter().all(Option::is_none)
            && sampled.floating.iter().all(Option::is_none)
            && sampled.domain_motion.is_none()
        {
            return None;
        }
        let (mut boxes, mut fields) = (0, 0);
        let mut bodies = Vec::new();
        let (mut fixed_boxes, mut fixed_fields) = (Vec::new(), Vec::new());
        for (k, motion) in sampled.motions.iter().enumerate() {
            let slot = if sampled.mesh_obstacle[k] {
                fields += 1;
                Slot::Field(fields - 1)
            } else {
                boxes += 1;
                Slot::Box(boxes - 1)
            };
            let driver = match (motion, &sampled.floating[k]) {
                (Some(motion), _) => Some(Driver::Prescribed(motion.clone())),
                (None, Some(body)) => Some(Driver::Floating(body.clone())),
                (None, None) => None,
            };
            match driver {
                Some(driver) => bodies.push(Body {
                    samples: sampled.obstacle_samples[k].clone(),
                    driver,
                    slot,
                }),
                None => match slot {
                    Slot::Box(b) => fixed_boxes.push(sampled.obstacles[b]),
                    Slot::Field(f) => fixed_fields.push(sampled.sdfs[f].clone()),
                    Slot::Domain => {}
                },
            }
        }
        let n = sampled.boundary_positions.len();
        if let Some(motion) = &sampled.domain_motion {
            let walls = sampled.obstacle_samples.first().map_or(n, |r| r.start);
            bodies.push(Body {
                samples: 0..walls,
                driver: Driver::Prescribed(motion.clone()),
                slot: Slot::Domain,
            });
        }
        let mut floating = 0;
        let mut owner = vec![NOT_FLOATING; n];
        for b in &bodies {
            if let Driver::Floating(_) = b.driver {
                owner[b.samples.clone()].fill(floating);
                floating += 1;
            }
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
            sample_body: owner,
            owner_sorted: Vec::new(),
            fixed_boxes,
            fixed_fields,
            drag: vec![(DVec3::ZERO, DVec3::ZERO); floating as usize],
        })
    }

    /// The floating bodies, in scene order.
    pub fn floating(&self) -> impl Iterator<Item = &RigidBody> {
        self.bodies.iter().filter_map(|b| match &b.driver {
            Driver::Floating(r) => Some(r),
            Driver::Prescribed(_) => None,
        })
    }

    /// The floating bodies' centres of mass, in scene order.
    fn centres(&self) -> Vec<DVec3> {
        self.floating()
            .map(|b| DVec3::from_array(b.state.position))
            .collect()
    }

    fn floating_mut(&mut self) -> impl Iterator<Item = &mut RigidBody> {
        self.bodies.iter_mut().filter_map(|b| match &mut b.driver {
            Driver::Floating(r) => Some(r),
            Driver::Prescribed(_) => None,
        })
    }

    /// The floating bodies' states (for the checkpoint).
    pub fn floating_states(&self) -> Vec<crate::bodies::RigidState> {
        self.floating().map(|b| b.state.clone()).collect()
    }

    /// Puts the floating bodies in `states` (a checkpoint's), in scene order.
    pub fn set_floating_states(&mut self, states: &[crate::bodies::RigidState]) {
        for (b, s) in self.floating_mut().zip(states) {
            b.state = s.clone();
        }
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
            let pose = match &body.driver {
                Driver::Prescribed(motion) => motion.pose(t),
                Driver::Floating(rigid) => rigid.pose(),
            };
            match body.slot {
                Slot::Box(k) => m.box_poses[k] = Some(pose),
                Slot::Field(k) => m.field_poses[k] = Some(pose),
                Slot::Domain => m.domain_pose = Some(pose),
            }
            let r = body.samples.clone();
            let speed = place_samples(
                &pose,
                &m.reference[r.clone()],
                &mut m.placed[r.clone()],
                &mut m.placed_velocity[r],
            );
            m.max_speed = m.max_speed.max(speed);
        }
        self.bgrid.build(&m.placed, &m.ids);
        // (The grid's origin and size leave room for a moving domain's travel, `Params::new`.)
        permute(&self.bgrid.order, &m.placed, &mut self.xb);
        permute(&self.bgrid.order, &m.placed_velocity, &mut m.velocities);
        if m.floating().next().is_some() {
            permute(&self.bgrid.order, &m.sample_body, &mut m.owner_sorted);
        }
        self.bgrid
            .order
            .iter_mut()
            .enumerate()
            .for_each(|(k, o)| *o = k as u32);
    }
}

impl CpuIisph {
    /// Starts a step's account of the viscous impulse on the floating bodies (a retried step
    /// starts it again).
    pub(super) fn clear_drag(&mut self) {
        if let Some(m) = self.moving.as_mut() {
            m.drag.fill((DVec3::ZERO, DVec3::ZERO));
        }
    }

    /// Adds to each floating body the reaction to one viscosity substep of `h` against its
    /// samples, with `v_star` the velocities the substep started from and `rate` = factor · ν:
    /// the fluid particle i gains m h rate Ψ/ρ0 (v_ib·x_ib)/(|x_ib|² + 0.01 h²) ∇W_ib from
    /// sample b (`predict_velocity`), so b's body loses as much. Without it a box thrown through
    /// water at ν = 0.01 lost two thirds of the throw's momentum to nowhere in 0.3 s.
    pub(super) fn viscous_drag(&mut self, h: f32, rate: f32) {
        let Some(m) = self.moving.as_mut() else {
            return;
        };
        if m.drag.is_empty() {
            return;
        }
        let centres = m.centres();
        let c = (self.params.particle_mass * h * rate * self.psi / self.params.rest_density) as f64;
        let eps = 0.01 * self.kernel.h * self.kernel.h;
        let active = &self.active;
        for (i, &vi) in self.v_star.iter().enumerate() {
            for pair in self.wall_nbrs.of(i) {
                let k = pair.k as usize;
                let s = active.sample[k] as usize;
                let b = m.owner_sorted[s];
                if b == NOT_FLOATING {
                    continue;
                }
                let xib = self.x[i] - active.positions[k];
                let v_ib = vi - m.velocities[s];
                let push = (v_ib.dot(xib) / (xib.length_squared() + eps)) as f64
                    * pair.grad.as_dvec3()
                    * c;
                let r = active.positions[k].as_dvec3() - centres[b as usize];
                let drag = &mut m.drag[b as usize];
                drag.0 -= push;
                drag.1 -= r.cross(push);
            }
        }
    }

    /// Moves the floating bodies through the step of `dt` just solved: each takes the reaction
    /// to the pressure force its samples put on the fluid (Σ m Ψ (p_i/ρ_i² + p_b/ρ0²) ∇W_ib,
    /// and its torque about the centre of mass), the step's viscous drag and gravity, then
    /// meets the walls and the fixed boxes. Summed in list order on one thread, so a run is
    /// the same at any thread count.
    pub(super) fn float_bodies(&mut self, dt: f32) {
        let Some(m) = self.moving.as_mut() else {
            return;
        };
        let count = m.floating().count();
        if count == 0 {
            return;
        }
        let centres = m.centres();
        let (mut force, mut torque) = (vec![DVec3::ZERO; count], vec![DVec3::ZERO; count]);
        let (mass, psi) = (self.params.particle_mass, self.psi);
        let inv_rho0_2 = 1.0 / (self.params.rest_density * self.params.rest_density);
        let (q, active) = (&self.p_over_rho2, &self.active);
        for i in 0..self.x.len() {
            // The fluid → wall lists name active slots (`ActiveBoundary::rebuild`).
            for pair in self.wall_nbrs.of(i) {
                let k = pair.k as usize;
                let b = m.owner_sorted[active.sample[k] as usize];
                if b == NOT_FLOATING {
                    continue;
                }
                let pb = active.pressure[k];
                let f = (mass * psi * (q[i] + pb * inv_rho0_2)) as f64 * pair.grad.as_dvec3();
                force[b as usize] += f;
                let r = active.positions[k].as_dvec3() - centres[b as usize];
                torque[b as usize] += r.cross(f);
            }
        }
        for (k, (impulse, moment)) in m.drag.iter().enumerate() {
            force[k] += *impulse / dt as f64;
            torque[k] += *moment / dt as f64;
        }
        let g = self.params.gravity().as_dvec3();
        let (lo, hi) = (
            self.params.wall_min.truncate().as_dvec3(),
            self.params.wall_max.truncate().as_dvec3(),
        );
        let (boxes, fields) = (m.fixed_boxes.clone(), m.fixed_fields.clone());
        let fixed = crate::bodies::Fixed {
            boxes: &boxes,
            fields: &fields,
        };
        for (k, body) in m.floating_mut().enumerate() {
            body.advance(dt as f64, force[k], torque[k], g, lo, hi, fixed);
        }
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
