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
use crate::grid::{permute, Grid};
use crate::motion::{place_samples, Motion, Pose};
use crate::params::Params;
use crate::sampling::Sampled;

/// Rows of one pose in the `poses` buffer (`poses.wgsl`): (centre, moving), offset, velocity,
/// spin, then the rotation's columns.
pub const POSE_ROWS: usize = 7;

/// One prescribed body: its samples (sampling order), its motion and its pose slot (0 the
/// domain, then the boxes, then the mesh fields, as `poses.wgsl` numbers them).
#[derive(Clone, Debug)]
struct Mover {
    samples: Range<usize>,
    motion: Motion,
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
}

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
        let mut movers = Vec::new();
        for (k, motion) in sampled.motions.iter().enumerate() {
            let slot = if sampled.mesh_obstacle[k] {
                fields += 1;
                1 + box_rows(sampled) + fields - 1
            } else {
                boxes += 1;
                boxes
            };
            if let Some(motion) = motion {
                movers.push(Mover {
                    samples: sampled.obstacle_samples[k].clone(),
                    motion: motion.clone(),
                    slot,
                });
            }
        }
        let n = sampled.boundary_positions.len();
        if let Some(motion) = &sampled.domain_motion {
            let walls = sampled.obstacle_samples.first().map_or(n, |r| r.start);
            movers.push(Mover {
                samples: 0..walls,
                motion: motion.clone(),
                slot: 0,
            });
        }
        if movers.is_empty() {
            return None;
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
        })
    }

    /// Places the moving samples at their pose for `time` and sorts all samples into the
    /// grid: (positions, cell starts, velocities) in the grid's order, as the CPU's
    /// `move_bodies` leaves them.
    fn place(&mut self, time: f64) -> (Vec<Vec3>, &[u32], Vec<Vec3>) {
        self.max_speed = 0.0;
        for m in &self.movers {
            let pose = m.motion.pose(time);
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
        let (mut x, mut v) = (Vec::new(), Vec::new());
        permute(&self.grid.order, &self.placed, &mut x);
        permute(&self.grid.order, &self.velocity, &mut v);
        (x, &self.grid.cell_start, v)
    }
}

impl GpuIisph {
    /// Uploads the samples placed for `time` (before the submission whose sort and density
    /// are for that time); nothing without motion.
    pub(super) fn place_samples(&mut self, time: f64) {
        let Some(m) = self.moving.as_mut() else {
            return;
        };
        let (x, start, v) = m.place(time);
        let q = &self.ctx.queue;
        q.write_buffer(&self.bufs.b_x, 0, bytemuck::cast_slice(&vec4s(&x)));
        q.write_buffer(&self.bufs.b_start, 0, bytemuck::cast_slice(start));
        q.write_buffer(&self.bufs.b_v, 0, bytemuck::cast_slice(&vec4s(&v)));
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
