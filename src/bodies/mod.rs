//! Floating rigid bodies (`[[body]]`), path-neutral: a solid box of given density whose pose
//! the fluid's pressure and gravity drive. Its boundary samples are an obstacle's, moved each
//! step to its pose as a prescribed obstacle's are; the force on it is the reaction to what its
//! samples did to the fluid, so fluid and body together keep their momentum
//! (`docs/method.md#floating-bodies`).
//!
//! The state is in f64: position and velocity of the centre of mass, the orientation as a
//! unit quaternion and the angular momentum (so a free body's spin is exact in the world
//! frame). A step is semi-implicit Euler: momenta first, from the step's force and torque and
//! gravity, then the pose from them, then contact with the domain's walls and the fixed boxes.

use glam::{DMat3, DQuat, DVec3, Mat3, Vec3};
use serde::{Deserialize, Serialize};

use crate::motion::Pose;

mod frame;
mod shape;
pub use frame::WallFrame;
use shape::box_surface;
pub use shape::mass_properties;

/// One body's state, as the checkpoint carries it.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
pub struct RigidState {
    /// Centre of mass (m) and its velocity (m/s).
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    /// Orientation (w, x, y, z) from the scene's placement.
    pub orientation: [f64; 4],
    /// Angular momentum about the centre of mass (kg m²/s), world frame.
    pub angular_momentum: [f64; 3],
    /// The last step's force and torque from the fluid (N, N m), for `bodies.csv`.
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

/// A floating box or mesh: its constants and state.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBody {
    pub name: String,
    pub mass: f64,
    /// The inertia tensor about the centre of mass, in the axes the scene places the body in,
    /// and its inverse.
    pub inertia: DMat3,
    inverse: DMat3,
    /// The centre of mass as the scene places the body.
    pub origin: DVec3,
    /// The points that meet the walls, from the centre of mass as placed: a box's corners, a
    /// mesh's vertices; and the largest coordinate of one, the contacts' length scale.
    hull: Vec<DVec3>,
    reach: f64,
    /// Points on the body's surface, from its centre of mass as placed, that meet a fixed
    /// mesh's surface: a box's faces on a grid of at most `SURFACE_STEP`, a mesh's vertices.
    surface: Vec<DVec3>,
    /// A mesh body's placed mesh (for its posed copies in the frames).
    pub mesh: Option<std::sync::Arc<crate::geometry::TriMesh>>,
    pub state: RigidState,
}

