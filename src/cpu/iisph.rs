//! Implicit incompressible SPH on the CPU (Ihmsen et al. 2014, "Implicit Incompressible SPH";
//! notation of Teschner's lecture "Incompressibility — Pressure Computation"): the solver's
//! data, its construction and the probes the parity tests and benches use.
//!
//! One stage, one file, with the GPU family of the same name beside it: `neighbours.rs` (the
//! sort and the lists), `density.rs`, `predict.rs` (viscosity, gravity, the wall contact),
//! `source.rs` (s_i and a_ii), `boundary.rs` (the wall pressures), `jacobi.rs` (the solve),
//! `integrate.rs`, `reduce.rs`; `step.rs` calls them in the paper's order. Walls are static
//! samples with Ψ_b = m whose pressure is extrapolated from the fluid. All per-particle arrays
//! are kept in the grid's (cell, id) order; sums run over the neighbour lists in that order,
//! so a run is deterministic.

use glam::Vec3;

use super::boundary::ActiveBoundary;
use super::neighbours::{Csr, FluidPair};
use crate::grid::{permute, Grid};
use crate::kernel::Kernel;
use crate::params::Params;
use crate::sampling::Sampled;
use crate::scene::ErrorMeasure;
use crate::state::StageData;
use crate::step_rules::{StepRules, ISOLATED_DIAGONAL};

/// The CPU IISPH solver: owns all particle data and scratch, allocates nothing per step once
/// the buffers have grown.
pub struct CpuIisph {
    pub(super) params: Params,
    pub(super) kernel: Kernel,
    pub(super) rules: StepRules,
    pub(super) time: f64,
    pub(super) steps: u64,
    pub(super) dt_prev: f32,
    /// The fluid's depth in layers at this step's start (IISPH, `fluid_depth`): the fewest
    /// iterations of its solve (`solve_bounds`).
    pub(super) depth: f32,
    /// The CFL step of this step (`StepRules::cfl_step`; 0 before the first), against which
    /// the density rates measure its Δt.
    pub(super) cfl_dt: f32,
    /// The obstacles' boxes for the wall contact (`Sampled::obstacles`).
    pub(super) obstacles: Vec<(Vec3, Vec3)>,
    /// The mesh obstacles' distance fields for the wall contact (`Sampled::sdfs`).
    pub(super) fields: Vec<crate::geometry::SdfGrid>,
    /// The points the probes read (`Sampled::probe_points`), and those that move.
    pub(super) probe_points: Vec<crate::probes::ProbePoint>,
    pub(super) probe_motion: crate::probes::PointMotion,
    /// The emitters, sinks and open faces (`Sampled::flows`), the id the next emitted
    /// particle gets, and the layers each emitter has laid.
    pub(super) flows: crate::flows::Flows,
    pub(super) next_id: u32,
    pub(super) layers: Vec<u64>,
    /// |a_ii| of an interior lattice particle per unit Δt².
    pub(super) diagonal_scale: f32,
    /// The kernel-gradient scale of the current neighbour lists, and the one the next lists
    /// take (from this arrangement's moment, see `kernel::next_gradient_scale`).
    pub(super) gradient_scale: f32,
    pub(super) next_gradient_scale: f32,

    // Fluid state in sorted order.
    pub(super) x: Vec<Vec3>,
    pub(super) v: Vec<Vec3>,
    pub(super) id: Vec<u32>,
    pub(super) p: Vec<f32>,

    // Per-step data.
    pub(super) grid: Grid,
    /// Each particle's fluid neighbours j (with ∇W_ij) and its wall neighbours b (with W_ib
    /// and ∇W_ib), in sorted-slot order.
    pub(super) fluid_nbrs: Csr<FluidPair>,
    pub(super) wall_nbrs: Csr,
    /// Σ_j W_ij over each particle's fluid neighbours, from the list build.
    pub(super) w_fluid: Vec<f32>,
    /// p_i / ρ_i², for the pressure acceleration's neighbour sums.
    pub(super) p_over_rho2: Vec<f32>,
    pub(super) rho: Vec<f32>,
    /// Gershgorin bound D_i of the viscosity operator's row, Σ_k c_ik (1/m²; ν D_i is a rate).
    pub(super) visc_rate: Vec<f32>,
    /// Each particle's ν + ν_t, with the eddy viscosity only (`Params::eddy_length2`; empty
    /// without it).
    pub(super) nu_i: Vec<f32>,
    pub(super) v_star: Vec<Vec3>,
    pub(super) grad_sum: Vec<Vec3>,
    pub(super) s: Vec<f32>,
    pub(super) aii: Vec<f32>,
    pub(super) a_p: Vec<Vec3>,
    pub(super) err: Vec<f32>,
    pub(super) x_new: Vec<Vec3>,
    pub(super) v_new: Vec<Vec3>,
    pub(super) scratch_v3: Vec<Vec3>,
    pub(super) scratch_v3b: Vec<Vec3>,
    pub(super) scratch_f: Vec<f32>,
    pub(super) scratch_u: Vec<u32>,
    pub(super) p_start: Vec<f32>,
    /// Per-chunk (sum, max) of the density error, reused by every iteration.
    pub(super) partial: Vec<(f64, f32)>,
    /// Per-chunk (Σ moment, interior count) of the gradient moment, reused every step.
    pub(super) moment_partial: Vec<(f64, u32)>,

