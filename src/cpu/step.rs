//! One CPU step, in the paper's order: viscosity bound → Δt (CFL, the pressure limit, the
//! frame bound) → v* (`predict.rs`) → s_i, a_ii (`source.rs`) → relaxed Jacobi (`jacobi.rs`)
//! → integrate (`integrate.rs`), retried with half the Δt when a particle would jump more than
//! a spacing → sort, lists, density and the active walls for the next step (`prepare`).

use rayon::prelude::*;

use super::iisph::{CpuIisph, StageTimers};
use crate::error::{Error, Result};
use crate::solver::{Snapshot, Solver, SolverState, StepStats};
use crate::step_rules::{advance_time, check_dt_limit, fluid_depth, MAX_RETRIES};

/// What the pressure stage returned: (iterations, mean error, max error, hit the cap).
type Solve = (u32, f64, f64, bool);

impl CpuIisph {
    /// Runs `stage` and adds its wall time to the timer `slot` picks.
    fn timed<R>(
        &mut self,
        slot: fn(&mut StageTimers) -> &mut f64,
        stage: impl FnOnce(&mut Self) -> R,
    ) -> R {
        let t0 = std::time::Instant::now();
        let r = stage(self);
        *slot(&mut self.timers) += t0.elapsed().as_secs_f64();
        r
    }

    /// Sort, neighbour lists, density, active boundary: everything that depends on positions.
    pub(super) fn prepare(&mut self) {
        // The count changes where fluid is emitted or removed, and on a restore.
        self.a_p.resize(self.x.len(), glam::Vec3::ZERO);
        self.timed(
            |t| &mut t.sort,
            |s| {
                s.move_bodies();
                s.sort();
            },
        );
        self.timed(|t| &mut t.neighbours, Self::build_lists);
        self.timed(|t| &mut t.density, Self::compute_density);
        self.timed(|t| &mut t.boundary, Self::rebuild_boundary);
    }

    /// Δt from CFL (λ d / max|v + Δt g|, with the previous Δt), the pressure limit, the clamps
    /// and the caller's bound.
    pub(super) fn choose_dt(&mut self, dt_limit: f64) -> (f32, bool) {
        let (dt_prev, g) = (self.dt_prev, self.params.gravity());
        let vmax = self
            .v
            .par_iter()
            .map(|&v| (v + dt_prev * g).length())
            .reduce(|| 0.0f32, f32::max)
            .max(self.moving.as_ref().map_or(0.0, |m| m.max_speed()));
        // Only IISPH reads p̄: for the time-step limit and, with the fluid's height, the
        // fewest iterations (the GPU skips the same reductions for WCSPH).
        let pressure_mean = if self.params.is_wcsph() {
            self.depth = 0.0;
            0.0
        } else {
            let p = self.mean_pressure();
            self.depth = fluid_depth(&self.params, p, self.fluid_height());
            p
        };
        let (dt, clamped, cfl_dt) =
            self.rules
                .choose_dt(&self.params, vmax, pressure_mean, dt_limit);
        self.cfl_dt = cfl_dt;
        (dt, clamped)
    }

    /// v*, then the pressure (the IISPH solve, or WCSPH's state equation), then the
    /// integration into x_new / v_new; returns the pressure stage's result and the largest
    /// displacement.
    fn solve_and_integrate(&mut self, dt: f32) -> (Solve, f32) {
        let solve = if self.params.is_wcsph() {
            self.timed(|t| &mut t.predict, |s| s.predict_velocity(dt));
            self.timed(|t| &mut t.solve, Self::state_equation_pressure)
        } else {
            self.timed(
                |t| &mut t.predict,
                |s| {
                    s.predict_velocity(dt);
                    s.source_and_diagonal(dt);
                },
            );
            self.timed(|t| &mut t.solve, |s| s.solve_pressure(dt))
        };
        let moved = self.timed(|t| &mut t.integrate, |s| s.integrate(dt));
        (solve, moved)
    }

    /// The step of `dt` from the current state, redone with half the Δt (at most
    /// `MAX_RETRIES` times, not below dt_min) while a particle would move more than one
    /// spacing. Returns the Δt taken, the retries and the pressure stage's result.
    fn step_with_retries(&mut self, mut dt: f32) -> (f32, u32, Solve) {
        let dt_min = self.rules.time.dt_min as f32;
        let spacing = self.params.spacing();
        let mut p_start = std::mem::take(&mut self.p_start);
        p_start.clone_from(&self.p);
        let mut retries = 0;
        let solve = loop {
            let (solve, moved) = self.solve_and_integrate(dt);
            if (moved.is_finite() && moved <= spacing) || dt <= dt_min || retries >= MAX_RETRIES {
                break solve;
            }
            retries += 1;
            dt = (dt * 0.5).max(dt_min);
            self.p.copy_from_slice(&p_start);
        };
        self.p_start = p_start;
        (dt, retries, solve)
    }

