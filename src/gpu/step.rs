//! The GPU step, recorded in the CPU path's order from the stages in `gpu/<stage>.rs`: the
//! commit's sort, density and bounds (`encode_prepare`), v*, the warm start, s_i and a_ii
//! (`encode_predict`), the Jacobi batches with the final a^p and the integration
//! (`encode_batch`), and the host's choices between them (Δt, the viscosity substeps, the
//! batch sizes, the gradient scale).

use glam::Vec3;

use super::data::{uniform_bytes, vec4s, StepUniform, VEC4, WORD};
use super::iisph::GpuIisph;
use super::readback::*;
use crate::error::{Error, Result};
use crate::solver::{Snapshot, Solver, SolverState, StageData, StepStats};
use crate::step_rules::{
    advance_time, check_dt_limit, fluid_depth, fluid_height, ISOLATED_DIAGONAL, MAX_RETRIES,
};

impl GpuIisph {
    /// The gradient scale the next commit takes, from the moment the last one summed (the host
    /// half of `Params::next_gradient_scale`, the same call as the CPU path's).
    pub(super) fn scale_after_commit(&self) -> f32 {
        self.params.next_gradient_scale(
            self.gradient_scale,
            self.info.f(INFO_MOMENT_SUM) as f64,
            self.info.words[INFO_INTERIOR],
        )
    }

    /// Makes `scale` the kernel-gradient scale of every pass from the next submission on.
    pub(super) fn set_gradient_scale(&mut self, scale: f32) {
        self.gradient_scale = scale;
        self.params.kernel_l = self.params.kernel_scaled(scale).constants().1;
        self.ctx
            .queue
            .write_buffer(&self.bufs.params, 0, &uniform_bytes(&self.params));
    }

    /// The state a step starts from: the sort, density with its sums, the wall samples' sums,
    /// the viscosity bound and the mean pressure the next Δt needs.
    pub(super) fn encode_prepare(&self, enc: &mut wgpu::CommandEncoder) {
        self.encode_sort(enc);
        // The active wall samples are marked afresh by this step's density.
        enc.clear_buffer(&self.bufs.b_active, 0, None);
        enc.clear_buffer(&self.bufs.active_count, 0, None);
        let mut pass = self.begin_pass(enc, "wgsph.density", "density, wall sums, bounds");
        self.encode_density(&mut pass);
        self.encode_state_sums(&mut pass);
        self.encode_boundary_weights(&mut pass);
        if self.params.is_viscous() {
            self.encode_viscosity_rate(&mut pass);
        }
    }

    /// v*, the warm start, the source and the diagonal for the step in the step uniform.
    pub(super) fn encode_predict(&self, enc: &mut wgpu::CommandEncoder, substeps: u32) {
        self.encode_predict_velocity(enc, substeps);
        let mut pass = self.begin_pass(enc, "wgsph.source", "source, a_ii");
        self.encode_warm_start(&mut pass);
        self.encode_source_diagonal(&mut pass);
    }

    /// Δt from the GPU's reduction of max|v + Δt_prev g| after the last sort.
    pub(super) fn choose_dt(&mut self, dt_limit: f64) -> (f32, bool) {
        let vmax = self.info.f(INFO_CFL_SPEED).max(self.wall_speed());
        let pressure_mean = self.mean_pressure();
        let (dt, clamped, cfl_dt) =
            self.rules
                .choose_dt(&self.params, vmax, pressure_mean, dt_limit);
        self.cfl_dt = cfl_dt;
        (dt, clamped)
    }

    /// The fluid's depth in layers from the last commit's mean pressure and height offsets
    /// (`step_rules::fluid_depth`, as on the CPU).
    pub(super) fn depth(&self) -> f32 {
        let height = fluid_height(
            &self.params,
            self.info.f(INFO_HEIGHT_TOP),
            self.info.f(INFO_HEIGHT_BOTTOM),
        );
        fluid_depth(&self.params, self.mean_pressure(), height)
    }

