//! Implicit incompressible SPH on the CPU (Ihmsen et al. 2014, "Implicit Incompressible SPH";
//! notation of Teschner's lecture "Incompressibility — Pressure Computation").
//!
//! One step reads like the paper:
//! sort → density → CFL → v* (gravity, viscosity) → source s_i and diagonal a_ii →
//! relaxed Jacobi on A p = s → integrate. Walls are static samples with Ψ_b = m whose pressure is
//! extrapolated from the fluid (see `boundary.rs`). All per-particle arrays are kept in the
//! grid's (cell, id) order; sums run over the neighbour lists in that order, so a run is
//! deterministic.

use glam::Vec3;
use rayon::prelude::*;

use super::boundary::ActiveBoundary;
use super::grid::{permute, Grid};
use super::neighbours::{Csr, FluidPair};
use crate::error::{Error, Result};
use crate::kernel::CubicSpline;
use crate::params::Params;
use crate::sampling::Sampled;
use crate::scene::{ErrorMeasure, TimeSettings};
use crate::solver::{Snapshot, Solver, SolverState, StageData, StepStats};

/// Fraction of an interior particle's |a_ii| below which a particle counts as isolated and gets
/// p = 0 (both paths) (a particle with a single neighbour at half the support still has ~4 % of it).
pub const ISOLATED_DIAGONAL: f32 = 1e-4;

/// Viscosity's discrete Laplacian factor 2(d + 2) in three dimensions.
const LAPLACIAN_FACTOR: f32 = 10.0;

/// Halvings of Δt tried when a step would move a particle more than one spacing.
pub const MAX_RETRIES: u32 = 10;

/// The CPU IISPH solver: owns all particle data and scratch, allocates nothing per step once
/// the buffers have grown.
pub struct CpuIisph {
    params: Params,
    kernel: CubicSpline,
    time_settings: TimeSettings,
    time: f64,
    steps: u64,
    dt_prev: f32,
    /// |a_ii| of an interior lattice particle per unit Δt².
    diagonal_scale: f32,
    /// The kernel-gradient scale of the current neighbour lists, and the one the next lists
    /// take (from this arrangement's moment, see `kernel::next_gradient_scale`).
    gradient_scale: f32,
    next_gradient_scale: f32,

    // Fluid state in sorted order.
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    id: Vec<u32>,
    p: Vec<f32>,

    // Per-step data.
    grid: Grid,
    ff: Csr<FluidPair>,
    fb: Csr,
    /// Σ_j W_ij over each particle's fluid neighbours, from the list build.
    w_fluid: Vec<f32>,
    /// p_i / ρ_i², for the pressure acceleration's neighbour sums.
    p_over_rho2: Vec<f32>,
    rho: Vec<f32>,
    /// m / ρ_i (the viscosity's volumes), with the density.
    m_over_rho: Vec<f32>,
    /// Gershgorin bound D_i of the viscosity operator's row, Σ_k c_ik (1/m²; ν D_i is a rate).
    visc_rate: Vec<f32>,
    v_star: Vec<Vec3>,
    grad_sum: Vec<Vec3>,
    s: Vec<f32>,
    aii: Vec<f32>,
    a_p: Vec<Vec3>,
    err: Vec<f32>,
    x_new: Vec<Vec3>,
    v_new: Vec<Vec3>,
    scratch_v3: Vec<Vec3>,
    scratch_v3b: Vec<Vec3>,
    scratch_f: Vec<f32>,
    scratch_u: Vec<u32>,
    p_start: Vec<f32>,
    /// Per-chunk (sum, max) of the density error, reused by every iteration.
    partial: Vec<(f64, f32)>,

    /// Wall seconds spent per stage since construction (for `bench`).
    timers: StageTimers,
    /// Counts `compute_diagonal` calls: the marks in its scratch arrays carry it, so none
    /// needs clearing.
    diagonal_generation: u32,
    /// The last integration's wall contacts: (particles stopped on a wall plane, deepest
    /// overshoot they were stopped from, m).
    contacts: (u32, f32),

    // Boundary: static samples, their grid, and the per-step active set.
    xb: Vec<Vec3>,
    psi: f32,
    bgrid: Grid,
    active: ActiveBoundary,
}

