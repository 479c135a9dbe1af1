//! Boundary pressure by extrapolation from the fluid (after Adami et al. 2012, used here inside
//! the IISPH solve as in Band et al. 2018's pressure boundaries): each wall sample b near the
//! fluid gets its own pressure
//!   p_b = max(0, [Σ_f p_f W_bf + Σ_f ρ_f g·(x_b − x_f) W_bf] / Σ_f W_bf),
//! recomputed from the current fluid pressures before every (Ap) and for the final force. The
//! hydrostatic term lets a wall hold a column at rest with the right bottom pressure; the
//! extrapolation keeps the operator close to the fluid's own, so Jacobi stays stable.
//!
//! Only samples with a fluid neighbour ("active" samples) are handled; their set is rebuilt
//! each step from the fluid→boundary lists. The GPU twin is `gpu/boundary.rs` with
//! `shaders/boundary.wgsl` (over every sample).

use glam::Vec3;
use rayon::prelude::*;

use super::neighbours::Csr;

/// Per-step data of the active boundary samples.
#[derive(Clone, Debug, Default)]
pub struct ActiveBoundary {
    /// Active slot → boundary sample index (ascending).
    pub sample: Vec<u32>,
    /// One bit per boundary sample: seen by the fluid this step.
    seen: Vec<u64>,
    /// Active slots before each word of `seen` (a sample's slot is this plus the set bits
    /// below it in its word).
    rank: Vec<u32>,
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
    /// Bytes its arrays hold (their capacity).
    pub fn heap_bytes(&self) -> u64 {
        let words = [&self.sample, &self.rank, &self.cursor]
            .iter()
            .map(|v| v.capacity() as u64)
            .sum::<u64>()
            + [&self.weight, &self.hydrostatic, &self.pressure]
                .iter()
                .map(|v| v.capacity() as u64)
                .sum::<u64>();
        4 * words
            + 8 * self.seen.capacity() as u64
            + 12 * self.positions.capacity() as u64
            + self.fluid.heap_bytes()
    }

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
        // The active set: a bitmap of the samples any fluid particle sees, ranked by word, so
        // slots follow the sample order and the remap below keeps every list ascending.
        let words = nb.div_ceil(64);
        self.seen.clear();
        self.seen.resize(words, 0);
        for pair in &fluid_to_boundary.pairs {
            self.seen[pair.k as usize / 64] |= 1u64 << (pair.k % 64);
        }
        self.rank.clear();
        self.sample.clear();
        for (w, &bits) in self.seen.iter().enumerate() {
            self.rank.push(self.sample.len() as u32);
            let mut b = bits;
            while b != 0 {
                self.sample.push((w * 64) as u32 + b.trailing_zeros());
                b &= b - 1;
            }
        }
        let (seen, rank) = (&self.seen, &self.rank);
        fluid_to_boundary.pairs.par_iter_mut().for_each(|p| {
            let (w, bit) = (p.k as usize / 64, p.k % 64);
            p.k = rank[w] + (seen[w] & ((1u64 << bit) - 1)).count_ones();
        });
        self.positions.clear();
        self.positions
            .extend(self.sample.iter().map(|&b| boundary_positions[b as usize]));
        // The boundary → fluid lists are the transpose of the fluid → boundary ones: the same
        // pairs (W depends on the distance only), each sample's fluid neighbours in ascending
        // sorted slot, which is the order a search over the fluid grid finds them in. (A
        // parallel transpose by chunks of fluid particles measured slower on two threads.)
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

/// The boundary stage of `CpuIisph`: the active wall samples of this step.
impl super::iisph::CpuIisph {
    /// The wall samples the fluid sees, their fluid lists and their constant sums.
    pub(super) fn rebuild_boundary(&mut self) {
        self.active.rebuild(
            &self.xb,
            &mut self.wall_nbrs,
            &self.x,
            &self.rho,
            self.params.gravity(),
        );
    }
}
