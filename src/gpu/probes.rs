//! Probes on the GPU: the sums at the probe points on the device, the twin of
//! `probes::point_sums` (`shaders/probes.wgsl`).

use super::iisph::GpuIisph;
use super::shaders::family;
use crate::probes::PointSums;

family!(
    PROBES,
    ProbeKernels,
    "probes",
    files: ["helpers/spans.wgsl", "probes.wgsl"],
    uniform: [params],
    read: [x, v, rho, p, scan, probe_points],
    write: [point_sums],
    scan_levels: false,
    entries: [sum_at_points],
);

/// Bytes of one point's sums on the device (two vec4).
pub(super) const POINT_SUMS_BYTES: u64 = 32;

impl GpuIisph {
    /// Writes the probe points that move with an obstacle where it stands at `time`, before
    /// a submission that sums at them.
    pub(super) fn place_probe_points(&self, time: f64) {
        if let Some((points, motion)) = &self.probe_motion {
            let rows: Vec<[f32; 4]> = motion
                .place(points, time)
                .iter()
                .flat_map(|p| super::rows::vec4s(&[p.at, p.normal]))
                .collect();
            self.ctx
                .queue
                .write_buffer(&self.bufs.probe_points, 0, bytemuck::cast_slice(&rows));
        }
    }

    /// Sums at every probe point for the sorted state, then copies them to the readback
    /// buffer for `submit_and_read_info_with`.
    pub(super) fn encode_probe_sums(&self, enc: &mut wgpu::CommandEncoder) {
        {
            let mut pass = self.begin_pass(enc, "wgsph.probes", "probes");
            let (k, g) = (&self.kernels.probes, &self.groups.probes);
            self.dispatch(
                &mut pass,
                g,
                &k.sum_at_points,
                self.probe_count,
                self.workgroup,
            );
        }
        let bytes = POINT_SUMS_BYTES * self.probe_count as u64;
        enc.copy_buffer_to_buffer(
            &self.bufs.point_sums,
            0,
            &self.bufs.probe_readback,
            0,
            bytes,
        );
    }
}

/// The sums as the device wrote them (two vec4 per point).
pub(super) fn point_sums_from(words: &[u32]) -> Vec<PointSums> {
    let f: &[f32] = bytemuck::cast_slice(words);
    f.chunks_exact(8)
        .map(|c| PointSums {
            pressure: c[0],
            weight: c[1],
            volume: c[2],
            fraction: c[3],
            momentum: glam::Vec3::new(c[4], c[5], c[6]),
        })
        .collect()
}