    /// p̄ from the last commit's sum, divided on the host as the CPU divides its own.
    pub(super) fn mean_pressure(&self) -> f32 {
        if self.n == 0 {
            return 0.0;
        }
        self.info.f(INFO_PRESSURE_SUM) / self.n as f32
    }

    /// Explicit viscosity substeps for a step of `dt` (as on the CPU).
    pub(super) fn substeps(&self, dt: f32) -> u32 {
        if !self.params.is_viscous() {
            return 0;
        }
        // With the eddy viscosity the reduction is of each row's own ν_i D_i.
        let nu = if self.params.eddy_length2 > 0.0 {
            1.0
        } else {
            self.params.viscosity
        };
        let dmax = self.info.f(INFO_VISC_RATE);
        let limit = if dmax > 0.0 {
            1.0 / (nu * dmax)
        } else {
            f32::INFINITY
        };
        (dt / limit).ceil().max(1.0) as u32
    }

    /// Predict and solve for a step of `dt`, integrating into x_new / v_new. `restore`
    /// resets p to the step's starting pressures first (a retry). Returns the last `info`
    /// and the number of round trips.
    pub(super) fn solve(&mut self, dt: f32, restore: bool) -> Result<(Info, u32)> {
        let substeps = self.substeps(dt);
        let bounds = self.rules.solve_bounds(self.steps, self.depth());
        let rates = self.rules.density_rates(dt, self.cfl_dt);
        let mut uniform = StepUniform {
            dt,
            sub_dt: if substeps > 0 {
                dt / substeps as f32
            } else {
                0.0
            },
            tiny: ISOLATED_DIAGONAL * self.diagonal_scale * dt * dt,
            finish: 0,
            inv_dt: 1.0 / dt,
            eta: bounds.eta,
            min_iterations: bounds.min,
            compression_rate: rates.compression,
            expansion_rate: rates.expansion,
            exchange: 0,
        };
        let max_it = bounds.cap.max(1);
        let first = self.last_iterations.max(bounds.min).clamp(1, max_it);
        let mut issued = 0u32;
        let mut trips = 0u32;
        let mut enc = self.encoder("wgsph.solve");
        if restore {
            enc.copy_buffer_to_buffer(&self.bufs.p_start, 0, &self.bufs.p, 0, WORD * self.n as u64);
        } else {
            enc.copy_buffer_to_buffer(&self.bufs.p, 0, &self.bufs.p_start, 0, WORD * self.n as u64);
        }
        self.reset_solve_info();
        if self.params.is_wcsph() {
            // Local pressure: the state equation, then the final passes and the integration.
            self.encode_predict_velocity(&mut enc, substeps);
            uniform.finish = 1;
            self.write_step(uniform);
            {
                let mut pass =
                    self.begin_pass(&mut enc, "wgsph.wcsph", "state equation and integrate");
                self.encode_state_equation(&mut pass);
                self.encode_final_pressure_accel(&mut pass);
                self.encode_integrate(&mut pass);
            }
            let mut info = self.submit_and_read_info(enc)?;
            // The error of a WCSPH step is the compression its state equation saw.
            info.words[INFO_ERR_MEAN] = self.info.words[INFO_COMPRESSION_MEAN];
            info.words[INFO_ERR_MAX] = self.info.words[INFO_COMPRESSION_MAX];
            return Ok((info, 1));
        }
        self.encode_predict(&mut enc, substeps);
        // The first batch is as long as the last solve; later ones start at half that and
        // double, so a long solve (the first of a run, 30× tighter) costs a few round trips
        // rather than one per two iterations. A batch that runs past convergence changes
        // nothing: every pass returns at once once the device has set the flag.
        let mut batch = first;
        let mut next_batch = (first / 2).max(2);
        loop {
            let batch_now = batch.min(max_it - issued);
            uniform.finish = (issued + batch_now >= max_it) as u32;
            self.write_step(uniform);
            self.encode_batch(&mut enc, batch_now);
            issued += batch_now;
            let info = self.submit_and_read_info(enc)?;
            trips += 1;
            if info.words[INFO_CONVERGED] != 0 || uniform.finish != 0 {
                return Ok((info, trips));
            }
            batch = next_batch;
            next_batch = next_batch.saturating_mul(2);
            enc = self.encoder("wgsph.solve");
        }
    }