impl CpuIisph {
    pub fn new(params: Params, time_settings: TimeSettings, sampled: &Sampled) -> CpuIisph {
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

        let m = params.particle_mass;
        let diagonal_scale = params.diagonal_scale();
        let mut solver = CpuIisph {
            params,
            kernel,
            time_settings,
            time: 0.0,
            steps: 0,
            dt_prev: 0.0,
            diagonal_scale,
            gradient_scale: params.gradient_correction,
            next_gradient_scale: params.gradient_correction,
            x: sampled.fluid_positions.clone(),
            v: sampled.fluid_velocities.clone(),
            id: (0..n as u32).collect(),
            p: sampled.fluid_pressures.clone(),
            grid: Grid::new(&params),
            ff: Csr::default(),
            fb: Csr::default(),
            w_fluid: Vec::new(),
            p_over_rho2: Vec::new(),
            rho: Vec::new(),
            m_over_rho: Vec::new(),
            visc_rate: Vec::new(),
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
            xb,
            psi: m,
            bgrid,
            active: ActiveBoundary::default(),
            timers: StageTimers::default(),
            diagonal_generation: 0,
            contacts: (0, 0.0),
        };
        solver.dt_prev = solver
            .time_settings
            .dt
            .unwrap_or(solver.time_settings.dt_max) as f32;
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

    /// Sort, neighbour lists, density, active boundary: everything that depends on positions.
    fn prepare(&mut self) {
        let t0 = std::time::Instant::now();
        self.kernel = self.params.kernel_scaled(self.gradient_scale);
        self.grid.build(&self.x, &self.id);
        // Gather x, v, p and id into sorted order in one pass.
        let n = self.x.len();
        self.scratch_v3.resize(n, Vec3::ZERO);
        self.scratch_v3b.resize(n, Vec3::ZERO);
        self.scratch_f.resize(n, 0.0);
        self.scratch_u.resize(n, 0);
        let (x, v, p, id) = (&self.x, &self.v, &self.p, &self.id);
        self.grid
            .order
            .par_iter()
            .zip(self.scratch_v3.par_iter_mut())
            .zip(self.scratch_v3b.par_iter_mut())
            .zip(self.scratch_f.par_iter_mut())
            .zip(self.scratch_u.par_iter_mut())
            .for_each(|((((&o, xs), vs), ps), ids)| {
                let o = o as usize;
                (*xs, *vs, *ps, *ids) = (x[o], v[o], p[o], id[o]);
            });
        std::mem::swap(&mut self.x, &mut self.scratch_v3);
        std::mem::swap(&mut self.v, &mut self.scratch_v3b);
        std::mem::swap(&mut self.p, &mut self.scratch_f);
        std::mem::swap(&mut self.id, &mut self.scratch_u);
        // After the reorder the grid's slots are the array indices.
        self.grid
            .order
            .iter_mut()
            .enumerate()
            .for_each(|(k, o)| *o = k as u32);
        let t1 = std::time::Instant::now();
        self.timers.sort += (t1 - t0).as_secs_f64();

        self.ff.build(
            &self.kernel,
            &self.x,
            &self.grid,
            &self.x,
            true,
            Some(&mut self.w_fluid),
        );
        self.fb
            .build(&self.kernel, &self.x, &self.bgrid, &self.xb, false, None);
        let t2 = std::time::Instant::now();
        self.timers.neighbours += (t2 - t1).as_secs_f64();

        let m = self.params.particle_mass;
        let w0 = self.kernel.w_zero();
        let psi = self.psi;
        let (w_fluid, fb) = (&self.w_fluid, &self.fb);
        (0..self.x.len())
            .into_par_iter()
            .map(|i| {
                let fluid = w_fluid[i];
                let boundary: f32 = fb.of(i).iter().map(|p| p.w).sum();
                let rho = m * (w0 + fluid) + psi * boundary;
                (rho, m / rho)
            })
            .unzip_into_vecs(&mut self.rho, &mut self.m_over_rho);
        let (moment, interior) = self.gradient_moment();
        self.next_gradient_scale = crate::kernel::next_gradient_scale(
            self.gradient_scale,
            moment,
            interior,
            self.params.gradient_correction,
        );
        let t3 = std::time::Instant::now();
        self.timers.density += (t3 - t2).as_secs_f64();
        self.active.rebuild(
            &self.xb,
            &mut self.fb,
            &self.x,
            &self.rho,
            self.params.gravity(),
        );
        self.timers.boundary += t3.elapsed().as_secs_f64();
    }

    /// Σ of the interior particles' gradient moments (`kernel::gradient_moment`, over their
    /// fluid and wall neighbours, V = m/ρ0) and how many they are, summed in fixed chunks.
    /// Reads the wall lists before `ActiveBoundary::rebuild` renumbers them.
    fn gradient_moment(&self) -> (f64, u32) {
        let (x, xb, ff, fb, rho) = (&self.x, &self.xb, &self.ff, &self.fb, &self.rho);
        let rho0 = self.params.rest_density;
        let volume = self.params.particle_mass / rho0;
        let interior = crate::kernel::INTERIOR_DENSITY * rho0;
        let chunks: Vec<(f64, u32)> = (0..x.len().div_ceil(ERROR_CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut acc = (0.0f64, 0u32);
                for i in c * ERROR_CHUNK..((c + 1) * ERROR_CHUNK).min(x.len()) {
                    if rho[i] < interior {
                        continue;
                    }
                    let mut sum = 0.0f32;
                    for pair in ff.of(i) {
                        sum -= pair.grad.dot(x[i] - x[pair.k as usize]);
                    }
                    for pair in fb.of(i) {
                        sum -= pair.grad.dot(x[i] - xb[pair.k as usize]);
                    }
                    acc.0 += crate::kernel::gradient_moment(volume, sum) as f64;
                    acc.1 += 1;
                }
                acc
            })
            .collect();
        chunks.iter().fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
    }

    /// The mean pressure p̄ (for the pressure time-step limit), summed in fixed chunks.
    fn mean_pressure(&self) -> f32 {
        let n = self.p.len();
        if n == 0 {
            return 0.0;
        }
        let sum: f64 = self
            .p
            .par_chunks(ERROR_CHUNK)
            .map(|c| c.iter().map(|&p| p as f64).sum::<f64>())
            .collect::<Vec<f64>>()
            .iter()
            .sum();
        (sum / n as f64) as f32
    }

    /// Each particle's Gershgorin bound D_i of the viscosity operator (standard SPH
    /// Laplacian, no-slip against the static walls); zero work when ν = 0.
    fn viscosity_rate(&mut self) {
        self.visc_rate.clear();
        if self.params.viscosity == 0.0 {
            return;
        }
        let rho0 = self.params.rest_density;
        let eps = 0.01 * self.kernel.h * self.kernel.h;
        let (x, m_rho, ff, fb) = (&self.x, &self.m_over_rho, &self.ff, &self.fb);
        let xb = &self.active.positions;
        let psi = self.psi;
        self.visc_rate
            .par_extend((0..x.len()).into_par_iter().map(|i| {
                let mut rate = 0.0f32;
                for pair in ff.of(i) {
                    let r2 = (x[i] - x[pair.k as usize]).length_squared();
                    rate += m_rho[pair.k as usize] / (r2 + eps) * pair.grad.length() * r2.sqrt();
                }
                for pair in fb.of(i) {
                    let r2 = (x[i] - xb[pair.k as usize]).length_squared();
                    rate += psi / rho0 / (r2 + eps) * pair.grad.length() * r2.sqrt();
                }
                LAPLACIAN_FACTOR * rate
            }));
    }

    /// The largest Δt for which one explicit viscosity step is stable: 1 / (ν max_i D_i)
    /// (the operator's eigenvalues lie in [−2 max D_i, 0] by Gershgorin's theorem).
    fn viscous_step_limit(&self) -> f32 {
        let dmax = self
            .visc_rate
            .par_iter()
            .copied()
            .reduce(|| 0.0f32, f32::max);
        if self.params.viscosity > 0.0 && dmax > 0.0 {
            1.0 / (self.params.viscosity * dmax)
        } else {
            f32::INFINITY
        }
    }

    /// v* = the viscosity ν Σ_j 10 (m/ρ_j) (v_ij·x_ij)/(|x_ij|² + 0.01h²) ∇W_ij (plus the
    /// no-slip wall term) applied to v explicitly in as many equal substeps as its stability
    /// limit needs, so the viscosity never limits Δt, then + Δt g and the wall contact.
    fn predict_velocity(&mut self, dt: f32) {
        let g = self.params.gravity();
        let nu = self.params.viscosity;
        self.v_star.clear();
        if nu == 0.0 {
            // No viscosity: gravity and the wall contact in one pass.
            let (lo, hi, inv_dt) = self.contact_planes(dt);
            self.v_star.par_extend(
                self.v
                    .par_iter()
                    .zip(&self.x)
                    .map(|(&v, &x)| contact_velocity(v + dt * g, x, lo, hi, inv_dt)),
            );
            return;
        }
        // The viscosity acts on the velocity the step starts from, and gravity is added after
        // it (in `wall_contact`). Smoothing v + Δt g instead made the no-slip walls brake the
        // Δt g of fluid at rest, so the walls carried part of its weight: a 4 × 4 column of
        // still water sat 4–5 % under ρ0 g (H − y).
        self.v_star.extend_from_slice(&self.v);
        let substeps = (dt / self.viscous_step_limit()).ceil().max(1.0) as u32;
        let h = dt / substeps as f32;
        let rho0 = self.params.rest_density;
        let eps = 0.01 * self.kernel.h * self.kernel.h;
        let psi = self.psi;
        for _ in 0..substeps {
            let (x, m_rho, ff, fb, vs) =
                (&self.x, &self.m_over_rho, &self.ff, &self.fb, &self.v_star);
            let xb = &self.active.positions;
            self.scratch_v3.clear();
            self.scratch_v3
                .par_extend((0..x.len()).into_par_iter().map(|i| {
                    let mut acc = Vec3::ZERO;
                    for pair in ff.of(i) {
                        let j = pair.k as usize;
                        let xij = x[i] - x[j];
                        acc += m_rho[j] / (xij.length_squared() + eps)
                            * (vs[i] - vs[j]).dot(xij)
                            * pair.grad;
                    }
                    for pair in fb.of(i) {
                        let xib = x[i] - xb[pair.k as usize];
                        acc +=
                            psi / rho0 / (xib.length_squared() + eps) * vs[i].dot(xib) * pair.grad;
                    }
                    vs[i] + h * LAPLACIAN_FACTOR * nu * acc
                }));
            std::mem::swap(&mut self.v_star, &mut self.scratch_v3);
        }
        self.wall_contact(dt);
    }

    /// Gravity, then no penetration before the solve: a v* that would carry a particle past a
    /// wall plane of the domain within the step keeps only the normal speed that brings it onto
    /// the plane, so the solve sees (and keeps the density of) the stopped particle. The same rule as
    /// `stop_at_walls` after the solve, in the same arithmetic as `integrate.wgsl`.
    fn wall_contact(&mut self, dt: f32) {
        let (lo, hi, inv_dt) = self.contact_planes(dt);
        let g = self.params.gravity();
        self.v_star
            .par_iter_mut()
            .zip(self.x.par_iter())
            .for_each(|(v, &x)| *v = contact_velocity(*v + dt * g, x, lo, hi, inv_dt));
    }

    /// The domain's wall planes (lower and upper corner) and 1/Δt.
    fn contact_planes(&self, dt: f32) -> (Vec3, Vec3, f32) {
        let lo = Vec3::from_slice(&self.params.domain_min[..3]);
        let hi = Vec3::from_slice(&self.params.domain_max[..3]);
        (lo, hi, 1.0 / dt)
    }

    /// Δt from CFL (λ d / max|v + Δt g|, with the previous Δt), the clamps, and the caller's
    /// bound.
    fn choose_dt(&self, dt_limit: f64) -> (f32, bool) {
        let (dt_prev, g) = (self.dt_prev, self.params.gravity());
        let vmax = self
            .v
            .par_iter()
            .map(|&v| (v + dt_prev * g).length())
            .reduce(|| 0.0f32, f32::max);
        let pressure_mean = self.mean_pressure();
        crate::solver::choose_dt(
            &self.time_settings,
            &self.params,
            vmax,
            pressure_mean,
            dt_limit,
        )
    }

    /// v*, the source term s_i = density_term(ρ0, ρ_i) − Δt Σ_j m (v*_i − v*_j)·∇W_ij
    /// − Δt Σ_b Ψ_b v*_i·∇W_ib, G_i + B_i and the diagonal a_ii for a step of `dt`.
    fn predict(&mut self, dt: f32) {
        let n = self.x.len();
        self.predict_velocity(dt);
        let m = self.params.particle_mass;
        let rho0 = self.params.rest_density;
        let psi = self.psi;
        let (ff, fb, vs, rho) = (&self.ff, &self.fb, &self.v_star, &self.rho);
        self.s.resize(n, 0.0);
        self.grad_sum.resize(n, Vec3::ZERO);
        self.s
            .par_iter_mut()
            .zip(self.grad_sum.par_iter_mut())
            .enumerate()
            .for_each(|(i, (s, g))| {
                let mut grad = Vec3::ZERO;
                let mut flux = 0.0f32;
                for pair in ff.of(i) {
                    grad += m * pair.grad;
                    flux += m * (vs[i] - vs[pair.k as usize]).dot(pair.grad);
                }
                for pair in fb.of(i) {
                    grad += psi * pair.grad;
                    flux += psi * vs[i].dot(pair.grad);
                }
                *s = density_term(rho0, rho[i]) - dt * flux;
                *g = grad;
            });
        self.compute_diagonal(dt);
    }

    /// a_ii: the exact coefficient of p_i in (Ap)_i, including how p_i reaches the wall samples
    /// it is extrapolated to (a wall sample's p_b depends on p_i with weight W_bi / Σ_f W_bf).
    /// With a^p_i = −Σ_j m (p_i/ρ_i² + p_j/ρ_j²)∇W_ij − Σ_b Ψ_b (p_i/ρ_i² + p_b/ρ0²)∇W_ib and
    /// (Ap)_i = Δt² [a^p_i·(G_i + B_i) − Σ_j m a^p_j·∇W_ij]:
    ///   ∂a_i/∂p_i = −(G_i + B_i)/ρ_i² − Σ_{b∈N(i)} Ψ_b w_bi ∇W_ib / ρ0²,
    ///   ∂a_j/∂p_i = m ∇W_ij/ρ_i² − Σ_{b∈N(j)} Ψ_b w_bi ∇W_jb / ρ0²,
    ///   a_ii = Δt² [(G_i + B_i)·∂a_i/∂p_i − Σ_j m ∇W_ij·∂a_j/∂p_i],
    /// linearised with every wall sample unclamped.
    fn compute_diagonal(&mut self, dt: f32) {
        let n = self.x.len();
        let m = self.params.particle_mass;
        let inv_rho0_2 = 1.0 / (self.params.rest_density * self.params.rest_density);
        let psi = self.psi;
        let (ff, fb, rho, gs) = (&self.ff, &self.fb, &self.rho, &self.grad_sum);
        let (wb, wall_fluid) = (&self.active.weight, &self.active.fluid);
        let dt2 = dt * dt;
        self.diagonal_generation = self.diagonal_generation.wrapping_add(1);
        let generation = (self.diagonal_generation as u64) << 32;
        self.aii.clear();
        self.aii.par_extend((0..n).into_par_iter().map(|i| {
            let inv_rho2 = 1.0 / (rho[i] * rho[i]);
            let fi = fb.of(i);
            let mut da_i = -gs[i] * inv_rho2;
            for pair in fi {
                da_i -= psi * inv_rho0_2 * wall_share(pair.w, wb[pair.k as usize]) * pair.grad;
            }
            let mut sum = gs[i].dot(da_i);
            for pair in ff.of(i) {
                sum -= m * pair.grad.dot(m * inv_rho2 * pair.grad);
            }
            if fi.is_empty() {
                return dt2 * sum;
            }
            // The wall samples near both i and a fluid neighbour j: for each of i's samples b,
            // its fluid neighbours (the wall → fluid lists) that are also i's, found by
            // marking i's neighbours with their ∇W_ij in this thread's scratch arrays.
            // Σ_j m ∇W_ij·Σ_{b∈N(i)∩N(j)} Ψ w_bi ∇W_jb / ρ0², with w_bi = W_bi / Σ_f W_bf.
            let key = generation | i as u64;
            let wall = DIAGONAL_SCRATCH.with(|scratch| {
                let mut scratch = scratch.borrow_mut();
                let (stamp, grad) = &mut *scratch;
                if stamp.len() < n {
                    stamp.resize(n, u64::MAX);
                    grad.resize(n, Vec3::ZERO);
                }
                for pair in ff.of(i) {
                    stamp[pair.k as usize] = key;
                    grad[pair.k as usize] = pair.grad;
                }
                let mut acc = 0.0f32;
                for b in fi {
                    let c = psi * inv_rho0_2 * wall_share(b.w, wb[b.k as usize]);
                    let mut part = 0.0f32;
                    // The transposed pairs hold ∇W_bj = −∇W_jb.
                    for t in wall_fluid.of(b.k as usize) {
                        let j = t.k as usize;
                        if stamp[j] == key {
                            part -= grad[j].dot(t.grad);
                        }
                    }
                    acc += c * part;
                }
                acc
            });
            dt2 * (sum + m * wall)
        }));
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
        self.predict(dt);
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
        self.predict(dt);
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
        self.predict(dt);
    }

    /// For benchmarks: one relaxed Jacobi iteration on the system of the last `bench_predict`
    /// (wall pressures, a^p, (Ap) and the update with its density error).
    pub fn bench_jacobi_iteration(&mut self, dt: f32) -> f64 {
        let tiny = ISOLATED_DIAGONAL * self.diagonal_scale * dt * dt;
        let signed = self.params.error_measure == ErrorMeasure::Signed as u32;
        self.update_p_over_rho2();
        self.jacobi_iteration(dt, tiny, signed).0
    }

    /// One relaxed Jacobi iteration: wall pressures and a^p from p (and `p_over_rho2`, which
    /// must be current), then in one pass per particle (Ap)_i,
    /// p_i ← max(p_i + ω (s_i − (Ap)_i)/a_ii, 0) (0 where |a_ii| ≤ `tiny`), its density error
    /// and its new p_i/ρ_i². Returns the stopping quantity and the largest error (see
    /// `density_error`; the same chunks, so the same sums).
    fn jacobi_iteration(&mut self, dt: f32, tiny: f32, signed: bool) -> (f64, f64) {
        self.active.update_pressure(&self.p);
        self.pressure_accel();
        let n = self.x.len();
        let m = self.params.particle_mass;
        let (omega, rho0) = (self.params.omega, self.params.rest_density);
        let (s, aii, ff, gs, ap, rho) = (
            &self.s,
            &self.aii,
            &self.ff,
            &self.grad_sum,
            &self.a_p,
            &self.rho,
        );
        self.err.resize(n, 0.0);
        self.partial.resize(n.div_ceil(ERROR_CHUNK), (0.0, 0.0));
        self.p
            .par_chunks_mut(ERROR_CHUNK)
            .zip(self.err.par_chunks_mut(ERROR_CHUNK))
            .zip(self.p_over_rho2.par_chunks_mut(ERROR_CHUNK))
            .zip(self.partial.par_iter_mut())
            .enumerate()
            .for_each(|(c, (((p, err), q), partial))| {
                for k in 0..p.len() {
                    let i = c * ERROR_CHUNK + k;
                    let residual = s[i] - operator_row(i, dt, m, ff, gs, ap);
                    let before = p[k];
                    p[k] = if aii[i].abs() > tiny {
                        (p[k] + omega * residual / aii[i]).max(0.0)
                    } else {
                        0.0
                    };
                    err[k] = if !signed {
                        -residual / rho0
                    } else if p[k] != 0.0 {
                        (aii[i] * (p[k] - before) - residual) / rho0
                    } else {
                        0.0
                    };
                    q[k] = p[k] / (rho[i] * rho[i]);
                }
                *partial = chunk_error(err, signed);
            });
        combine_errors(&self.partial, n)
    }

    /// p_i/ρ_i² for every particle from the current p.
    fn update_p_over_rho2(&mut self) {
        self.scale_pressure(1.0);
    }

    /// p_i ← `scale` p_i (the warm start; exact for 1) and p_i/ρ_i², in one pass.
    fn scale_pressure(&mut self, scale: f32) {
        let rho = &self.rho;
        self.p_over_rho2.resize(self.p.len(), 0.0);
        self.p
            .par_iter_mut()
            .zip(self.p_over_rho2.par_iter_mut())
            .enumerate()
            .for_each(|(i, (p, q))| {
                *p *= scale;
                *q = *p / (rho[i] * rho[i]);
            });
    }

    /// a^p_i from the current p/ρ² (`p_over_rho2`, kept current by whoever changes p) and p_b.
    fn pressure_accel(&mut self) {
        let m = self.params.particle_mass;
        let inv_rho0_2 = 1.0 / (self.params.rest_density * self.params.rest_density);
        let psi = self.psi;
        let (ff, fb, q, pb) = (&self.ff, &self.fb, &self.p_over_rho2, &self.active.pressure);
        self.a_p.par_iter_mut().enumerate().for_each(|(i, a)| {
            let pi = q[i];
            let mut acc = Vec3::ZERO;
            for pair in ff.of(i) {
                acc -= m * (pi + q[pair.k as usize]) * pair.grad;
            }
            for pair in fb.of(i) {
                acc -= psi * (pi + pb[pair.k as usize] * inv_rho0_2) * pair.grad;
            }
            *a = acc;
        });
    }

    /// (Ap)_i into `out` for the current a^p.
    fn apply_operator(&self, dt: f32, out: &mut Vec<f32>) {
        let m = self.params.particle_mass;
        let (ff, gs, ap) = (&self.ff, &self.grad_sum, &self.a_p);
        out.clear();
        out.par_extend(
            (0..self.x.len())
                .into_par_iter()
                .map(|i| operator_row(i, dt, m, ff, gs, ap)),
        );
    }

    /// WCSPH: p_i = max(0, EOS(ρ_i)), wall pressures extrapolated from it, and a^p. Returns the
    /// solve's tuple with no iterations and the current compression as its error.
    fn state_equation_pressure(&mut self) -> (u32, f64, f64, bool) {
        let params = self.params;
        let rho = &self.rho;
        self.p
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, p)| *p = params.eos(rho[i]));
        self.active.update_pressure(&self.p);
        self.update_p_over_rho2();
        self.pressure_accel();
        let (mean, max) = self.compression();
        (0, mean, max, false)
    }

    /// Mean and max of max(ρ_i/ρ0 − 1, 0) over the fluid: the actual compression of the
    /// current state (deterministic chunked sums, as `density_error`).
    fn compression(&mut self) -> (f64, f64) {
        let rho0 = self.params.rest_density;
        self.err.clear();
        self.err
            .par_extend(self.rho.par_iter().map(|&r| r / rho0 - 1.0));
        density_error(&self.err, self.x.len(), false, &mut self.partial)
    }

    /// The relaxed Jacobi solve. Returns (iterations, mean compression, max compression).
    fn solve_pressure(&mut self, dt: f32) -> (u32, f64, f64, bool) {
        self.scale_pressure(self.params.warm_start);
        let tiny = ISOLATED_DIAGONAL * self.diagonal_scale * dt * dt;
        let (eta, cap) = solve_bounds(&self.params, self.steps);
        let eta = eta as f64;
        let mut iterations = 0;
        let mut mean = 0.0;
        let mut max = 0.0;
        let mut converged = false;
        let signed = self.params.error_measure == ErrorMeasure::Signed as u32;
        while iterations < cap {
            (mean, max) = self.jacobi_iteration(dt, tiny, signed);
            iterations += 1;
            if iterations >= self.params.min_iterations && mean <= eta {
                converged = true;
                break;
            }
        }
        self.active.update_pressure(&self.p);
        self.pressure_accel();
        (iterations, mean, max, !converged)
    }

    /// Symplectic Euler into x_new / v_new, stopped at the wall planes; returns the largest
    /// displacement.
    fn integrate(&mut self, dt: f32) -> f32 {
        let n = self.x.len();
        self.v_new.resize(n, Vec3::ZERO);
        self.x_new.resize(n, Vec3::ZERO);
        let (lo, hi, inv_dt) = self.contact_planes(dt);
        let (x, vs, ap) = (&self.x, &self.v_star, &self.a_p);
        let (count, depth, vmax) = self
            .x_new
            .par_iter_mut()
            .zip(self.v_new.par_iter_mut())
            .enumerate()
            .map(|(i, (xn, vn))| {
                *vn = vs[i] + dt * ap[i];
                *xn = x[i] + dt * *vn;
                let depth = stop_at_walls(lo, hi, inv_dt, x[i], xn, vn);
                ((depth > 0.0) as u32, depth, vn.length())
            })
            .reduce(
                || (0, 0.0f32, 0.0f32),
                |a, b| (a.0 + b.0, a.1.max(b.1), a.2.max(b.2)),
            );
        self.contacts = (count, depth);
        vmax * dt
    }

    /// The first non-finite value after integration, as (particle id, quantity).
    fn find_non_finite(&self) -> Option<(u32, &'static str)> {
        (0..self.x.len()).find_map(|i| {
            if !self.x_new[i].is_finite() {
                Some((self.id[i], "position"))
            } else if !self.v_new[i].is_finite() {
                Some((self.id[i], "velocity"))
            } else if !self.p[i].is_finite() {
                Some((self.id[i], "pressure"))
            } else if !self.rho[i].is_finite() {
                Some((self.id[i], "density"))
            } else {
                None
            }
        })
    }

    /// Puts particles that left the domain back ½ spacing inside it, removing the velocity
    /// component that carried them out. Returns how many.
    fn confine(&mut self) -> u32 {
        let lo = Vec3::from_slice(&self.params.domain_min[..3]);
        let hi = Vec3::from_slice(&self.params.domain_max[..3]);
        let inset = self.params.particle_radius;
        self.x_new
            .par_iter_mut()
            .zip(self.v_new.par_iter_mut())
            .map(|(x, v)| {
                let mut out = false;
                for a in 0..3 {
                    if x[a] < lo[a] {
                        x[a] = lo[a] + inset;
                        v[a] = v[a].max(0.0);
                        out = true;
                    } else if x[a] > hi[a] {
                        x[a] = hi[a] - inset;
                        v[a] = v[a].min(0.0);
                        out = true;
                    }
                }
                out as u32
            })
            .sum()
    }
}

