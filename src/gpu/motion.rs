//! Moving obstacles and a moving domain on the GPU path, the twin of `cpu/motion.rs`: before
//! each commit's sort the host places the moving samples at their pose for the new state's
//! time and sorts every sample into the boundary grid again (`Movers::place`, the CPU's own
//! code) and uploads positions, cell starts and
//! velocities; after it, the poses the next step's contact reads (`poses.wgsl`). A scene
//! without motion has none of this and binds a one-row `b_v`, so it pays nothing.
//! (`docs/method.md#moving-obstacles`.)

use glam::Vec3;

use super::data::vec4s;
use super::iisph::GpuIisph;
use crate::grid::{permute, Grid};
use crate::motion::Pose;
use crate::movers::{Movers, Slot};
use crate::params::Params;
use crate::sampling::Sampled;

/// Rows of one pose in the `poses` buffer (`poses.wgsl`): (centre, moving), offset, velocity,
/// spin, then the rotation's columns.
pub const POSE_ROWS: usize = 7;

/// The moving bodies (`movers`, shared with the CPU path), their samples' grid and their
/// poses by slot (0 the domain, then the boxes, then the mesh fields, as `poses.wgsl` numbers
/// them; `None`: still).
#[derive(Clone, Debug)]
pub(super) struct GpuMotion {
    pub(super) movers: Movers,
    grid: Grid,
    poses: Vec<Option<Pose>>,
    box_rows: usize,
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
    /// The scene's moving bodies, or `None` when nothing moves.
    pub(super) fn of(sampled: &Sampled, params: &Params) -> Option<GpuMotion> {
        Some(GpuMotion {
            movers: Movers::of(sampled)?,
            grid: Grid::new(params),
            poses: vec![None; pose_slots(sampled)],
            box_rows: box_rows(sampled),
        })
    }

    /// The floating bodies' centres of mass, as the device's rows.
    fn centres(&self) -> Vec<[f32; 4]> {
        self.movers
            .centres()
            .iter()
            .map(|c| [c.x as f32, c.y as f32, c.z as f32, 0.0])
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
        let (poses, rows) = (&mut m.poses, m.box_rows);
        m.movers.place(time, &mut m.grid, |slot, pose| {
            let k = match slot {
                Slot::Domain => 0,
                Slot::Box(b) => 1 + b,
                Slot::Field(f) => 1 + rows + f,
            };
            poses[k] = Some(pose);
        });
        let (mv, order) = (&m.movers, &m.grid.order);
        let (mut x, mut v) = (Vec::new(), Vec::new());
        permute(order, &mv.placed, &mut x);
        permute(order, &mv.placed_velocity, &mut v);
        let q = &self.ctx.queue;
        q.write_buffer(&self.bufs.b_x, 0, bytemuck::cast_slice(&vec4s(&x)));
        q.write_buffer(
            &self.bufs.b_start,
            0,
            bytemuck::cast_slice(&m.grid.cell_start),
        );
        q.write_buffer(&self.bufs.b_v, 0, bytemuck::cast_slice(&vec4s(&v)));
        if mv.floating().next().is_some() {
            let mut owner = Vec::new();
            permute(order, &mv.owner, &mut owner);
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
        self.moving.as_ref().map_or(0.0, |m| m.movers.max_speed)
    }
}
