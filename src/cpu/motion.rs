//! Moving obstacles on the CPU path (`motion.rs` has the poses, `movers.rs` the bodies both
//! paths place): before each step's lists the moving obstacles' samples are placed at their
//! pose for the step's start, given its velocity, and all samples are sorted into their grid
//! again. A scene without motion keeps its samples sorted once and pays nothing here. The velocities enter the source term, the
//! no-slip viscosity and the wall contact (`docs/method.md#moving-obstacles`).

use glam::{DVec3, Vec3};

use super::iisph::CpuIisph;
use crate::bodies::RigidBody;
use crate::grid::permute;
use crate::motion::Pose;
use crate::movers::{Movers, Slot, NOT_FLOATING};
use crate::sampling::Sampled;

/// The moving bodies (`movers`, shared with the GPU path) and what the CPU step reads of them.
#[derive(Clone, Debug)]
pub struct MovingBoundary {
    movers: Movers,
    /// The samples' velocities in their grid's order (as `CpuIisph::xb`).
    pub velocities: Vec<Vec3>,
    /// The pose of each box and each mesh field at the step's start (`None`: it stands
    /// still), for the wall contact.
    pub box_poses: Vec<Option<Pose>>,
    pub field_poses: Vec<Option<Pose>>,
    /// The domain's pose, for its wall planes.
    pub domain_pose: Option<Pose>,
    /// Per sample in the grid's order, the floating body it belongs to (`NOT_FLOATING`
    /// otherwise).
    owner_sorted: Vec<u32>,
    /// Per floating body, the no-slip viscous impulse the fluid handed it in this step's
    /// predict (N s) and its moment about the body's centre (N m s): the reaction to the
    /// walls' term of the viscosity (`CpuIisph::viscous_drag`).
    drag: Vec<(DVec3, DVec3)>,
}

impl MovingBoundary {
    /// The scene's moving obstacles, or `None` when nothing moves.
    pub fn of(sampled: &Sampled) -> Option<MovingBoundary> {
        let movers = Movers::of(sampled)?;
        let n = sampled.boundary_positions.len();
        let floating = movers.floating().count();
        Some(MovingBoundary {
            velocities: vec![Vec3::ZERO; n],
            box_poses: vec![None; movers.boxes],
            field_poses: vec![None; movers.fields],
            domain_pose: None,
            owner_sorted: Vec::new(),
            drag: vec![(DVec3::ZERO, DVec3::ZERO); floating],
            movers,
        })
    }

    /// The fastest sample (m/s), for the time step.
    pub fn max_speed(&self) -> f32 {
        self.movers.max_speed
    }

    /// The floating bodies, in scene order.
    pub fn floating(&self) -> impl Iterator<Item = &RigidBody> {
        self.movers.floating()
    }

    /// The floating bodies' states (for the checkpoint).
    pub fn floating_states(&self) -> Vec<crate::bodies::RigidState> {
        self.movers.floating_states()
    }

    /// Puts the floating bodies in `states` (a checkpoint's), in scene order.
    pub fn set_floating_states(&mut self, states: &[crate::bodies::RigidState]) {
        self.movers.set_floating_states(states);
    }
}

impl CpuIisph {
    /// Places the moving obstacles at their pose for `self.time` and sorts every sample into
    /// the boundary grid again; nothing without motion.
    pub(super) fn move_bodies(&mut self) {
        let Some(m) = self.moving.as_mut() else {
            return;
        };
        let (boxes, fields, domain) = (&mut m.box_poses, &mut m.field_poses, &mut m.domain_pose);
        m.movers
            .place(self.time, &mut self.bgrid, |slot, pose| match slot {
                Slot::Box(k) => boxes[k] = Some(pose),
                Slot::Field(k) => fields[k] = Some(pose),
                Slot::Domain => *domain = Some(pose),
            });
        // (The grid's origin and size leave room for a moving domain's travel, `Params::new`.)
        let mv = &m.movers;
        permute(&self.bgrid.order, &mv.placed, &mut self.xb);
        permute(&self.bgrid.order, &mv.placed_velocity, &mut m.velocities);
        if !m.drag.is_empty() {
            permute(&self.bgrid.order, &mv.owner, &mut m.owner_sorted);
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
        let centres = m.movers.centres();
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
                let push = match self.nu_i.get(i) {
                    Some(&nu) => push * nu as f64,
                    None => push,
                };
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
        let count = m.drag.len();
        if count == 0 {
            return;
        }
        let centres = m.movers.centres();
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
        let pulls: Vec<(DVec3, DVec3)> = force.into_iter().zip(torque).collect();
        m.movers
            .advance_floating((dt as f64, self.time + dt as f64), &pulls, g, (lo, hi));
    }
}

impl CpuIisph {
    /// The moving domain's pose at the step's start (`None` for a still domain): its walls at
    /// the step's end are `Pose::to_step_end`'s frame.
    pub(super) fn domain_pose(&self) -> Option<&Pose> {
        self.moving.as_ref().and_then(|m| m.domain_pose.as_ref())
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