/// The first solve tightens η by this factor and may take this many times the iteration cap.
pub const FIRST_SOLVE_TIGHTENING: f32 = 0.03;
pub const FIRST_SOLVE_CAP_FACTOR: u32 = 10;

/// (η, iteration cap) of the solve of step `steps` (0 for the first), on both paths. The first
/// solve starts from the hydrostatic guess or from zero, with no earlier pressure to warm-start
/// from, and every later step inherits the field it leaves through the full warm start: so it
/// converges about 30 times tighter, up to 10 times the cap. Without this the default dam
/// break, whose column starts from p = 0, left its first solve with the smooth part of the
/// pressure unconverged; the warm start carried the error on, the mechanical energy rose by
/// 4.6 % of what the flow could release within the first 0.05 s, and the surge front ran 2–3 %
/// ahead. Measured on the default dam break: 100 times tighter hit the 1,000-iteration cap
/// (a second of the run) for the same front within 0.2 %; 30 times took about 800.
pub fn solve_bounds(params: &Params, steps: u64) -> (f32, u32) {
    if steps == 0 {
        (
            params.max_density_error * FIRST_SOLVE_TIGHTENING,
            params.max_iterations.saturating_mul(FIRST_SOLVE_CAP_FACTOR),
        )
    } else {
        (params.max_density_error, params.max_iterations)
    }
}

