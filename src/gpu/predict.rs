//! Non-pressure forces on the GPU, the twin of `cpu/predict.rs`.

use super::data::VEC4;
use super::iisph::GpuIisph;
use super::shaders::family;

family!(
    /// The viscosity bound, v* = v, the viscosity substeps, gravity and the wall contact
    /// (`predict.wgsl`).
    PREDICT,
    PredictKernels,
    "predict",
    files: ["helpers/spans.wgsl", "helpers/wall_spans.wgsl", "helpers/lists.wgsl", "helpers/obstacles.wgsl", "helpers/poses.wgsl", "helpers/wall_velocity.wgsl", "helpers/workgroup_fold.wgsl", "predict.wgsl"],
    uniform: [params, step_u],
    read: [x, v, rho, scan, b_x, b_start, b_v, list_ff, list_fw, obstacles, poses, sdf],
    write: [v_star, v_tmp, info],
    scan_levels: false,
    entries: [viscosity_rate, predict, viscosity_to_tmp, viscosity_to_star, wall_contact],
);

impl GpuIisph {
    /// The largest Gershgorin bound of the viscosity operator into `info`, for the number of
    /// substeps (`CpuIisph::viscosity_rate`).
    pub(super) fn encode_viscosity_rate(&self, pass: &mut wgpu::ComputePass<'_>) {
        let (k, g) = (&self.kernels.predict, &self.groups.predict);
        self.particles(pass, g, &k.viscosity_rate);
    }

    /// v* = v, the viscosity substeps, then gravity and the wall contact (as
    /// `CpuIisph::predict_velocity`).
    pub(super) fn encode_predict_velocity(&self, enc: &mut wgpu::CommandEncoder, substeps: u32) {
        let (k, g) = (&self.kernels.predict, &self.groups.predict);
        self.clear_drag(enc);
        {
            let mut pass = self.begin_pass(enc, "wgsph.predict.viscosity", "v* and viscosity");
            self.particles(&mut pass, g, &k.predict);
            // The substeps alternate v_star → v_tmp → v_star; a floating body's drag is taken
            // from the velocities each starts from.
            for s in 0..substeps {
                let entry = if s % 2 == 0 {
                    &k.viscosity_to_tmp
                } else {
                    &k.viscosity_to_star
                };
                self.encode_drag(&mut pass, s % 2 == 1);
                self.particles(&mut pass, g, entry);
            }
        }
        if substeps % 2 == 1 {
            enc.copy_buffer_to_buffer(
                &self.bufs.v_tmp,
                0,
                &self.bufs.v_star,
                0,
                VEC4 * self.n as u64,
            );
        }
        let mut pass = self.begin_pass(enc, "wgsph.predict.contact", "v* and viscosity");
        self.particles(&mut pass, g, &k.wall_contact);
    }
}