    /// The integrated state becomes the current one, prepared for the next step (sorted, with
    /// lists and densities at the new positions, so a snapshot's densities belong to its
    /// positions).
    fn commit(&mut self) {
        std::mem::swap(&mut self.x, &mut self.x_new);
        std::mem::swap(&mut self.v, &mut self.v_new);
        self.gradient_scale = self.next_gradient_scale;
        self.prepare();
    }
}

impl Solver for CpuIisph {
    fn step(&mut self, dt_limit: f64) -> Result<StepStats> {
        check_dt_limit(dt_limit)?;
        self.timed(|t| &mut t.viscosity, Self::viscosity_rate);
        let (dt, clamped) = self.choose_dt(dt_limit);
        let (dt, retries, (iterations, mean, max, capped)) = self.step_with_retries(dt);
        self.float_bodies(dt);
        self.drive_inflow(dt);
        if let Some((id, quantity)) = self.find_non_finite() {
            return Err(Error::Numerical {
                step: self.steps + 1,
                time: self.time,
                message: format!(
                    "particle {id} got a non-finite {quantity} (Δt = {dt:.3e} s); the last good state is kept"
                ),
            });
        }
        let escaped = self.confine(dt);
        self.timed(|t| &mut t.integrate, |s| s.shift(dt));
        let (emitted, removed) = self.exchange(advance_time(self.time, dt, dt_limit));
        // The new state's time, which the moving obstacles' poses for the next lists read.
        self.time = advance_time(self.time, dt, dt_limit);
        self.commit();
        let max_speed = self
            .v
            .par_iter()
            .map(|v| v.length())
            .reduce(|| 0.0f32, f32::max);
        let (compression_mean, compression_max) = self.compression();
        self.steps += 1;
        self.dt_prev = dt;
        Ok(StepStats {
            dt: dt as f64,
            iterations,
            density_error_mean: mean,
            density_error_max: max,
            max_speed: max_speed as f64,
            escaped,
            retries,
            hit_iteration_cap: capped,
            clamped_at_dt_min: clamped,
            round_trips: 0,
            compression_mean,
            compression_max,
            wall_contacts: self.contacts.0,
            wall_overshoot: self.contacts.1 as f64,
            emitted,
            removed,
        })
    }

    fn probe_sums(&mut self) -> Result<Vec<crate::probes::PointSums>> {
        let s = self.snapshot()?;
        let points = self.probe_motion.place(&self.probe_points, self.time);
        Ok(crate::probes::point_sums(&points, &self.params, &s))
    }

    fn snapshot(&self) -> Result<Snapshot> {
        Ok(Snapshot::from_sorted(&self.id, |k| {
            (self.x[k], self.v[k], self.rho[k], self.p[k])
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
            state.bodies = m.floating_states();
        }
        Ok(state)
    }

    fn bodies(&self) -> Vec<crate::bodies::RigidBody> {
        self.moving
            .as_ref()
            .map_or_else(Vec::new, |m| m.floating().cloned().collect())
    }

    fn restore(&mut self, state: &SolverState) -> Result<()> {
        let n = self.x.len();
        state.check_count(n, !self.flows.is_empty())?;
        self.x.clone_from(&state.positions);
        self.v.clone_from(&state.velocities);
        self.p.clone_from(&state.pressures);
        self.id.clone_from(&state.ids);
        self.next_id = state.next_id;
        if state.layers.len() == self.layers.len() {
            self.layers.clone_from(&state.layers);
        }
        if let Some(m) = self.moving.as_mut() {
            m.set_floating_states(&state.bodies);
        }
        self.time = state.time;
        self.steps = state.steps;
        self.dt_prev = state.dt_prev;
        self.gradient_scale = state.gradient_scale;
        self.prepare();
        Ok(())
    }

    fn stage_seconds(&self) -> Vec<(&'static str, f64)> {
        let t = &self.timers;
        vec![
            ("sort", t.sort),
            ("neighbour lists", t.neighbours),
            ("density", t.density),
            ("active boundary", t.boundary),
            ("viscosity bound", t.viscosity),
            ("v*, source, a_ii", t.predict),
            ("Jacobi", t.solve),
            ("integrate", t.integrate),
        ]
    }

    fn time(&self) -> f64 {
        self.time
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn fluid_count(&self) -> usize {
        self.x.len()
    }
    fn boundary_count(&self) -> usize {
        self.xb.len()
    }
    fn host_bytes(&self) -> Option<u64> {
        Some(self.heap_bytes())
    }

    fn backend(&self) -> &'static str {
        "cpu"
    }
}
