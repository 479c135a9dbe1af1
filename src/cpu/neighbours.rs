//! Neighbour lists in CSR form, built once per step from the grid and reused by every Jacobi
//! iteration. A particle's neighbours appear in sorted-slot order, which is (cell, id) order:
//! the order of every sum is fixed.

use glam::Vec3;
use rayon::prelude::*;

use super::grid::Grid;
use crate::kernel::CubicSpline;

/// One neighbour of a particle: its index in the other set, W and ∇W at x_i − x_k.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pair {
    pub k: u32,
    pub w: f32,
    pub grad: Vec3,
}

/// Neighbour lists of n particles: particle i's pairs are `pairs[start[i]..start[i + 1]]`.
#[derive(Clone, Debug, Default)]
pub struct Csr {
    pub start: Vec<u32>,
    pub pairs: Vec<Pair>,
    /// Per-chunk scratch of the single-pass build, kept between steps.
    chunk_pairs: Vec<Vec<Pair>>,
}

/// Queries per parallel chunk of the build.
const CHUNK: usize = 256;

impl Csr {
    #[inline]
    pub fn of(&self, i: usize) -> &[Pair] {
        &self.pairs[self.start[i] as usize..self.start[i + 1] as usize]
    }

    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Builds the lists of `queries` against the points `others` sorted in `grid` (so `others`
    /// must be in the grid's sorted order). With `exclude_self`, pair (i, i) is left out (for a
    /// set against itself).
    pub fn build(
        &mut self,
        kernel: &CubicSpline,
        queries: &[Vec3],
        grid: &Grid,
        others: &[Vec3],
        exclude_self: bool,
    ) {
        let h2 = kernel.h * kernel.h;
        let n = queries.len();
        // One pass: each chunk of queries collects its pairs into its own buffer (in query
        // order, each query's pairs in span order) and writes its counts; then a prefix sum
        // and a parallel copy put the chunks end to end. Same lists as a count-then-fill
        // build, with half the distance computations.
        let chunks = n.div_ceil(CHUNK);
        self.chunk_pairs.resize_with(chunks, Vec::new);
        self.start.clear();
        self.start.resize(n + 1, 0);
        self.chunk_pairs
            .par_iter_mut()
            .zip(self.start[1..].par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (pairs, counts))| {
                pairs.clear();
                for (k, count) in counts.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let xi = queries[i];
                    let before = pairs.len();
                    grid.for_each_span(xi, |span| {
                        for k in span {
                            let x = xi - others[k];
                            let r2 = x.length_squared();
                            if r2 < h2 && !(exclude_self && k == i) {
                                let r = r2.sqrt();
                                pairs.push(Pair {
                                    k: k as u32,
                                    w: kernel.w(r),
                                    grad: x * kernel.grad_factor(r),
                                });
                            }
                        }
                    });
                    *count = (pairs.len() - before) as u32;
                }
            });
        for i in 0..n {
            self.start[i + 1] += self.start[i];
        }
        self.pairs.clear();
        self.pairs.resize(self.start[n] as usize, Pair::default());
        let out = SharedSlice(self.pairs.as_mut_ptr());
        let start = &self.start;
        self.chunk_pairs
            .par_iter()
            .enumerate()
            .for_each(|(c, src)| {
                let at = start[c * CHUNK] as usize;
                // SAFETY: chunk c owns pairs[start[c·CHUNK] .. start[c·CHUNK] + len], which no
                // other chunk touches and which lies inside `pairs` (its length is the total).
                unsafe { out.copy_from(at, src) };
            });
    }
}

/// A raw pointer that lets disjoint ranges be written from several threads.
#[derive(Clone, Copy)]
struct SharedSlice<T>(*mut T);
unsafe impl<T: Send> Send for SharedSlice<T> {}
unsafe impl<T: Send> Sync for SharedSlice<T> {}
impl<T: Copy> SharedSlice<T> {
    /// # Safety
    /// `at..at + src.len()` must be in bounds and written by one thread only.
    #[inline]
    unsafe fn copy_from(&self, at: usize, src: &[T]) {
        unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), self.0.add(at), src.len()) }
    }
}
