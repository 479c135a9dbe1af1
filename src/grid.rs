//! Neighbour grid by counting sort: cell id → count → exclusive scan → stable scatter.
//!
//! The scatter visits particles in id order, so the sorted order is by (cell, particle id):
//! neighbour sums then run in the same order on every path and every run, whatever order the
//! particles arrived in. Cells are the support radius wide, so all neighbours of a particle lie
//! in the 3 × 3 × 3 block around its cell; x-adjacent cells are adjacent in memory, so the block
//! is nine contiguous spans.

use glam::Vec3;
use rayon::prelude::*;
use std::ops::Range;

use crate::params::Params;

/// A dense grid over the scene's domain (plus wall layers), rebuilt each step for the fluid and
/// once per run for the boundary samples.
#[derive(Clone, Debug)]
pub struct Grid {
    origin: Vec3,
    inv_cell_size: f32,
    dims: [u32; 3],
    /// Sorted slots of cell c are `cell_start[c] .. cell_start[c + 1]` (length cells + 1).
    pub cell_start: Vec<u32>,
    /// `order[k]` is the input index of the particle at sorted slot k.
    pub order: Vec<u32>,
    cell_of: Vec<u32>,
    index_of_id: Vec<u32>,
    cursor: Vec<u32>,
}

impl Grid {
    /// Bytes its arrays hold (their capacity).
    pub fn heap_bytes(&self) -> u64 {
        4 * [
            &self.cell_start,
            &self.order,
            &self.cell_of,
            &self.index_of_id,
            &self.cursor,
        ]
        .iter()
        .map(|v| v.capacity() as u64)
        .sum::<u64>()
    }

    pub fn new(params: &Params) -> Grid {
        let d = params.grid_dims;
        Grid {
            origin: params.grid_origin.truncate(),
            inv_cell_size: params.inv_cell_size,
            dims: [d[0], d[1], d[2]],
            cell_start: vec![0; d[3] as usize + 1],
            order: Vec::new(),
            cell_of: Vec::new(),
            index_of_id: Vec::new(),
            cursor: Vec::new(),
        }
    }

    pub fn cell_count(&self) -> usize {
        (self.dims[0] * self.dims[1] * self.dims[2]) as usize
    }

    /// Integer cell coordinates of a position, clamped into the grid.
    #[inline]
    pub fn cell_coords(&self, p: Vec3) -> [u32; 3] {
        let q = (p - self.origin) * self.inv_cell_size;
        let c = |v: f32, n: u32| -> u32 {
            if v.is_nan() || v <= 0.0 {
                0
            } else {
                (v as u32).min(n - 1)
            }
        };
        [
            c(q.x, self.dims[0]),
            c(q.y, self.dims[1]),
            c(q.z, self.dims[2]),
        ]
    }

    #[inline]
    pub fn linear(&self, c: [u32; 3]) -> u32 {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    #[inline]
    pub fn cell_id(&self, p: Vec3) -> u32 {
        self.linear(self.cell_coords(p))
    }

    /// Sorts `positions` (with their unique ids) into cells, stable by id.
    /// Afterwards `order` maps sorted slots to input indices.
    pub fn build(&mut self, positions: &[Vec3], ids: &[u32]) {
        let n = positions.len();
        debug_assert_eq!(ids.len(), n);
        let cells = self.cell_count();
        self.cell_of.resize(n, 0);
        let mut cell_of = std::mem::take(&mut self.cell_of);
        let this = &*self;
        cell_of
            .par_iter_mut()
            .zip(positions.par_iter())
            .for_each(|(c, &p)| *c = this.cell_id(p));
        // Count, then exclusive scan in place: cell_start[c] becomes the first slot of cell c.
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for &c in &cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        // Stable scatter in id order: within a cell, slots are ordered by particle id. Ids
        // are 0..n until particles are emitted or removed; then the indices are sorted by id.
        self.index_of_id.resize(n, 0);
        if ids.iter().all(|&id| (id as usize) < n) {
            for (i, &id) in ids.iter().enumerate() {
                self.index_of_id[id as usize] = i as u32;
            }
        } else {
            for (k, slot) in self.index_of_id.iter_mut().enumerate() {
                *slot = k as u32;
            }
            self.index_of_id
                .par_sort_unstable_by_key(|&i| ids[i as usize]);
        }
        self.order.resize(n, 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.cell_start[..cells]);
        for &i in &self.index_of_id {
            let c = cell_of[i as usize] as usize;
            self.order[self.cursor[c] as usize] = i;
            self.cursor[c] += 1;
        }
        self.cell_of = cell_of;
    }

    /// Calls `f` with the ranges of sorted slots that can hold neighbours of a point in `p`'s
    /// 3 × 3 × 3 cell block: nine spans, each three x-adjacent cells long, z outermost.
    #[inline]
    pub fn for_each_span(&self, p: Vec3, mut f: impl FnMut(Range<usize>)) {
        let c = self.cell_coords(p);
        let x0 = c[0].saturating_sub(1);
        let x1 = (c[0] + 1).min(self.dims[0] - 1);
        for z in c[2].saturating_sub(1)..=(c[2] + 1).min(self.dims[2] - 1) {
            for y in c[1].saturating_sub(1)..=(c[1] + 1).min(self.dims[1] - 1) {
                let a = self.cell_start[self.linear([x0, y, z]) as usize] as usize;
                let b = self.cell_start[self.linear([x1, y, z]) as usize + 1] as usize;
                if b > a {
                    f(a..b);
                }
            }
        }
    }
}

/// Gathers `src` into `dst` by a permutation: dst[k] = src[order[k]].
pub fn permute<T: Copy + Send + Sync>(order: &[u32], src: &[T], dst: &mut Vec<T>) {
    dst.clear();
    dst.par_extend(order.par_iter().map(|&i| src[i as usize]));
}
