//! Moving obstacles and a moving domain on the GPU path, the twin of `cpu/motion.rs`: before
//! each commit's sort the host places the moving samples at their pose for the new state's
//! time (`motion::place_samples`, the CPU's own code), sorts every sample into the boundary
//! grid again (`Grid::build`, as the CPU does) and uploads positions, cell starts and
//! velocities; after it, the poses the next step's contact reads (`poses.wgsl`). A scene
//! without motion has none of this and binds a one-row `b_v`, so it pays nothing.
//! (`docs/method.md#moving-obstacles`.)

use std::ops::Range;

use glam::Vec3;

use super::data::vec4s;
use super::iisph::GpuIisph;
use crate::bodies::RigidBody;
use crate::grid::{permute, Grid};
use crate::motion::{place_samples, Motion, Pose};
use crate::params::Params;
use crate::sampling::Sampled;

/// Rows of one pose in the `poses` buffer (`poses.wgsl`): (centre, moving), offset, velocity,
/// spin, then the rotation's columns.
pub const POSE_ROWS: usize = 7;

/// What moves a body: its prescribed motion, or the fluid and gravity (an index into
/// `GpuMotion::bodies`).
#[derive(Clone, Debug)]
enum Driver {
    Prescribed(Motion),
    Floating(usize),
}

/// One moving body: its samples (sampling order), its driver and its pose slot (0 the
/// domain, then the boxes, then the mesh fields, as `poses.wgsl` numbers them).
#[derive(Clone, Debug)]
struct Mover {
    samples: Range<usize>,
    driver: Driver,
    slot: usize,
}

/// The moving samples' state on the host.
#[derive(Clone, Debug)]
pub(super) struct GpuMotion {
    movers: Vec<Mover>,
    reference: Vec<Vec3>,
    placed: Vec<Vec3>,
    velocity: Vec<Vec3>,
    ids: Vec<u32>,
    grid: Grid,
    /// The poses of the last placement, by slot (`None`: still).
    poses: Vec<Option<Pose>>,
    /// The fastest sample of the last placement (m/s), for the time step.
    pub(super) max_speed: f32,
    /// The floating bodies in scene order, each sample's body in sampling order and in the
    /// grid's (`NOT_FLOATING` for the others), and the fixed boxes the bodies meet.
    pub(super) bodies: Vec<RigidBody>,
    owner: Vec<u32>,
    pub(super) fixed_boxes: Vec<(Vec3, Vec3)>,
    pub(super) fixed_fields: Vec<crate::geometry::SdfGrid>,
}

/// The body of a sample that belongs to no floating body (`NOT_FLOATING` in `bodies.wgsl`).
pub const NOT_FLOATING: u32 = u32::MAX;

/// The boxes `obstacles` holds: the scene's, or the one empty box that stands in for none
/// (`rows::obstacle_boxes`), which `poses.wgsl` counts as the shaders do.
fn box_rows(sampled: &Sampled) -> usize {
    sampled.obstacles.len().max(1)
}

/// The pose slots of a scene: the domain, its boxes, its mesh fields.
pub(super) fn pose_slots(sampled: &Sampled) -> usize {
    1 + box_rows(sampled) + sampled.sdfs.len()
}

/// The `poses` buffer's rows for `poses` by slot (a still slot: zeros, its flag 0).
pub(super) fn pose_rows(poses: &[Option<Pose>]) -> Vec<[f32; 4]> {
    let mut rows = Vec::with_capacity(poses.len() * POSE_ROWS);
    for pose in poses {
        match pose {
            None => rows.extend([[0.0; 4]; POSE_ROWS]),
            Some(p) => {
                let r = |v: Vec3, w: f32| [v.x, v.y, v.z, w];
                rows.extend([
                    r(p.center, 1.0),
                    r(p.offset, 0.0),
                    r(p.velocity, 0.0),
                    r(p.spin, 0.0),
                    r(p.rotation.x_axis, 0.0),
                    r(p.rotation.y_axis, 0.0),
                    r(p.rotation.z_axis, 0.0),
                ]);
            }
        }
    }
    rows
}