/// w_bi = W_bi / Σ_f W_bf: the share of fluid particle i in wall sample b's extrapolated
/// pressure. A sample whose only fluid neighbours sit at the edge of the support has a zero sum
/// (W rounds to 0 at q = 1 while r² < h²): it takes no pressure, so no share (as
/// `ActiveBoundary::update_pressure` and the GPU's a_ii treat it), not 0/0. (The 0/0 made a_ii
/// NaN for a particle on its lattice site in a vertical edge of a resting column; the solve then
/// gave it no pressure, its neighbours squeezed it, and the column was thrown up.)
#[inline]
fn wall_share(w: f32, weight: f32) -> f32 {
    if weight > 0.0 {
        w / weight
    } else {
        0.0
    }
}

/// (Ap)_i = Δt² [a^p_i·(G_i + B_i) − Σ_j m a^p_j·∇W_ij]: one row of the operator, shared by
/// the Jacobi iteration and `apply_operator` (which the a_ii test probes).
#[inline]
fn operator_row(
    i: usize,
    dt: f32,
    m: f32,
    ff: &Csr<FluidPair>,
    grad_sum: &[Vec3],
    a_p: &[Vec3],
) -> f32 {
    let mut sum = a_p[i].dot(grad_sum[i]);
    for pair in ff.of(i) {
        sum -= m * a_p[pair.k as usize].dot(pair.grad);
    }
    dt * dt * sum
}

