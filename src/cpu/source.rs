//! The source and diagonal stage: s_i and a_ii of the PPE for a step's v*. The GPU twin is
//! `gpu/source.rs` with `shaders/source.wgsl`.

use std::sync::atomic::{AtomicU32, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use super::iisph::CpuIisph;
use crate::step_rules::DensityRates;

impl CpuIisph {
    /// The source term s_i = density_term(…) − Δt Σ_j m (v*_i − v*_j)·∇W_ij
    /// − Δt Σ_b Ψ_b (v*_i − v_b)·∇W_ib (v_b: a moving obstacle's sample), G_i + B_i and the diagonal a_ii for a step of `dt`.
    pub(super) fn source_and_diagonal(&mut self, dt: f32) {
        let n = self.x.len();
        let m = self.params.particle_mass;
        let rho0 = self.params.rest_density;
        let psi = self.psi;
        let rates = self.rules.density_rates(dt, self.cfl_dt);
        let params = &self.params;
        let (fluid_nbrs, wall_nbrs, vs, rho) =
            (&self.fluid_nbrs, &self.wall_nbrs, &self.v_star, &self.rho);
        let (active, moving) = (&self.active.sample, self.moving.as_ref());
        let wall_velocity =
            |slot: u32| moving.map_or(Vec3::ZERO, |m| m.velocities[active[slot as usize] as usize]);
        self.s.resize(n, 0.0);
        self.grad_sum.resize(n, Vec3::ZERO);
        self.s
            .par_iter_mut()
            .zip(self.grad_sum.par_iter_mut())
            .enumerate()
            .for_each(|(i, (s, g))| {
                let mut grad = Vec3::ZERO;
                let mut flux = 0.0f32;
                for pair in fluid_nbrs.of(i) {
                    grad += m * pair.grad;
                    flux += m * (vs[i] - vs[pair.k as usize]).dot(pair.grad);
                }
                for pair in wall_nbrs.of(i) {
                    grad += psi * pair.grad;
                    flux += psi * (vs[i] - wall_velocity(pair.k)).dot(pair.grad);
                }
                // Expansion is recompressed inside the fluid, away from walls: at a wall it let
                // thinned fluid onto the wall plane (`docs/method.md#volume-through-a-splash`).
                // On the BCC crystal next to walls too (`Params::expand_at_walls`).
                let expands = if wall_nbrs.of(i).is_empty() || params.expand_at_walls != 0 {
                    params.interior_factor(grad)
                } else {
                    0.0
                };
                *s = density_term(rho0, rho[i], rates, expands) - dt * flux;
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
    pub(super) fn compute_diagonal(&mut self, dt: f32) {
        let n = self.x.len();
        let m = self.params.particle_mass;
        let inv_rho0_2 = 1.0 / (self.params.rest_density * self.params.rest_density);
        let psi = self.psi;
        let (fluid_nbrs, wall_nbrs, rho, gs) =
            (&self.fluid_nbrs, &self.wall_nbrs, &self.rho, &self.grad_sum);
        let (wb, wall_fluid) = (&self.active.weight, &self.active.fluid);
        let dt2 = dt * dt;
        // A key no other call in this process uses, whichever solver makes it: the scratch is
        // per thread, shared by every solver that runs on the thread.
        let generation = (DIAGONAL_GENERATION.fetch_add(1, Ordering::Relaxed) as u64) << 32;
        self.aii.clear();
        self.aii.par_extend((0..n).into_par_iter().map(|i| {
            let inv_rho2 = 1.0 / (rho[i] * rho[i]);
            let fi = wall_nbrs.of(i);
            let mut da_i = -gs[i] * inv_rho2;
            for pair in fi {
                da_i -= psi * inv_rho0_2 * wall_share(pair.w, wb[pair.k as usize]) * pair.grad;
            }
            let mut sum = gs[i].dot(da_i);
            for pair in fluid_nbrs.of(i) {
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
                for pair in fluid_nbrs.of(i) {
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
}

/// w_bi = W_bi / Σ_f W_bf: the share of fluid particle i in wall sample b's extrapolated
/// pressure. A sample whose only fluid neighbours sit at the edge of the support has a zero sum
/// (W rounds to 0 at q = 1 while r² < h²): it takes no pressure, so no share (as
/// `ActiveBoundary::update_pressure` and the GPU's a_ii treat it), not 0/0. (The 0/0 made a_ii
/// NaN for a particle on its lattice site in a vertical edge of a resting column; the solve then
/// gave it no pressure, its neighbours squeezed it, and the column was thrown up.)
#[inline]
pub(super) fn wall_share(w: f32, weight: f32) -> f32 {
    if weight > 0.0 {
        w / weight
    } else {
        0.0
    }
}

/// The density part of the source (the twin of `density_term` in `source.wgsl`): a
/// compression ρ_i > ρ0 is removed at `rates.compression`; an expansion ρ_i < ρ0 at
/// `rates.expansion` times `expands`: the interior factor away from walls, 0 at the free
/// surface (where a cut kernel is no expansion, and a splash must still not be compressed
/// into a wall) and next to a wall. `docs/method.md#the-density-term`.
pub fn density_term(rho0: f32, rho: f32, rates: DensityRates, expands: f32) -> f32 {
    let error = rho0 - rho;
    rates.compression * error.min(0.0) + expands * rates.expansion * error.max(0.0)
}

/// The generation of the next a_ii computation, process-wide. (It was a per-solver count, so
/// two solvers at the same step, sharing a thread, could take each other's marks for their own:
/// results then depended on thread scheduling when several solvers ran at once, as the tests
/// do.)
static DIAGONAL_GENERATION: AtomicU32 = AtomicU32::new(0);

thread_local! {
    /// Per thread: the mark (generation << 32 | i) and ∇W_ij of particle i's fluid neighbours
    /// while a_ii of i is computed.
    static DIAGONAL_SCRATCH: std::cell::RefCell<(Vec<u64>, Vec<Vec3>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}
