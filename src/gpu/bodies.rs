//! Floating bodies on the GPU path, the twin of `CpuIisph::float_bodies` and
//! `CpuIisph::viscous_drag`: the device adds up, per fluid particle and body, the reaction to
//! the body's samples (pressure after the solve, the no-slip drag in each viscosity substep),
//! and sums those over the fluid in a fixed order; the host reads four rows per body and moves
//! the bodies with `RigidBody::advance`, the CPU's own code, before the commit places their
//! samples (`bodies.wgsl`, `docs/method.md#floating-bodies`).

use glam::DVec3;

use super::data::VEC4;
use super::iisph::GpuIisph;
use super::shaders::family;
use crate::error::Result;

family!(
    /// The pull of the fluid on the floating bodies (`bodies.wgsl`).
    BODIES,
    BodyKernels,
    "bodies",
    files: ["helpers/wall_spans.wgsl", "bodies.wgsl"],
    uniform: [params, step_u],
    read: [x, p, rho, v_star, v_tmp, b_x, b_start, b_v, b_x_pressure, b_owner, list_fw, body_centres],
    write: [body_parts, body_drag, body_sums],
    scan_levels: false,
    entries: [body_forces, body_drag_star, body_drag_tmp, body_partials, body_fold],
);

impl GpuIisph {
    /// How many floating bodies the scene has.
    pub(super) fn floating_count(&self) -> usize {
        self.moving
            .as_ref()
            .map_or(0, |m| m.movers.floating().count())
    }

    /// Starts a step's drag (each try of a step starts it again).
    pub(super) fn clear_drag(&self, enc: &mut wgpu::CommandEncoder) {
        if self.floating_count() > 0 {
            enc.clear_buffer(&self.bufs.body_drag, 0, None);
        }
    }

    /// The drag of the substep that reads v_star (`from_tmp` false) or v_tmp.
    pub(super) fn encode_drag(&self, pass: &mut wgpu::ComputePass<'_>, from_tmp: bool) {
        if self.floating_count() == 0 {
            return;
        }
        let k = &self.kernels.bodies;
        let entry = if from_tmp {
            &k.body_drag_tmp
        } else {
            &k.body_drag_star
        };
        self.particles(pass, &self.groups.bodies, entry);
    }

    /// Moves the floating bodies through the step of `dt` just solved: the pressure's
    /// reaction and the step's drag from the device, summed here in slot order, then gravity
    /// and the walls and fixed boxes (as the CPU's `float_bodies`).
    pub(super) fn float_bodies(&mut self, dt: f32) -> Result<()> {
        let count = self.floating_count();
        if count == 0 {
            return Ok(());
        }
        let mut enc = self.encoder("wgsph.bodies");
        {
            let mut pass = self.begin_pass(&mut enc, "wgsph.bodies", "floating bodies");
            let (k, g) = (&self.kernels.bodies, &self.groups.bodies);
            self.particles(&mut pass, g, &k.body_forces);
            self.reduction(&mut pass, g, &k.body_partials);
            self.fold(&mut pass, g, &k.body_fold);
        }
        self.ctx.queue.submit([enc.finish()]);
        let sums: Vec<[f32; 4]> = self.read(&self.bufs.body_sums, 4 * VEC4 * count as u64)?;
        let d = |r: [f32; 4]| DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64);
        let viscous = self.params.is_viscous();
        let g = self.params.gravity().as_dvec3();
        let (lo, hi) = (
            self.params.wall_min.truncate().as_dvec3(),
            self.params.wall_max.truncate().as_dvec3(),
        );
        let pulls: Vec<(DVec3, DVec3)> = (0..count)
            .map(|k| {
                let (mut force, mut torque) = (d(sums[4 * k]), d(sums[4 * k + 1]));
                if viscous {
                    force += d(sums[4 * k + 2]) / dt as f64;
                    torque += d(sums[4 * k + 3]) / dt as f64;
                }
                (force, torque)
            })
            .collect();
        let m = self.moving.as_mut().expect("floating bodies move");
        m.movers
            .advance_floating((dt as f64, self.time + dt as f64), &pulls, g, (lo, hi));
        Ok(())
    }
}