/// The v* contact with the wall planes `lo`, `hi`: each component keeps at most the speed that
/// reaches its plane within the step.
#[inline]
fn contact_velocity(v: Vec3, x: Vec3, lo: Vec3, hi: Vec3, inv_dt: f32) -> Vec3 {
    v.max((lo - x) * inv_dt).min((hi - x) * inv_dt)
}

/// No penetration, after the solve: a particle whose step would end beyond a wall plane of the
/// domain stops on the plane, with the normal velocity that took it there (an inelastic
/// contact). The density-based walls alone let particles at the surface of thinned fluid,
/// where no pressure builds, be pushed past the plane by the fluid behind them (traced: p_i = 0,
/// ρ_i < ρ0, neighbours at several kPa). Returns how deep past a plane the step would have gone
/// (m; 0 when it stays inside).
fn stop_at_walls(lo: Vec3, hi: Vec3, inv_dt: f32, x: Vec3, xn: &mut Vec3, v: &mut Vec3) -> f32 {
    let mut depth = 0.0f32;
    for a in 0..3 {
        if xn[a] < lo[a] {
            depth = depth.max(lo[a] - xn[a]);
            xn[a] = lo[a];
            v[a] = (lo[a] - x[a]) * inv_dt;
        } else if xn[a] > hi[a] {
            depth = depth.max(xn[a] - hi[a]);
            xn[a] = hi[a];
            v[a] = (hi[a] - x[a]) * inv_dt;
        }
    }
    depth
}

