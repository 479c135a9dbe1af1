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
}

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
        // Pass 1: counts.
        self.start.clear();
        self.start
            .par_extend(queries.par_iter().enumerate().map(|(i, &xi)| {
                let mut count = 0u32;
                grid.for_each_span(xi, |span| {
                    for k in span {
                        let r2 = (xi - others[k]).length_squared();
                        if r2 < h2 && !(exclude_self && k == i) {
                            count += 1;
                        }
                    }
                });
                count
            }));
        self.start.push(0);
        let mut sum = 0u32;
        for s in self.start.iter_mut() {
            let c = *s;
            *s = sum;
            sum += c;
        }
        // Pass 2: fill each particle's own range.
        self.pairs.clear();
        self.pairs.resize(sum as usize, Pair::default());
        let out = SharedSlice(self.pairs.as_mut_ptr());
        let start = &self.start;
        (0..n).into_par_iter().for_each(|i| {
            let xi = queries[i];
            let mut slot = start[i] as usize;
            let end = start[i + 1] as usize;
            grid.for_each_span(xi, |span| {
                for k in span {
                    let x = xi - others[k];
                    let r2 = x.length_squared();
                    if r2 < h2 && !(exclude_self && k == i) {
                        let r = r2.sqrt();
                        let pair = Pair {
                            k: k as u32,
                            w: kernel.w(r),
                            grad: x * kernel.grad_factor(r),
                        };
                        assert!(slot < end, "neighbour count changed between passes");
                        // SAFETY: particle i writes only slots start[i]..start[i+1], which no
                        // other particle touches, and the range lies inside `pairs`.
                        unsafe { out.write(slot, pair) };
                        slot += 1;
                    }
                }
            });
            debug_assert_eq!(slot, end);
        });
    }
}

/// A raw pointer that lets disjoint index ranges be written from several threads.
#[derive(Clone, Copy)]
struct SharedSlice<T>(*mut T);
unsafe impl<T: Send> Send for SharedSlice<T> {}
unsafe impl<T: Send> Sync for SharedSlice<T> {}
impl<T> SharedSlice<T> {
    /// # Safety
    /// `i` must be in bounds and written by one thread only.
    #[inline]
    unsafe fn write(&self, i: usize, v: T) {
        unsafe { self.0.add(i).write(v) }
    }
}
