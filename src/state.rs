//! The fluid's state as a backend hands it out, path-neutral: a snapshot in particle id order
//! for export and probes, the persistent state for checkpoints, and the per-stage arrays the
//! parity tests compare.

use glam::Vec3;

use crate::error::Result;

/// The fluid in ascending id order. Ids are unique over a run: 0 … n − 1 at its start, and
/// each emitted particle a new one; a removed particle's id is never reused.
#[derive(Clone, Debug, Default)]
pub struct Snapshot {
    pub ids: Vec<u32>,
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
            ids: vec![0; n],
            positions: vec![Vec3::ZERO; n],
            velocities: vec![Vec3::ZERO; n],
            densities: vec![0.0; n],
            pressures: vec![0.0; n],
        };
        // Dense ids (no particle removed) index directly; otherwise sort the slots by id.
        let dense = ids.iter().all(|&id| (id as usize) < n);
        let mut slots: Vec<usize> = (0..n).collect();
        if dense {
            for (k, &id) in ids.iter().enumerate() {
                slots[id as usize] = k;
            }
        } else {
            slots.sort_unstable_by_key(|&k| ids[k]);
        }
        for (i, &k) in slots.iter().enumerate() {
            s.ids[i] = ids[k];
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
    /// Each particle's id, ascending (0 … n − 1 until something is emitted or removed).
    pub ids: Vec<u32>,
    /// The id the next emitted particle gets.
    pub next_id: u32,
    /// The layers each emitter has laid (`flows::Flows::layers_due`).
    pub layers: Vec<u64>,
    /// The floating bodies' states, in scene order.
    pub bodies: Vec<crate::bodies::RigidState>,
}

impl SolverState {
    /// Refuses a state whose particle count is not the scene's `n` where nothing emits or
    /// removes (`varying` false); with emitters, sinks or open faces any count is the scene's.
    pub fn check_count(&self, n: usize, varying: bool) -> Result<()> {
        if varying || (self.positions.len() == n && self.ids.len() == n) {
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
        let next_id = snapshot.ids.iter().max().map_or(0, |&m| m + 1);
        SolverState {
            time,
            steps,
            dt_prev,
            positions: snapshot.positions,
            velocities: snapshot.velocities,
            pressures: snapshot.pressures,
            gradient_scale,
            ids: snapshot.ids,
            next_id,
            layers: Vec::new(),
            bodies: Vec::new(),
        }
    }
}