    /// Runs v*, source, a_ii and a solve within `solve_bounds`' η and cap for a step
    /// of `dt` from the current state, without integrating it into the state; returns the
    /// stage data in sorted order (for parity tests against `CpuIisph::probe_solve`).
    pub fn probe_solve(&mut self, dt: f32) -> Result<StageData> {
        let (info, _) = self.solve(dt, false)?;
        let mut data = self.stage_data()?;
        data.iterations = info.words[INFO_ITERATIONS];
        // Leave the pressures as they were for a later step.
        let mut enc = self.encoder("wgsph.probe_restore");
        enc.copy_buffer_to_buffer(&self.bufs.p_start, 0, &self.bufs.p, 0, WORD * self.n as u64);
        self.ctx.queue.submit([enc.finish()]);
        Ok(data)
    }
}

impl GpuIisph {
    /// The step of `dt` from the current state, redone with half the Δt (at most
    /// `MAX_RETRIES` times, not below dt_min) while a particle would move more than one
    /// spacing. Returns the Δt taken, the retries, the round trips and the last `info`.
    fn step_with_retries(&mut self, mut dt: f32) -> Result<(f32, u32, u32, Info)> {
        let dt_min = self.rules.time.dt_min as f32;
        let spacing = self.params.spacing();
        let (mut retries, mut trips) = (0, 0);
        loop {
            let (info, t) = self.solve(dt, retries > 0)?;
            trips += t;
            let moved = info.f(INFO_NEW_SPEED) * dt;
            if (moved.is_finite() && moved <= spacing) || dt <= dt_min || retries >= MAX_RETRIES {
                return Ok((dt, retries, trips, info));
            }
            retries += 1;
            dt = (dt * 0.5).max(dt_min);
        }
    }

    /// The error the integration flagged, if it met a non-finite value.
    fn check_finite(&self, info: &Info, dt: f32) -> Result<()> {
        let bad = info.words[INFO_BAD];
        if bad == u32::MAX {
            return Ok(());
        }
        let quantity = ["position", "velocity", "pressure", "density"][(bad & 3) as usize];
        Err(Error::Numerical {
            step: self.steps + 1,
            time: self.time,
            message: format!(
                "particle {} got a non-finite {quantity} (Δt = {dt:.3e} s); the last good state is kept",
                bad >> 2
            ),
        })
    }

    /// The integrated state becomes the current one: confined, with what left dropped and the
    /// emitters' new layers added (where the scene has flows), sorted and prepared for the next
    /// step (density, bounds), with the gradient scale the last commit's moment chose. Returns
    /// the commit's `info` and (emitted, removed).
    fn commit(&mut self, dt: f32, probes: bool, time: f64) -> Result<(Info, u32, u32)> {
        let flowing = !self.flows.is_empty();
        self.write_step(StepUniform {
            dt,
            exchange: flowing as u32,
            ..Default::default()
        });
        self.reset_info();
        self.set_gradient_scale(self.next_gradient_scale);
        let emitted = self.append_layers(time)?;
        let mut enc = self.encoder("wgsph.commit");
        {
            let mut pass = self.begin_pass(&mut enc, "wgsph.integrate.confine", "confine");
            self.encode_confine(&mut pass);
            if self.params.shifting > 0.0 {
                self.encode_shift(&mut pass);
            }
        }
        let before = self.n;
        if flowing {
            // The sort starts from the live fluid and the new layers; it sets the live count
            // it keeps itself (`encode_sort`).
            self.span = self.n + emitted;
            self.ctx
                .queue
                .write_buffer(&self.bufs.counts, 0, bytemuck::bytes_of(&self.span));
            enc.copy_buffer_to_buffer(
                &self.bufs.counts,
                0,
                &self.bufs.params,
                self.count_offset,
                4,
            );
        }
        // The samples for the new time, which the sort's density reads; the confinement and
        // shifting before it keep the step's poses, which follow the submission.
        self.place_samples(time);
        self.encode_prepare(&mut enc);
        let extra = if probes {
            self.place_probe_points(time);
            self.encode_probe_sums(&mut enc);
            let bytes = super::probes::POINT_SUMS_BYTES * self.probe_count as u64;
            Some((&self.bufs.probe_readback, bytes))
        } else {
            None
        };
        let (info, sums) = self.submit_and_read_info_with(enc, extra)?;
        self.write_poses();
        self.info = info;
        if flowing {
            self.set_live(info.words[INFO_LIVE]);
        }
        self.probe_sums = sums.map(|w| (self.steps + 1, super::probes::point_sums_from(&w)));
        self.next_gradient_scale = self.scale_after_commit();
        Ok((self.info, emitted, before + emitted - self.n))
    }
}

