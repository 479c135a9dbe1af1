//! What every backend provides: one step at a time, statistics per step, and a snapshot of the
//! fluid in id order for export.

use glam::Vec3;

use crate::error::Result;
use crate::params::Params;
use crate::scene::TimeSettings;

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Time step taken (s).
    pub dt: f64,
    /// Jacobi iterations of the pressure solve (0 for WCSPH).
    pub iterations: u32,
    /// IISPH: mean predicted compression over all fluid particles at exit, (1/N) Σ max(e_i, 0).
    /// WCSPH: the actual compression of the densities the state equation used.
    pub density_error_mean: f64,
    /// Largest single-particle value of the same.
    pub density_error_max: f64,
    /// Largest particle speed after the step (m/s).
    pub max_speed: f64,
    /// Particles that left the domain in this step and were put back inside (a guard rail:
    /// the wall contact stops every particle on the wall planes first, so this stays 0 unless
    /// something is wrong).
    pub escaped: u32,
    /// Particles the wall contact stopped on a wall plane in this step: the pressure solve's
    /// step would have carried them past it.
    pub wall_contacts: u32,
    /// The deepest such overshoot the contact prevented (m).
    pub wall_overshoot: f64,
    /// Times the step was redone with half the time step because a particle would have moved
    /// more than one spacing.
    pub retries: u32,
    /// The solve stopped at `max_iterations` without meeting η.
    pub hit_iteration_cap: bool,
    /// The CFL step was clamped at `dt_min`.
    pub clamped_at_dt_min: bool,
    /// Host–device round trips the step took (GPU path: one per Jacobi batch, one for the
    /// commit; 0 on the CPU path).
    pub round_trips: u32,
    /// Actual compression after the step, from the densities at the new positions:
    /// (1/N) Σ max(ρ_i/ρ0 − 1, 0) and the largest single particle's (fractions of ρ0).
    pub compression_mean: f64,
    pub compression_max: f64,
}

/// The fluid in id order.
#[derive(Clone, Debug, Default)]
pub struct Snapshot {
    pub positions: Vec<Vec3>,
    pub velocities: Vec<Vec3>,
    pub densities: Vec<f32>,
    pub pressures: Vec<f32>,
}

impl Snapshot {
    /// The fluid in id order from arrays in the solver's sorted order: slot k holds particle
    /// `ids[k]`, whose (x, v, ρ, p) `at(k)` gives.
    pub fn from_sorted(ids: &[u32], at: impl Fn(usize) -> (Vec3, Vec3, f32, f32)) -> Snapshot {
        let n = ids.len();
        let mut s = Snapshot {
            positions: vec![Vec3::ZERO; n],
            velocities: vec![Vec3::ZERO; n],
            densities: vec![0.0; n],
            pressures: vec![0.0; n],
        };
        for (k, &id) in ids.iter().enumerate() {
            let i = id as usize;
            (
                s.positions[i],
                s.velocities[i],
                s.densities[i],
                s.pressures[i],
            ) = at(k);
        }
        s
    }
}

/// A simulation backend: the CPU reference path or the GPU path.
pub trait Solver: Send {
    /// Advances by one step of at most `dt_limit` seconds (the frame scheduler's bound).
    fn step(&mut self, dt_limit: f64) -> Result<StepStats>;
    /// The fluid state, in particle id order (read back from the device on the GPU path).
    fn snapshot(&self) -> Result<Snapshot>;
    /// Simulated time (s).
    fn time(&self) -> f64;
    /// Steps taken.
    fn steps(&self) -> u64;
    fn fluid_count(&self) -> usize;
    fn boundary_count(&self) -> usize;
    /// "cpu" or "gpu".
    fn backend(&self) -> &'static str;
    /// Everything needed to continue the run exactly (for checkpoints).
    fn state(&self) -> Result<SolverState>;
    /// Replaces the state with a saved one (same particle count) and prepares the next step.
    fn restore(&mut self, state: &SolverState) -> Result<()>;
    /// Starts measuring stages where that costs something (GPU timestamps); true when the
    /// backend measures them.
    fn enable_profiling(&mut self) -> bool {
        true
    }
    /// Seconds spent in each stage since measuring started (empty where not measured): wall
    /// time on the CPU path, device time from timestamp queries on the GPU path.
    fn stage_seconds(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
    /// Mean seconds of one host–device round trip, measured over `trips` (None on the CPU).
    fn round_trip_seconds(&self, _trips: u32) -> Option<f64> {
        None
    }
    /// Bytes the scene holds on the device (None on the CPU).
    fn device_bytes(&self) -> Option<u64> {
        None
    }
    /// Asks for the probe points' sums (`Sampled::probe_points`) after the first step that
    /// ends at or after `time`: the GPU path then sums them on the device in that step's last
    /// submission and reads them back with its `info`. Without it, `probe_sums` costs the GPU
    /// path a submission of its own.
    fn probes_due(&mut self, _time: f64) {}
    /// The sums at the probe points for the current state (`probes::point_sums`).
    fn probe_sums(&mut self) -> Result<Vec<crate::probes::PointSums>>;
    /// Compute dispatches recorded so far (None on the CPU). A Jacobi batch records its
    /// iterations' dispatches whether or not the solve converges before them.
    fn dispatches(&self) -> Option<u64> {
        None
    }
}

/// The per-stage arrays of one solve in sorted order, for parity tests between the paths.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageData {
    /// Particle id of each sorted slot.
    pub ids: Vec<u32>,
    /// First sorted slot of each cell (cells + 1 entries).
    pub cell_start: Vec<u32>,
    pub positions: Vec<Vec3>,
    pub density: Vec<f32>,
    /// s_i.
    pub source: Vec<f32>,
    /// a_ii.
    pub diagonal: Vec<f32>,
    pub pressure: Vec<f32>,
    /// a^p_i after the solve.
    pub pressure_accel: Vec<Vec3>,
    pub iterations: u32,
}

