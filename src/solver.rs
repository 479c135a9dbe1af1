//! What every backend provides: one step at a time, statistics per step, and the fluid's
//! state (`crate::state`) for export, probes and checkpoints.

use serde::Serialize;

use crate::error::Result;
pub use crate::state::{Snapshot, SolverState, StageData};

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
    /// Particles the emitters laid at the end of the step.
    pub emitted: u32,
    /// Particles the sinks and open faces removed at the end of the step.
    pub removed: u32,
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
    /// Bytes the CPU path's particle data, lists and scratch hold on the host (None on the
    /// GPU path).
    fn host_bytes(&self) -> Option<u64> {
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
    /// The floating bodies, in scene order (none on a path without them).
    fn bodies(&self) -> Vec<crate::bodies::RigidBody> {
        Vec::new()
    }
}

/// Which adapter a GPU run used, as `summary.json` reports it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct AdapterInfo {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    /// The driver's own version string ("Mesa 22.3.6 (LLVM 15.0.6)" for lavapipe), empty where
    /// the backend reports none: two drivers for one adapter can differ severalfold in speed.
    pub driver: String,
}

impl std::fmt::Display for AdapterInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}, {}", self.name, self.backend, self.device_type)?;
        if !self.driver.is_empty() {
            write!(f, ", {}", self.driver)?;
        }
        write!(f, ")")
    }
}
