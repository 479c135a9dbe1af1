//! Emitters, sinks and open faces on the GPU path (`crate::flows`): the room the buffers hold
//! and its growth, the layers a commit appends, and the live count the sort leaves
//! (`docs/method.md#emitters-and-sinks`). The drop itself is the sort's (`neighbours.wgsl`), the
//! inflow drive the integration's (`integrate.wgsl`).

use super::data::{vec4s, VEC4, WORD};
use super::iisph::GpuIisph;
use crate::error::{Error, Result};
use crate::solver::Solver;

impl GpuIisph {
    /// Makes room, before a step bounded by `dt_limit`, for every layer the emitters may lay
    /// in it: where the live fluid and those layers exceed the buffers, they are remade with
    /// twice the room (at most what the run may hold) and the state is restored into them, as
    /// a resume restores it, so the run goes on bit for bit.
    pub(super) fn reserve(&mut self, dt_limit: f64) -> Result<()> {
        let due = self.flows.due_after(&self.layers, self.time + dt_limit);
        let needed = self.n as u64 + due;
        if needed <= self.capacity as u64 {
            return Ok(());
        }
        let capacity = needed
            .max(2 * self.capacity as u64)
            .min(self.most_capacity as u64) as u32;
        self.grow(capacity)
    }

    /// Remakes the device buffers with room for `capacity` fluid particles and restores the
    /// current state into them.
    fn grow(&mut self, capacity: u32) -> Result<()> {
        let state = self.state()?;
        self.remake_buffers(capacity);
        let (iterations, probes_due) = (self.last_iterations, self.probes_due);
        self.restore(&state)?;
        (self.last_iterations, self.probes_due) = (iterations, probes_due);
        Ok(())
    }

    /// New, empty device buffers with room for `capacity` fluid particles, and the bind
    /// groups over them.
    pub(super) fn remake_buffers(&mut self, capacity: u32) {
        let data = super::data::GpuData::new(
            &self.ctx,
            &self.params,
            &self.statics,
            capacity,
            self.list_capacity,
            self.list_halves,
        );
        self.groups = self.kernels.bind_groups(&self.ctx.device, &data.bufs);
        self.bufs = data.bufs;
        self.capacity = capacity;
    }

    /// Appends the layers the emitters lay by `time` after the live fluid in the sort's input
    /// (x_new, v_new, id_tmp, p_tmp from slot n on, which no pass of the step wrote), with new
    /// ids and no pressure, as the CPU's `exchange` does. Returns how many.
    pub(super) fn append_layers(&mut self, time: f64) -> Result<u32> {
        let new = self.flows.new_layers(&mut self.layers, time);
        if new.is_empty() {
            return Ok(0);
        }
        let count = new.len() as u32;
        if self.n as u64 + count as u64 > self.capacity as u64 {
            return Err(Error::Unsupported(format!(
                "the emitters need {} fluid slots at t = {time:.4} s, more than the {} this run holds (the scene's fluid and all its emitters lay over its time.end: a run resumed past it?)",
                self.n as u64 + count as u64,
                self.capacity
            )));
        }
        let (x, v): (Vec<_>, Vec<_>) = new.into_iter().unzip();
        let ids: Vec<u32> = (self.next_id..self.next_id + count).collect();
        self.next_id += count;
        let (q, b, n) = (&self.ctx.queue, &self.bufs, self.n as u64);
        q.write_buffer(&b.x_new, VEC4 * n, bytemuck::cast_slice(&vec4s(&x)));
        q.write_buffer(&b.v_new, VEC4 * n, bytemuck::cast_slice(&vec4s(&v)));
        q.write_buffer(&b.id_tmp, WORD * n, bytemuck::cast_slice(&ids));
        q.write_buffer(&b.p_tmp, WORD * n, &vec![0u8; 4 * count as usize]);
        Ok(count)
    }

    /// Makes `n` the live count of the host's dispatches and of its copy of the params (which
    /// the device already holds).
    pub(super) fn set_live(&mut self, n: u32) {
        self.n = n;
        self.span = n;
        self.params.fluid_count = n;
    }
}