/// The persistent state of a solver, in particle id order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolverState {
    pub time: f64,
    pub steps: u64,
    /// The last Δt (the CFL estimate of the next step uses it).
    pub dt_prev: f32,
    pub positions: Vec<Vec3>,
    pub velocities: Vec<Vec3>,
    /// Last pressures (the warm start of the next solve).
    pub pressures: Vec<f32>,
    /// The kernel-gradient scale the current neighbour sums use (see
    /// `Params::gradient_correction`; it follows the particle arrangement from step to step).
    pub gradient_scale: f32,
}

impl SolverState {
    /// Refuses a state whose particle count is not the scene's `n`.
    pub fn check_count(&self, n: usize) -> Result<()> {
        if self.positions.len() == n {
            Ok(())
        } else {
            Err(crate::Error::Unsupported(format!(
                "the saved state has {} particles, the scene {n}",
                self.positions.len()
            )))
        }
    }

    /// The state of a solver at `time` after `steps`, from its snapshot.
    pub fn from_snapshot(
        snapshot: Snapshot,
        time: f64,
        steps: u64,
        dt_prev: f32,
        gradient_scale: f32,
    ) -> SolverState {
        SolverState {
            time,
            steps,
            dt_prev,
            positions: snapshot.positions,
            velocities: snapshot.velocities,
            pressures: snapshot.pressures,
            gradient_scale,
        }
    }
}

/// The time step both paths take: fixed, or by CFL from `vmax` = max|v + Δt_prev g| (for
/// WCSPH, λ d / (c + vmax): sound must not cross more than λ spacings per step), and for IISPH
/// also at most λ_p d / √(2 p̄ / ρ0) from the mean pressure p̄ (`TimeSettings::pressure_cfl`),
/// clamped to [dt_min, dt_max], then fitted to the caller's bound: when the bound (a frame time)
/// is less than two steps away it is reached in one or two equal steps, never with a sliver.
/// Returns (Δt, whether the CFL step was clamped at dt_min).
pub fn choose_dt(
    ts: &TimeSettings,
    params: &Params,
    vmax: f32,
    pressure_mean: f32,
    dt_limit: f64,
) -> (f32, bool) {
    let mut clamped = false;
    let mut dt = if let Some(fixed) = ts.dt {
        fixed as f32
    } else {
        let lambda_d = ts.cfl as f32 * params.spacing();
        let mut dt = if params.is_wcsph() {
            lambda_d / (params.sound_speed + vmax)
        } else if vmax > 0.0 {
            lambda_d / vmax
        } else {
            ts.dt_max as f32
        };
        let pressure_speed = (2.0 * pressure_mean / params.rest_density).sqrt();
        if !params.is_wcsph() && pressure_speed > 0.0 {
            dt = dt.min(ts.pressure_cfl as f32 * params.spacing() / pressure_speed);
        }
        if dt < ts.dt_min as f32 {
            clamped = true;
        }
        dt.clamp(ts.dt_min as f32, ts.dt_max as f32)
    };
    let limit = dt_limit as f32;
    if limit <= dt {
        dt = limit;
    } else if limit < 2.0 * dt {
        dt = 0.5 * limit;
    }
    (dt, clamped)
}

/// The simulated time after a step of `dt` from `time` that was bounded by `dt_limit`. A step
/// that took the whole bound (`dt` is the bound rounded to f32) lands exactly on the bound's
/// end, a frame time or the run's end, instead of a rounding error short of it: otherwise the
/// run loop would see the end not yet reached and take a sliver step of ~1e-11 s, whose
/// pressures (∝ 1/Δt²) then spoil the next step's warm start.
pub fn advance_time(time: f64, dt: f32, dt_limit: f64) -> f64 {
    if dt == dt_limit as f32 {
        time + dt_limit
    } else {
        time + dt as f64
    }
}

/// The bound a step is given must leave time to step: a zero, negative or NaN bound is the
/// caller's error, not a step of that length (an infinite one means no bound).
pub fn check_dt_limit(dt_limit: f64) -> Result<()> {
    if dt_limit > 0.0 {
        Ok(())
    } else {
        Err(crate::Error::Unsupported(format!(
            "a step was asked to take at most {dt_limit} s: the bound must be a positive time"
        )))
    }
}