/// The density part of the source, ρ0 − ρ_i, with the deficiency of free-surface particles left
/// out (ρ_i taken as at least ρ0): a splash approaching a wall or other fluid must still not
/// compress it. With the full ρ0 − ρ_i, a particle at 0.6 ρ0 could close in by 40 % before any
/// pressure appeared; the double dam break then put 2,105 particles through the walls in 3 s,
/// with the clamp 130. (Correcting only small deficiencies, below 1 % as bulk expansion, let
/// the surface of still water creep together instead: its mean density rose 1.7 % in 4,000
/// steps.)
pub fn density_term(rho0: f32, rho: f32) -> f32 {
    (rho0 - rho).min(0.0)
}

thread_local! {
    /// Per thread: the mark (generation << 32 | i) and ∇W_ij of particle i's fluid neighbours
    /// while a_ii of i is computed.
    static DIAGONAL_SCRATCH: std::cell::RefCell<(Vec<u64>, Vec<Vec3>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// Wall seconds per stage of the step.
#[derive(Clone, Copy, Debug, Default)]
struct StageTimers {
    sort: f64,
    neighbours: f64,
    density: f64,
    boundary: f64,
    viscosity: f64,
    predict: f64,
    solve: f64,
    integrate: f64,
}

/// Particles per chunk of the error sums (fixed, so the sums do not depend on how rayon split
/// the work).
const ERROR_CHUNK: usize = 512;

/// One chunk's (Σ term, max e) of `density_error`.
fn chunk_error(c: &[f32], signed: bool) -> (f64, f32) {
    c.iter().fold((0.0f64, 0.0f32), |(s, m), &e| {
        let term = if signed { e } else { e.max(0.0) };
        (s + term as f64, m.max(e))
    })
}

/// (Σ over chunks / n, max over chunks).
fn combine_errors(partial: &[(f64, f32)], n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 0.0);
    }
    let sum: f64 = partial.iter().map(|p| p.0).sum();
    let max = partial.iter().map(|p| p.1).fold(0.0f32, f32::max);
    (sum / n as f64, max as f64)
}