impl GpuMotion {
    /// The scene's prescribed motions, or `None` when nothing moves.
    pub(super) fn of(sampled: &Sampled, params: &Params) -> Option<GpuMotion> {
        let (mut boxes, mut fields) = (0, 0);
        let (mut movers, mut bodies, mut fixed_boxes) = (Vec::new(), Vec::new(), Vec::new());
        let mut fixed_fields = Vec::new();
        for (k, motion) in sampled.motions.iter().enumerate() {
            let slot = if sampled.mesh_obstacle[k] {
                fields += 1;
                1 + box_rows(sampled) + fields - 1
            } else {
                boxes += 1;
                boxes
            };
            let driver = match (motion, &sampled.floating[k]) {
                (Some(motion), _) => Driver::Prescribed(motion.clone()),
                (None, Some(body)) => {
                    bodies.push(body.clone());
                    Driver::Floating(bodies.len() - 1)
                }
                (None, None) => {
                    if sampled.mesh_obstacle[k] {
                        fixed_fields.push(sampled.sdfs[fields - 1].clone());
                    } else {
                        fixed_boxes.push(sampled.obstacles[boxes - 1]);
                    }
                    continue;
                }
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
                slot: 0,
            });
        }
        if movers.is_empty() {
            return None;
        }
        let mut owner = vec![NOT_FLOATING; n];
        for m in &movers {
            if let Driver::Floating(b) = m.driver {
                owner[m.samples.clone()].fill(b as u32);
            }
        }
        Some(GpuMotion {
            movers,
            reference: sampled.boundary_positions.clone(),
            placed: sampled.boundary_positions.clone(),
            velocity: vec![Vec3::ZERO; n],
            ids: (0..n as u32).collect(),
            grid: Grid::new(params),
            poses: vec![None; pose_slots(sampled)],
            max_speed: 0.0,
            bodies,
            owner,
            fixed_boxes,
            fixed_fields,
        })
    }

    /// Places the moving samples at their pose for `time` (a floating body's where it is) and
    /// sorts all samples into the grid: (positions, cell starts, velocities, owners) in the
    /// grid's order, as the CPU's `move_bodies` leaves them.
    fn place(&mut self, time: f64) -> (Vec<Vec3>, &[u32], Vec<Vec3>, Vec<u32>) {
        self.max_speed = 0.0;
        for m in &self.movers {
            let pose = match &m.driver {
                Driver::Prescribed(motion) => motion.pose(time),
                Driver::Floating(b) => self.bodies[*b].pose(),
            };
            self.poses[m.slot] = Some(pose);
            let r = m.samples.clone();
            let speed = place_samples(
                &pose,
                &self.reference[r.clone()],
                &mut self.placed[r.clone()],
                &mut self.velocity[r],
            );
            self.max_speed = self.max_speed.max(speed);
        }
        self.grid.build(&self.placed, &self.ids);
        let (mut x, mut v, mut owner) = (Vec::new(), Vec::new(), Vec::new());
        permute(&self.grid.order, &self.placed, &mut x);
        permute(&self.grid.order, &self.velocity, &mut v);
        if !self.bodies.is_empty() {
            permute(&self.grid.order, &self.owner, &mut owner);
        }
        (x, &self.grid.cell_start, v, owner)
    }

    /// The floating bodies' centres of mass, as the device's rows.
    fn centres(&self) -> Vec<[f32; 4]> {
        self.bodies
            .iter()
            .map(|b| {
                let c = b.state.position;
                [c[0] as f32, c[1] as f32, c[2] as f32, 0.0]
            })
            .collect()
    }
}

impl GpuIisph {
    /// Uploads the samples placed for `time` (before the submission whose sort and density
    /// are for that time); nothing without motion.
    pub(super) fn place_samples(&mut self, time: f64) {
        let Some(m) = self.moving.as_mut() else {
            return;
        };
        let (x, start, v, owner) = m.place(time);
        let q = &self.ctx.queue;
        q.write_buffer(&self.bufs.b_x, 0, bytemuck::cast_slice(&vec4s(&x)));
        q.write_buffer(&self.bufs.b_start, 0, bytemuck::cast_slice(start));
        q.write_buffer(&self.bufs.b_v, 0, bytemuck::cast_slice(&vec4s(&v)));
        if !owner.is_empty() {
            q.write_buffer(&self.bufs.b_owner, 0, bytemuck::cast_slice(&owner));
            q.write_buffer(
                &self.bufs.body_centres,
                0,
                bytemuck::cast_slice(&m.centres()),
            );
        }
    }

    /// Uploads the last placement's poses for the contact of the steps that follow (after
    /// the submission whose confinement and shifting still use the previous ones).
    pub(super) fn write_poses(&self) {
        if let Some(m) = &self.moving {
            let rows = pose_rows(&m.poses);
            self.ctx
                .queue
                .write_buffer(&self.bufs.poses, 0, bytemuck::cast_slice(&rows));
        }
    }

    /// The fastest moving sample (m/s; 0 without motion), for the time step.
    pub(super) fn wall_speed(&self) -> f32 {
        self.moving.as_ref().map_or(0.0, |m| m.max_speed)
    }
}