impl Solver for GpuIisph {
    fn step(&mut self, dt_limit: f64) -> Result<StepStats> {
        check_dt_limit(dt_limit)?;
        self.reserve(dt_limit)?;
        let (dt, clamped) = self.choose_dt(dt_limit);
        let (dt, retries, trips, info) = self.step_with_retries(dt)?;
        self.check_finite(&info, dt)?;
        self.float_bodies(dt)?;
        let time = advance_time(self.time, dt, dt_limit);
        let probes = self.probe_count > 0 && self.probes_due.is_some_and(|due| time >= due);
        let (after, emitted, removed) = self.commit(dt, probes, time)?;
        let iterations = info.words[INFO_ITERATIONS];
        self.last_iterations = iterations;
        self.time = time;
        self.steps += 1;
        self.dt_prev = dt;
        Ok(StepStats {
            dt: dt as f64,
            iterations,
            density_error_mean: info.f(INFO_ERR_MEAN) as f64,
            density_error_max: info.f(INFO_ERR_MAX) as f64,
            max_speed: after.f(INFO_SPEED) as f64,
            escaped: after.words[INFO_ESCAPED],
            retries,
            hit_iteration_cap: !self.params.is_wcsph() && info.words[INFO_CONVERGED] == 0,
            clamped_at_dt_min: clamped,
            round_trips: trips + 1,
            compression_mean: after.f(INFO_COMPRESSION_MEAN) as f64,
            compression_max: after.f(INFO_COMPRESSION_MAX) as f64,
            wall_contacts: info.words[INFO_CONTACTS],
            wall_overshoot: info.f(INFO_OVERSHOOT) as f64,
            emitted,
            removed,
        })
    }

    fn probes_due(&mut self, time: f64) {
        self.probes_due = Some(time);
    }

    /// The sums the last commit read back when it summed at this state, else summed now.
    fn probe_sums(&mut self) -> Result<Vec<crate::probes::PointSums>> {
        if self.probe_count == 0 {
            return Ok(Vec::new());
        }
        if let Some((steps, sums)) = self.probe_sums.take() {
            if steps == self.steps {
                return Ok(sums);
            }
        }
        self.place_probe_points(self.time);
        let mut enc = self.encoder("wgsph.probes");
        self.encode_probe_sums(&mut enc);
        let bytes = super::probes::POINT_SUMS_BYTES * self.probe_count as u64;
        let (_, words) =
            self.submit_and_read_info_with(enc, Some((&self.bufs.probe_readback, bytes)))?;
        Ok(super::probes::point_sums_from(
            &words.expect("the sums read back"),
        ))
    }