    /// Wall seconds spent per stage since construction (for `bench`).
    pub(super) timers: StageTimers,
    /// The last integration's wall contacts: (particles stopped on a wall plane, deepest
    /// overshoot they were stopped from, m).
    pub(super) contacts: (u32, f32),

    // Boundary: static samples, their grid, and the per-step active set.
    pub(super) xb: Vec<Vec3>,
    pub(super) psi: f32,
    pub(super) bgrid: Grid,
    pub(super) active: ActiveBoundary,
    /// The moving obstacles (`None` when nothing moves: the samples stay sorted as built).
    pub(super) moving: Option<super::motion::MovingBoundary>,
}

impl CpuIisph {
    /// Bytes the particle data, the lists, the grids and the scratch hold (their capacity;
    /// the scene's obstacles, fields and probes aside), for `wgsph bench`'s bytes per particle.
    pub fn heap_bytes(&self) -> u64 {
        fn bytes<T>(v: &Vec<T>) -> u64 {
            (v.capacity() * std::mem::size_of::<T>()) as u64
        }
        macro_rules! sum {
            ($($f:ident),*) => { 0 $(+ bytes(&self.$f))* };
        }
        sum!(
            x,
            v,
            id,
            p,
            w_fluid,
            p_over_rho2,
            rho,
            visc_rate,
            nu_i,
            v_star,
            grad_sum,
            s,
            aii,
            a_p,
            err,
            x_new,
            v_new,
            scratch_v3,
            scratch_v3b,
            scratch_f,
            scratch_u,
            p_start,
            partial,
            moment_partial,
            xb
        ) + self.grid.heap_bytes()
            + self.bgrid.heap_bytes()
            + self.fluid_nbrs.heap_bytes()
            + self.wall_nbrs.heap_bytes()
            + self.active.heap_bytes()
    }
}

