//! Boundary pressure by extrapolation from the fluid (after Adami et al. 2012, used here inside
//! the IISPH solve as in Band et al. 2018's pressure boundaries): each wall sample b near the
//! fluid gets its own pressure
//!   p_b = max(0, [Σ_f p_f W_bf + Σ_f ρ_f g·(x_b − x_f) W_bf] / Σ_f W_bf),
//! recomputed from the current fluid pressures before every (Ap) and for the final force. The
//! hydrostatic term lets a wall hold a column at rest with the right bottom pressure; the
//! extrapolation keeps the operator close to the fluid's own, so Jacobi stays stable.
//!
//! Only samples with a fluid neighbour ("active" samples) are handled; their set is rebuilt
//! each step from the fluid→boundary lists.

use glam::Vec3;
use rayon::prelude::*;

use super::neighbours::Csr;

/// Per-step data of the active boundary samples.
#[derive(Clone, Debug, Default)]
pub struct ActiveBoundary {
    /// Active slot → boundary sample index (ascending).
    pub sample: Vec<u32>,
    /// Boundary sample index → active slot, or `u32::MAX`.
    slot_of: Vec<u32>,
    /// Positions of the active samples.
    pub positions: Vec<Vec3>,
    /// Fluid neighbours of each active sample.
    pub fluid: Csr,
    /// Fill cursors of the transpose.
    cursor: Vec<u32>,
    /// Σ_f W_bf.
    pub weight: Vec<f32>,
    /// Σ_f ρ_f g·(x_b − x_f) W_bf: the hydrostatic part, constant within a step.
    pub hydrostatic: Vec<f32>,
    /// Current p_b.
    pub pressure: Vec<f32>,
}

impl ActiveBoundary {
    /// Finds the samples the fluid sees, rewrites `fluid_to_boundary` to refer to active slots,
    /// and builds the boundary→fluid lists (by transposing them) and the constant sums.
    pub fn rebuild(
        &mut self,
        boundary_positions: &[Vec3],
        fluid_to_boundary: &mut Csr,
        fluid_positions: &[Vec3],
        fluid_density: &[f32],
        gravity: Vec3,
    ) {
        let nb = boundary_positions.len();
        self.slot_of.clear();
        self.slot_of.resize(nb, u32::MAX);
        for pair in &fluid_to_boundary.pairs {
            self.slot_of[pair.k as usize] = 0;
        }
        self.sample.clear();
        for b in 0..nb {
            if self.slot_of[b] != u32::MAX {
                self.slot_of[b] = self.sample.len() as u32;
                self.sample.push(b as u32);
            }
        }
        let slot_of = &self.slot_of;
        fluid_to_boundary
            .pairs
            .par_iter_mut()
            .for_each(|p| p.k = slot_of[p.k as usize]);
        self.positions.clear();
        self.positions
            .extend(self.sample.iter().map(|&b| boundary_positions[b as usize]));
        // The boundary → fluid lists are the transpose of the fluid → boundary ones: the same
        // pairs (W depends on the distance only), each sample's fluid neighbours in ascending
        // sorted slot, which is the order a search over the fluid grid finds them in.
        let slots = self.sample.len();
        let t = &mut self.fluid;
        t.start.clear();
        t.start.resize(slots + 1, 0);
        for pair in &fluid_to_boundary.pairs {
            t.start[pair.k as usize + 1] += 1;
        }
        for s in 0..slots {
            t.start[s + 1] += t.start[s];
        }
        t.pairs.clear();
        t.pairs
            .resize(fluid_to_boundary.pairs.len(), Default::default());
        self.cursor.clear();
        self.cursor.extend_from_slice(&t.start[..slots]);
        for f in 0..fluid_to_boundary.len() {
            for pair in fluid_to_boundary.of(f) {
                let c = &mut self.cursor[pair.k as usize];
                t.pairs[*c as usize] = super::neighbours::Pair {
                    k: f as u32,
                    w: pair.w,
                    grad: -pair.grad,
                };
                *c += 1;
            }
        }
        let n = self.sample.len();
        let fluid = &self.fluid;
        let positions = &self.positions;
        self.weight.resize(n, 0.0);
        self.hydrostatic.resize(n, 0.0);
        self.weight
            .par_iter_mut()
            .zip(self.hydrostatic.par_iter_mut())
            .enumerate()
            .for_each(|(s, (w, hydro))| {
                let xb = positions[s];
                *w = 0.0;
                *hydro = 0.0;
                for pair in fluid.of(s) {
                    let f = pair.k as usize;
                    *w += pair.w;
                    *hydro += fluid_density[f] * gravity.dot(xb - fluid_positions[f]) * pair.w;
                }
            });
        self.pressure.clear();
        self.pressure.resize(n, 0.0);
    }

    /// p_b from the current fluid pressures.
    pub fn update_pressure(&mut self, fluid_pressure: &[f32]) {
        let fluid = &self.fluid;
        let weight = &self.weight;
        let hydro = &self.hydrostatic;
        self.pressure
            .par_iter_mut()
            .enumerate()
            .for_each(|(s, pb)| {
                let mut sum = hydro[s];
                for pair in fluid.of(s) {
                    sum += fluid_pressure[pair.k as usize] * pair.w;
                }
                *pb = if weight[s] > 0.0 {
                    (sum / weight[s]).max(0.0)
                } else {
                    0.0
                };
            });
    }
}