    fn snapshot(&self) -> Result<Snapshot> {
        let n64 = self.n as u64;
        let ids: Vec<u32> = self.read(&self.bufs.id, WORD * n64)?;
        let x: Vec<[f32; 4]> = self.read(&self.bufs.x, VEC4 * n64)?;
        let v: Vec<[f32; 4]> = self.read(&self.bufs.v, VEC4 * n64)?;
        let rho: Vec<f32> = self.read(&self.bufs.rho, WORD * n64)?;
        let p: Vec<f32> = self.read(&self.bufs.p, WORD * n64)?;
        let xyz = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
        Ok(Snapshot::from_sorted(&ids, |k| {
            (xyz(x[k]), xyz(v[k]), rho[k], p[k])
        }))
    }

    fn state(&self) -> Result<SolverState> {
        let mut state = SolverState::from_snapshot(
            self.snapshot()?,
            self.time,
            self.steps,
            self.dt_prev,
            self.gradient_scale,
        );
        state.next_id = self.next_id;
        state.layers.clone_from(&self.layers);
        if let Some(m) = &self.moving {
            state.bodies = m.movers.floating_states();
        }
        Ok(state)
    }

    fn bodies(&self) -> Vec<crate::bodies::RigidBody> {
        self.moving
            .as_ref()
            .map_or_else(Vec::new, |m| m.movers.floating().cloned().collect())
    }

    fn restore(&mut self, state: &SolverState) -> Result<()> {
        state.check_count(self.n as usize, !self.flows.is_empty())?;
        let n = state.positions.len();
        if n > self.most_capacity as usize {
            return Err(Error::Unsupported(format!(
                "the saved state has {n} particles, more than the {} this scene can hold (its fluid and all its emitters lay)",
                self.most_capacity
            )));
        }
        if n > self.capacity as usize {
            self.remake_buffers(n as u32);
        }
        let q = &self.ctx.queue;
        q.write_buffer(
            &self.bufs.x_new,
            0,
            bytemuck::cast_slice(&vec4s(&state.positions)),
        );
        q.write_buffer(
            &self.bufs.v_new,
            0,
            bytemuck::cast_slice(&vec4s(&state.velocities)),
        );
        q.write_buffer(&self.bufs.p_tmp, 0, bytemuck::cast_slice(&state.pressures));
        q.write_buffer(&self.bufs.id_tmp, 0, bytemuck::cast_slice(&state.ids));
        self.set_live(n as u32);
        self.next_id = state.next_id;
        if state.layers.len() == self.layers.len() {
            self.layers.clone_from(&state.layers);
        }
        self.time = state.time;
        self.steps = state.steps;
        self.probe_sums = None;
        self.dt_prev = state.dt_prev;
        self.write_step(StepUniform {
            dt: self.dt_prev,
            ..Default::default()
        });
        self.reset_info();
        self.set_gradient_scale(state.gradient_scale);
        if let Some(m) = self.moving.as_mut() {
            m.movers.set_floating_states(&state.bodies);
        }
        self.place_samples(state.time);
        self.write_poses();
        let mut enc = self.encoder("wgsph.restore");
        self.encode_prepare(&mut enc);
        self.info = self.submit_and_read_info(enc)?;
        self.next_gradient_scale = self.scale_after_commit();
        Ok(())
    }

    fn time(&self) -> f64 {
        self.time
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn fluid_count(&self) -> usize {
        self.n as usize
    }
    fn boundary_count(&self) -> usize {
        self.nb as usize
    }
    fn backend(&self) -> &'static str {
        "gpu"
    }
    fn enable_profiling(&mut self) -> bool {
        GpuIisph::enable_profiling(self)
    }

    fn stage_seconds(&self) -> Vec<(&'static str, f64)> {
        self.profiler
            .as_ref()
            .map_or_else(Vec::new, |p| p.totals.borrow().clone())
    }

    fn device_bytes(&self) -> Option<u64> {
        Some(GpuIisph::device_bytes(self))
    }

    fn dispatches(&self) -> Option<u64> {
        Some(self.dispatches.get())
    }

    fn round_trip_seconds(&self, trips: u32) -> Option<f64> {
        GpuIisph::round_trip_seconds(self, trips).ok()
    }
}
