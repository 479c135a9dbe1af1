//! Emitters, sinks and open faces on the CPU path (`crate::flows`): the inflow regions'
//! prescribed motion after the solve, and at the end of a step the removal of what left and
//! the new layers. The GPU's twin: `gpu/step.rs` (`append_layers`, and the sort's drop).

use rayon::prelude::*;

use super::iisph::CpuIisph;

impl CpuIisph {
    /// The fluid in an inflow region at the step's start moves with its nozzle: u n, from
    /// where it was, whatever the solve gave it (so the emitted layers stay a spacing apart).
    pub(super) fn drive_inflow(&mut self, dt: f32) {
        if self.flows.nozzles.is_empty() {
            return;
        }
        let (x, flows) = (&self.x, &self.flows);
        self.x_new
            .par_iter_mut()
            .zip(self.v_new.par_iter_mut())
            .enumerate()
            .for_each(|(i, (xn, vn))| {
                if let Some(k) = flows.inflow(x[i]) {
                    let z = &flows.nozzles[k];
                    *vn = z.speed * z.normal;
                    *xn = x[i] + dt * *vn;
                }
            });
    }

    /// At the end of a step reaching time `t`: removes the particles in sinks or beyond open
    /// faces, then lays each emitter's layers due by `t`, with new ids. Works on the step's
    /// result (x_new, v_new) with the ids and warm-start pressures of the same slots; returns
    /// (emitted, removed).
    pub(super) fn exchange(&mut self, t: f64) -> (u32, u32) {
        if self.flows.is_empty() {
            return (0, 0);
        }
        let n = self.x_new.len();
        let mut keep = 0;
        for i in 0..n {
            if !self.flows.removes(self.x_new[i]) {
                self.x_new[keep] = self.x_new[i];
                self.v_new[keep] = self.v_new[i];
                self.id[keep] = self.id[i];
                self.p[keep] = self.p[i];
                keep += 1;
            }
        }
        let removed = (n - keep) as u32;
        self.x_new.truncate(keep);
        self.v_new.truncate(keep);
        self.id.truncate(keep);
        self.p.truncate(keep);
        let new = self.flows.new_layers(&mut self.layers, t);
        for &(x, v) in &new {
            self.x_new.push(x);
            self.v_new.push(v);
            self.id.push(self.next_id);
            self.p.push(0.0);
            self.next_id += 1;
        }
        let emitted = new.len() as u32;
        (emitted, removed)
    }
}