impl CpuIisph {
    pub fn new(params: Params, rules: StepRules, sampled: &Sampled) -> CpuIisph {
        let kernel = params.kernel();
        let n = sampled.fluid_positions.len();
        // Boundary samples are static: sort them into their own grid once.
        let mut bgrid = Grid::new(&params);
        let nb = sampled.boundary_positions.len();
        let bid: Vec<u32> = (0..nb as u32).collect();
        bgrid.build(&sampled.boundary_positions, &bid);
        let mut xb = Vec::new();
        permute(&bgrid.order, &sampled.boundary_positions, &mut xb);
        bgrid
            .order
            .iter_mut()
            .enumerate()
            .for_each(|(k, o)| *o = k as u32);

        let diagonal_scale = params.diagonal_scale();
        let mut solver = CpuIisph {
            params,
            kernel,
            dt_prev: rules.first_dt(),
            rules,
            time: 0.0,
            steps: 0,
            depth: 0.0,
            cfl_dt: 0.0,
            obstacles: sampled.obstacles.clone(),
            fields: sampled.sdfs.clone(),
            probe_points: sampled.probe_points.clone(),
            probe_motion: sampled.probe_motion.clone(),
            flows: sampled.flows.clone(),
            next_id: n as u32,
            layers: vec![0; sampled.flows.nozzles.len()],
            diagonal_scale,
            gradient_scale: params.gradient_correction,
            next_gradient_scale: params.gradient_correction,
            x: sampled.fluid_positions.clone(),
            v: sampled.fluid_velocities.clone(),
            id: (0..n as u32).collect(),
            p: sampled.fluid_pressures.clone(),
            grid: Grid::new(&params),
            fluid_nbrs: Csr::default(),
            wall_nbrs: Csr::default(),
            w_fluid: Vec::new(),
            p_over_rho2: Vec::new(),
            rho: Vec::new(),
            visc_rate: Vec::new(),
            nu_i: Vec::new(),
            v_star: Vec::new(),
            grad_sum: Vec::new(),
            s: Vec::new(),
            aii: Vec::new(),
            a_p: vec![Vec3::ZERO; n],
            err: Vec::new(),
            x_new: Vec::new(),
            v_new: Vec::new(),
            scratch_v3: Vec::new(),
            scratch_v3b: Vec::new(),
            scratch_f: Vec::new(),
            scratch_u: Vec::new(),
            p_start: Vec::new(),
            partial: Vec::new(),
            moment_partial: Vec::new(),
            xb,
            psi: params.boundary_psi,
            bgrid,
            moving: super::motion::MovingBoundary::of(sampled),
            active: ActiveBoundary::default(),
            timers: StageTimers::default(),
            contacts: (0, 0.0),
        };
        solver.prepare();
        solver
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The kernel-gradient scale the next neighbour lists take (for parity tests).
    pub fn next_gradient_scale(&self) -> f32 {
        self.next_gradient_scale
    }

    /// For tests of the diagonal: with the current positions and a step of `dt`, returns
    /// (a_ii, (A e_i)_i − (A 0)_i) for the particle with id `particle`, where e_i is a unit
    /// pressure on that particle alone, evaluated with the matrix-free operator the solver uses.
    /// Restores the solver's pressures afterwards.
    pub fn diagonal_probe(&mut self, dt: f32, particle: u32) -> (f32, f32) {
        let i = self
            .id
            .iter()
            .position(|&id| id == particle)
            .expect("particle id exists");
        self.viscosity_rate();
        self.predict_velocity(dt);
        self.source_and_diagonal(dt);
        let saved = self.p.clone();
        let mut ap = Vec::new();
        let mut column = [0.0f32; 2];
        for (k, unit) in [0.0f32, 1.0].into_iter().enumerate() {
            self.p.iter_mut().for_each(|p| *p = 0.0);
            self.p[i] = unit;
            self.active.update_pressure(&self.p);
            self.update_p_over_rho2();
            self.pressure_accel();
            self.apply_operator(dt, &mut ap);
            column[k] = ap[i];
        }
        self.p = saved;
        (self.aii[i], column[1] - column[0])
    }

    /// Runs v*, source, a_ii and the pressure solve for a step of `dt` from the current state
    /// without integrating; returns the stage data in sorted order (the twin of
    /// `GpuIisph::probe_solve`) and leaves the pressures as they were.
    pub fn probe_solve(&mut self, dt: f32) -> StageData {
        self.viscosity_rate();
        self.predict_velocity(dt);
        self.source_and_diagonal(dt);
        let saved = self.p.clone();
        let (iterations, ..) = self.solve_pressure(dt);
        let data = StageData {
            ids: self.id.clone(),
            cell_start: self.grid.cell_start.clone(),
            positions: self.x.clone(),
            density: self.rho.clone(),
            source: self.s.clone(),
            diagonal: self.aii.clone(),
            pressure: self.p.clone(),
            pressure_accel: self.a_p.clone(),
            iterations,
        };
        self.p = saved;
        data
    }

    /// For benchmarks: the viscosity bound, v*, source and a_ii of a step of `dt` (what a
    /// solve starts from).
    pub fn bench_predict(&mut self, dt: f32) {
        self.viscosity_rate();
        self.predict_velocity(dt);
        self.source_and_diagonal(dt);
    }

    /// For benchmarks: one relaxed Jacobi iteration on the system of the last `bench_predict`
    /// (wall pressures, a^p, (Ap) and the update with its density error).
    pub fn bench_jacobi_iteration(&mut self, dt: f32) -> f64 {
        let tiny = ISOLATED_DIAGONAL * self.diagonal_scale * dt * dt;
        let signed = self.params.error_measure == ErrorMeasure::Signed as u32;
        self.update_p_over_rho2();
        self.jacobi_iteration(dt, tiny, signed).0
    }
}

/// Wall seconds per stage of the step.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct StageTimers {
    pub(super) sort: f64,
    pub(super) neighbours: f64,
    pub(super) density: f64,
    pub(super) boundary: f64,
    pub(super) viscosity: f64,
    pub(super) predict: f64,
    pub(super) solve: f64,
    pub(super) integrate: f64,
}