/// The stopping quantity and the largest single-particle error, summed in fixed chunks so the
/// result does not depend on how rayon split the work. `compression`: (1/N) Σ max(e_i, 0).
/// `signed`: (1/N) Σ e_i over the entries given (zero for particles without pressure).
fn density_error(err: &[f32], n: usize, signed: bool, partial: &mut Vec<(f64, f32)>) -> (f64, f64) {
    err.par_chunks(ERROR_CHUNK)
        .map(|c| chunk_error(c, signed))
        .collect_into_vec(partial);
    combine_errors(partial, n)
}

impl Solver for CpuIisph {
    fn step(&mut self, dt_limit: f64) -> Result<StepStats> {
        crate::solver::check_dt_limit(dt_limit)?;
        let t0 = std::time::Instant::now();
        self.viscosity_rate();
        self.timers.viscosity += t0.elapsed().as_secs_f64();
        let (mut dt, clamped) = self.choose_dt(dt_limit);
        let dt_min = self.time_settings.dt_min as f32;
        let mut retries = 0;
        let spacing = self.params.spacing();
        let mut p_start = std::mem::take(&mut self.p_start);
        p_start.clone_from(&self.p);
        let wcsph = self.params.is_wcsph();
        let (iterations, mean, max, capped) = loop {
            let t0 = std::time::Instant::now();
            let solve = if wcsph {
                self.predict_velocity(dt);
                let t1 = std::time::Instant::now();
                self.timers.predict += (t1 - t0).as_secs_f64();
                let r = self.state_equation_pressure();
                self.timers.solve += t1.elapsed().as_secs_f64();
                r
            } else {
                self.predict(dt);
                let t1 = std::time::Instant::now();
                self.timers.predict += (t1 - t0).as_secs_f64();
                let r = self.solve_pressure(dt);
                self.timers.solve += t1.elapsed().as_secs_f64();
                r
            };
            let t2 = std::time::Instant::now();
            let moved = self.integrate(dt);
            self.timers.integrate += t2.elapsed().as_secs_f64();
            let ok = moved.is_finite() && moved <= spacing;
            if ok || dt <= dt_min || retries >= MAX_RETRIES {
                break solve;
            }
            // A particle would jump more than one spacing: redo the step with half the Δt.
            retries += 1;
            dt = (dt * 0.5).max(dt_min);
            self.p.copy_from_slice(&p_start);
        };
        self.p_start = p_start;
        if let Some((id, quantity)) = self.find_non_finite() {
            return Err(Error::Numerical {
                step: self.steps + 1,
                time: self.time,
                message: format!(
                    "particle {id} got a non-finite {quantity} (Δt = {dt:.3e} s); the last good state is kept"
                ),
            });
        }
        let escaped = self.confine();
        std::mem::swap(&mut self.x, &mut self.x_new);
        std::mem::swap(&mut self.v, &mut self.v_new);
        self.gradient_scale = self.next_gradient_scale;
        // Keep the state prepared (sorted, neighbour lists, density at the new positions) so a
        // snapshot's densities belong to its positions and the next step starts from them.
        self.prepare();
        let max_speed = self
            .v
            .par_iter()
            .map(|v| v.length())
            .reduce(|| 0.0f32, f32::max);
        let (compression_mean, compression_max) = self.compression();
        self.time = crate::solver::advance_time(self.time, dt, dt_limit);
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
        })
    }

    fn snapshot(&self) -> Result<Snapshot> {
        let n = self.x.len();
        let mut s = Snapshot {
            positions: vec![Vec3::ZERO; n],
            velocities: vec![Vec3::ZERO; n],
            densities: vec![0.0; n],
            pressures: vec![0.0; n],
        };
        for k in 0..n {
            let i = self.id[k] as usize;
            s.positions[i] = self.x[k];
            s.velocities[i] = self.v[k];
            s.densities[i] = self.rho[k];
            s.pressures[i] = self.p[k];
        }
        Ok(s)
    }

    fn state(&self) -> Result<SolverState> {
        let s = self.snapshot()?;
        Ok(SolverState {
            time: self.time,
            steps: self.steps,
            dt_prev: self.dt_prev,
            positions: s.positions,
            velocities: s.velocities,
            pressures: s.pressures,
            gradient_scale: self.gradient_scale,
        })
    }

    fn restore(&mut self, state: &SolverState) -> Result<()> {
        let n = self.x.len();
        if state.positions.len() != n {
            return Err(Error::Unsupported(format!(
                "the saved state has {} particles, the scene {n}",
                state.positions.len()
            )));
        }
        self.x.clone_from(&state.positions);
        self.v.clone_from(&state.velocities);
        self.p.clone_from(&state.pressures);
        self.id = (0..n as u32).collect();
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
    fn backend(&self) -> &'static str {
        "cpu"
    }
}

#[cfg(test)]
mod tests {
    use super::density_error;

    #[test]
    fn error_measures_on_a_hand_made_field() {
        // Two compressed, one expanded, one without pressure (its entry is 0 for `signed`).
        let err = [0.004f32, 0.002, -0.003, 0.0];
        let mut partial = Vec::new();
        let (mean, max) = density_error(&err, 4, false, &mut partial);
        assert!((mean - 0.0015).abs() < 1e-9 && (max - 0.004).abs() < 1e-9);
        let (mean, _) = density_error(&err, 4, true, &mut partial);
        assert!(
            (mean - 0.00075).abs() < 1e-9,
            "signed errors cancel: {mean}"
        );
    }
}