fn d3(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

impl RigidBody {
    /// A box from `min` to `max` of `density` (kg/m³), moving at `velocity`.
    pub fn solid_box(
        name: &str,
        min: [f64; 3],
        max: [f64; 3],
        density: f64,
        velocity: [f64; 3],
    ) -> RigidBody {
        let (lo, hi) = (d3(min), d3(max));
        let size = hi - lo;
        let mass = density * size.x * size.y * size.z;
        let sq = size * size;
        let moments = mass / 12.0 * DVec3::new(sq.y + sq.z, sq.x + sq.z, sq.x + sq.y);
        let half = 0.5 * size;
        let corners = (0..8)
            .map(|k| {
                let s = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
                DVec3::new(s(1), s(2), s(4)) * half
            })
            .collect();
        let mut b = RigidBody::with(name, mass, 0.5 * (lo + hi), corners, velocity);
        b.surface = box_surface(half);
        b.inertia = DMat3::from_diagonal(moments);
        b.inverse = DMat3::from_diagonal(moments.recip());
        b
    }

    /// A closed mesh (placed, facing outward) of `density`, moving at `velocity`: its mass,
    /// centre of mass and inertia tensor from the mesh's volume integrals (`mass_properties`).
    pub fn solid_mesh(
        name: &str,
        mesh: std::sync::Arc<crate::geometry::TriMesh>,
        density: f64,
        velocity: [f64; 3],
    ) -> RigidBody {
        let (volume, centre, inertia) = mass_properties(&mesh);
        let hull: Vec<DVec3> = mesh.vertices.iter().map(|&v| v - centre).collect();
        let mut b = RigidBody::with(name, density * volume, centre, hull.clone(), velocity);
        b.surface = hull;
        b.inertia = density * inertia;
        b.inverse = b.inertia.inverse();
        b.mesh = Some(mesh);
        b
    }

    fn with(name: &str, mass: f64, origin: DVec3, hull: Vec<DVec3>, velocity: [f64; 3]) -> Self {
        let reach = hull
            .iter()
            .map(|p| p.abs().max_element())
            .fold(0.0, f64::max);
        RigidBody {
            name: name.to_string(),
            mass,
            inertia: DMat3::IDENTITY,
            inverse: DMat3::IDENTITY,
            origin,
            hull,
            reach,
            surface: Vec::new(),
            mesh: None,
            state: RigidState {
                position: origin.to_array(),
                velocity,
                orientation: [1.0, 0.0, 0.0, 0.0],
                angular_momentum: [0.0; 3],
                force: [0.0; 3],
                torque: [0.0; 3],
            },
        }
    }

    /// The mesh body's mesh at its pose, as Wavefront OBJ text (`None` for a box).
    pub fn posed_obj(&self) -> Option<String> {
        let mesh = self.mesh.as_ref()?;
        let (c, r) = (d3(self.state.position), self.rotation());
        let mut out = format!("# {} at its pose (wgsph)\n", self.name);
        for &v in &mesh.vertices {
            let p = c + r * (v - self.origin);
            out += &format!("v {} {} {}\n", p.x, p.y, p.z);
        }
        for t in &mesh.triangles {
            out += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        Some(out)
    }

    /// The scene's bodies, in its order.
    pub fn of(scene: &crate::scene::Scene) -> Vec<RigidBody> {
        let each = |(k, b): (usize, &crate::scene::Body)| match &b.geometry {
            Some(mesh) => RigidBody::solid_mesh(&b.label(k), mesh.clone(), b.density, b.velocity),
            None => RigidBody::solid_box(&b.label(k), b.min, b.max, b.density, b.velocity),
        };
        scene.body.iter().enumerate().map(each).collect()
    }

    pub fn orientation(&self) -> DQuat {
        let [w, x, y, z] = self.state.orientation;
        DQuat::from_xyzw(x, y, z, w)
    }

    fn rotation(&self) -> DMat3 {
        DMat3::from_quat(self.orientation())
    }

    /// The world-frame inverse inertia R I⁻¹ Rᵀ.
    fn inverse_inertia(&self) -> DMat3 {
        let r = self.rotation();
        r * self.inverse * r.transpose()
    }

    /// ω = I_w⁻¹ L.
    pub fn spin(&self) -> DVec3 {
        self.inverse_inertia() * d3(self.state.angular_momentum)
    }

    /// The pose the samples take: x = c + R (x₀ − c₀), moving at v + ω × (x − c).
    pub fn pose(&self) -> Pose {
        let c = d3(self.state.position);
        Pose {
            rotation: Mat3::from_quat(self.orientation().as_quat()),
            center: self.origin.as_vec3(),
            offset: (c - self.origin).as_vec3(),
            velocity: d3(self.state.velocity).as_vec3(),
            spin: self.spin().as_vec3(),
        }
    }

    /// The hull's points (a box's corners, a mesh's vertices) where they are now.
    fn corners(&self) -> Vec<DVec3> {
        let (c, r) = (d3(self.state.position), self.rotation());
        self.hull.iter().map(|&p| c + r * p).collect()
    }

    /// One step of `dt` under the fluid's `force` and `torque` (about the centre of mass) and
    /// `gravity`, then contact with the walls `lo`, `hi` and the `fixed` obstacles.
    #[allow(clippy::too_many_arguments)]
    pub fn advance(
        &mut self,
        dt: f64,
        force: DVec3,
        torque: DVec3,
        gravity: DVec3,
        lo: DVec3,
        hi: DVec3,
        fixed: Fixed,
    ) {
        let s = &mut self.state;
        s.force = force.to_array();
        s.torque = torque.to_array();
        let v = d3(s.velocity) + dt * (force / self.mass + gravity);
        let l = d3(s.angular_momentum) + dt * torque;
        s.velocity = v.to_array();
        s.angular_momentum = l.to_array();
        s.position = (d3(s.position) + dt * v).to_array();
        let w = self.spin();
        let q = self.orientation();
        let dq = DQuat::from_xyzw(w.x, w.y, w.z, 0.0) * q * (0.5 * dt);
        let q = (q + dq).normalize();
        self.state.orientation = [q.w, q.x, q.y, q.z];
        match fixed.walls {
            None => self.collide(Some((lo, hi)), fixed),
            // A moving domain's walls, and the obstacles riding with it, in their frame where
            // the step ends.
            Some(frame) => {
                self.to_frame(&frame);
                self.collide(Some((lo, hi)), fixed);
                self.from_frame(&frame);
            }
        }
    }

    /// Keeps every corner inside the walls and out of the fixed boxes: the deepest corner past
    /// a plane moves the body back onto it, and an inelastic impulse there takes away the
    /// velocity into the plane. A few sweeps, so a box resting on a floor settles on its
    /// corners together.
    fn collide(&mut self, walls: Option<(DVec3, DVec3)>, fixed: Fixed) {
        for _ in 0..4 {
            let mut touched = false;
            if let Some((lo, hi)) = walls {
                for a in 0..3 {
                    for (plane, n) in [(lo[a], 1.0), (hi[a], -1.0)] {
                        touched |= self.push_out(a, plane, n);
                    }
                }
            }
            for &(bl, bh) in fixed.boxes {
                touched |= self.leave_box(bl.as_dvec3(), bh.as_dvec3());
            }
            for field in fixed.fields {
                touched |= self.leave_field(field);
            }
            if !touched {
                break;
            }
        }
    }

    /// The contact with the plane x_a = `plane` whose normal into the free side is n e_a: the
    /// body moves out by its deepest corner's depth, and impulses at the corners on the plane
    /// (within 10⁻³ of the box's size) stop their approach (`stop_approach`), so a box landing
    /// flat stays flat and one landing on an edge or a corner turns about it.
    fn push_out(&mut self, a: usize, plane: f64, n: f64) -> bool {
        let depth = self
            .corners()
            .iter()
            .map(|c| n * (plane - c[a]))
            .fold(0.0, f64::max);
        if depth <= 0.0 {
            return false;
        }
        let mut normal = DVec3::ZERO;
        normal[a] = n;
        self.state.position = (d3(self.state.position) + depth * normal).to_array();
        let touching = 1e-3 * self.reach;
        let on: Vec<DVec3> = self
            .corners()
            .into_iter()
            .filter(|c| n * (plane - c[a]) >= -touching)
            .collect();
        self.stop_approach(&on, normal);
        true
    }

    /// One impulse at the centre of the touching points `on`, then a few passes of one at each
    /// point still approaching along `normal`: the centre's stops a flat landing without
    /// turning it, and the points' take away a rocking about the contact that the centre does
    /// not see (a box pressed into a corner otherwise rocked from corner to corner at 1.4 cm/s).
    fn stop_approach(&mut self, on: &[DVec3], normal: DVec3) {
        let centre = on.iter().sum::<DVec3>() / on.len() as f64;
        self.impulse(centre, normal);
        for _ in 0..8 {
            let mut any = false;
            for &p in on {
                any |= self.impulse(p, normal);
            }
            if !any {
                break;
            }
        }
    }

    /// The contact with a fixed box: each corner inside it would leave through its nearest
    /// face, and the one deepest in does, the face's plane then holding the body as a wall's.
    fn leave_box(&mut self, bl: DVec3, bh: DVec3) -> bool {
        let mut best: Option<(f64, DVec3, DVec3)> = None;
        for c in self.corners() {
            if !(c.cmpgt(bl).all() && c.cmplt(bh).all()) {
                continue;
            }
            let mut nearest = (f64::INFINITY, DVec3::ZERO);
            for a in 0..3 {
                for (depth, n) in [(c[a] - bl[a], -1.0), (bh[a] - c[a], 1.0)] {
                    if depth < nearest.0 {
                        let mut normal = DVec3::ZERO;
                        normal[a] = n;
                        nearest = (depth, normal);
                    }
                }
            }
            if best.is_none_or(|b| nearest.0 > b.0) {
                best = Some((nearest.0, nearest.1, c));
            }
        }
        let Some((depth, normal, at)) = best else {
            return false;
        };
        // Out through that face's plane, as out of a wall (the face taken as unbounded).
        let a = (0..3).find(|&a| normal[a] != 0.0).expect("an axis normal");
        self.push_out(a, at[a] + depth * normal[a], normal[a])
    }

    /// The contact with a fixed mesh's field (φ > 0 on the fluid's side): the surface point
    /// deepest in the solid moves the body out along ∇φ by its depth, and one impulse at the
    /// centre of the points on the surface (within 10⁻³ of the body's size) stops their
    /// approach.
    fn leave_field(&mut self, field: &crate::geometry::SdfGrid) -> bool {
        let (c, r) = (d3(self.state.position), self.rotation());
        let at = |p: &DVec3| c + r * *p;
        let mut deepest: Option<(f64, DVec3)> = None;
        for p in &self.surface {
            let (phi, g) = field.sample(at(p).as_vec3());
            if phi < 0.0 && g.length() > 0.0 && deepest.is_none_or(|d| -phi as f64 > d.0) {
                deepest = Some((-phi as f64, g.as_dvec3().normalize()));
            }
        }
        let Some((depth, normal)) = deepest else {
            return false;
        };
        self.state.position = (c + depth * normal).to_array();
        let touching = 1e-3 * self.reach;
        let c = d3(self.state.position);
        let on: Vec<DVec3> = self
            .surface
            .iter()
            .map(|p| c + r * *p)
            .filter(|x| (field.sample(x.as_vec3()).0 as f64) <= touching)
            .collect();
        if !on.is_empty() {
            self.stop_approach(&on, normal);
        }
        true
    }

    /// The impulse at `at` along `normal` that stops the point's approach (inelastic, no
    /// friction); whether there was one.
    fn impulse(&mut self, at: DVec3, normal: DVec3) -> bool {
        let r = at - d3(self.state.position);
        let v = d3(self.state.velocity) + self.spin().cross(r);
        let approach = v.dot(normal);
        if approach >= -1e-12 {
            return false;
        }
        let inv = self.inverse_inertia();
        let k = 1.0 / self.mass + normal.dot((inv * r.cross(normal)).cross(r));
        let j = -approach / k;
        let s = &mut self.state;
        s.velocity = (d3(s.velocity) + j / self.mass * normal).to_array();
        s.angular_momentum = (d3(s.angular_momentum) + r.cross(j * normal)).to_array();
        true
    }
}

/// What a floating body meets besides the walls: the fixed boxes and the fixed meshes' fields;
/// and, in a moving domain, the frame its walls and those obstacles (riding with it) stand
/// still in.
#[derive(Clone, Copy, Debug, Default)]
pub struct Fixed<'a> {
    pub boxes: &'a [(Vec3, Vec3)],
    pub fields: &'a [crate::geometry::SdfGrid],
    pub walls: Option<WallFrame>,
}

#[cfg(test)]
mod tests;
