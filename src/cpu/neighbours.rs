//! Neighbour lists in CSR form, built once per step from the grid and reused by every Jacobi
//! iteration. A particle's neighbours appear in sorted-slot order, which is (cell, id) order:
//! the order of every sum is fixed. The GPU twin is `gpu/neighbours.rs` with
//! `shaders/neighbours.wgsl`, which walks the cells instead of storing lists.

use glam::Vec3;
use rayon::prelude::*;

use super::iisph::CpuIisph;
use crate::grid::Grid;
use crate::kernel::Kernel;

/// One neighbour of a particle: its index in the other set, W and ∇W at x_i − x_k (the
/// fluid → wall lists, whose W the wall pressure and a_ii need).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pair {
    pub k: u32,
    pub w: f32,
    pub grad: Vec3,
}

/// One fluid neighbour of a fluid particle: its index and ∇W, 16 bytes. Only the density needs
/// W, and the build sums it there (`Csr::build`'s `w_sums`), so every later pass over the
/// fluid lists, all the Jacobi iterations included, reads a fifth less.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluidPair {
    pub k: u32,
    pub grad: Vec3,
}

/// What a list stores of one neighbour.
pub trait Neighbour: Copy + Default + Send + Sync {
    fn new(k: u32, w: f32, grad: Vec3) -> Self;
    fn k(&self) -> u32;
    fn grad(&self) -> Vec3;
}

impl Neighbour for Pair {
    #[inline]
    fn new(k: u32, w: f32, grad: Vec3) -> Pair {
        Pair { k, w, grad }
    }
    #[inline]
    fn k(&self) -> u32 {
        self.k
    }
    #[inline]
    fn grad(&self) -> Vec3 {
        self.grad
    }
}

impl Neighbour for FluidPair {
    #[inline]
    fn new(k: u32, _w: f32, grad: Vec3) -> FluidPair {
        FluidPair { k, grad }
    }
    #[inline]
    fn k(&self) -> u32 {
        self.k
    }
    #[inline]
    fn grad(&self) -> Vec3 {
        self.grad
    }
}

/// Neighbour lists of n particles: particle i's pairs are `pairs[start[i]..start[i + 1]]`.
#[derive(Clone, Debug, Default)]
pub struct Csr<P = Pair> {
    pub start: Vec<u32>,
    pub pairs: Vec<P>,
    /// Per-chunk scratch of the single-pass build, kept between steps.
    chunk_pairs: Vec<Vec<P>>,
}

/// Queries per parallel chunk of the build.
const CHUNK: usize = 256;

impl<P: Neighbour> Csr<P> {
    #[inline]
    pub fn of(&self, i: usize) -> &[P] {
        &self.pairs[self.start[i] as usize..self.start[i + 1] as usize]
    }

    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Bytes the lists and the build's scratch hold (their capacity).
    pub fn heap_bytes(&self) -> u64 {
        let pair = std::mem::size_of::<P>() as u64;
        4 * self.start.capacity() as u64
            + pair * self.pairs.capacity() as u64
            + self
                .chunk_pairs
                .iter()
                .map(|c| pair * c.capacity() as u64)
                .sum::<u64>()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Builds the lists of `queries` against the points `others` sorted in `grid` (so `others`
    /// must be in the grid's sorted order). With `exclude_self`, pair (i, i) is left out (for a
    /// set against itself). `w_sums`, when given, receives each query's Σ_k W in list order
    /// (what summing the stored W of its pairs would give, bit for bit).
    pub fn build(
        &mut self,
        kernel: &Kernel,
        queries: &[Vec3],
        grid: &Grid,
        others: &[Vec3],
        exclude_self: bool,
        w_sums: Option<&mut Vec<f32>>,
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
        // Collects chunk c's pairs (in query order, each query's pairs in span order), its
        // counts and, where `sums` is not empty, its W sums.
        // The candidates' coordinates apart, for the distance test in SIMD lanes.
        let soa = Soa::of(others);
        let wendland = kernel.is_wendland();
        let fill = |c: usize, pairs: &mut Vec<P>, counts: &mut [u32], sums: &mut [f32]| {
            pairs.clear();
            let mut hits = Hits::default();
            for (k, count) in counts.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let xi = queries[i];
                let before = pairs.len();
                if wendland {
                    // Hits first, then their kernel four at a time (`Kernel::wendland_lanes`).
                    let skip = if exclude_self { i } else { usize::MAX };
                    hits.n = 0;
                    grid.for_each_span(xi, |span| soa.collect(xi, h2, span, skip, &mut hits));
                    let w_sum = hits.push_pairs(xi, &soa, kernel, pairs);
                    if let Some(s) = sums.get_mut(k) {
                        *s = w_sum;
                    }
                    *count = (pairs.len() - before) as u32;
                    continue;
                }
                let mut w_sum = 0.0f32;
                let mut hit = |k: usize| {
                    if !(exclude_self && k == i) {
                        let x = xi - others[k];
                        let (w, g) = kernel.w_and_grad_factor(x.length_squared().sqrt());
                        w_sum += w;
                        pairs.push(P::new(k as u32, w, x * g));
                    }
                };
                grid.for_each_span(xi, |span| soa.within(xi, h2, span, &mut hit));
                if let Some(s) = sums.get_mut(k) {
                    *s = w_sum;
                }
                *count = (pairs.len() - before) as u32;
            }
        };
        let lists = self
            .chunk_pairs
            .par_iter_mut()
            .zip(self.start[1..].par_chunks_mut(CHUNK))
            .enumerate();
        match w_sums {
            Some(sums) => {
                sums.clear();
                sums.resize(n, 0.0);
                lists
                    .zip(sums.par_chunks_mut(CHUNK))
                    .for_each(|((c, (pairs, counts)), sums)| fill(c, pairs, counts, sums));
            }
            None => lists.for_each(|(c, (pairs, counts))| fill(c, pairs, counts, &mut [])),
        }
        for i in 0..n {
            self.start[i + 1] += self.start[i];
        }
        self.pairs.clear();
        self.pairs.resize(self.start[n] as usize, P::default());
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

/// Points as three coordinate arrays.
struct Soa {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl Soa {
    fn of(points: &[Vec3]) -> Soa {
        Soa {
            x: points.iter().map(|p| p.x).collect(),
            y: points.iter().map(|p| p.y).collect(),
            z: points.iter().map(|p| p.z).collect(),
        }
    }

    /// Appends to `hits` the slots of `span` closer to `p` than √h2 (except `skip`), in span
    /// order: the test of `within`, its mask added up instead of branched on.
    #[inline]
    fn collect(
        &self,
        p: Vec3,
        h2: f32,
        span: std::ops::Range<usize>,
        skip: usize,
        hits: &mut Hits,
    ) {
        use wide::{f32x4, CmpLt};
        hits.reserve(span.len());
        let (px, py, pz, lim) = (
            f32x4::splat(p.x),
            f32x4::splat(p.y),
            f32x4::splat(p.z),
            f32x4::splat(h2),
        );
        let (slot, mut n) = (&mut hits.slot, hits.n);
        let mut k = span.start;
        while k + 4 <= span.end {
            let lane = |a: &[f32]| f32x4::from(<[f32; 4]>::try_from(&a[k..k + 4]).unwrap());
            let (dx, dy, dz) = (px - lane(&self.x), py - lane(&self.y), pz - lane(&self.z));
            let r2 = dx * dx + dy * dy + dz * dz;
            let bits = r2.cmp_lt(lim).move_mask() as usize;
            for l in 0..4 {
                slot[n] = (k + l) as u32;
                n += (bits >> l) & 1 & usize::from(k + l != skip);
            }
            k += 4;
        }
        for k in k..span.end {
            let d = p - Vec3::new(self.x[k], self.y[k], self.z[k]);
            slot[n] = k as u32;
            n += usize::from(d.length_squared() < h2) & usize::from(k != skip);
        }
        hits.n = n;
    }

    /// Calls `hit` with each point of `span` closer to `p` than √h2, in span order. The test
    /// runs four lanes at a time in the arithmetic of `Vec3::length_squared` ((dx² + dy²) +
    /// dz², no fused multiply-add), so it keeps exactly the points a scalar test keeps.
    #[inline]
    fn within(&self, p: Vec3, h2: f32, span: std::ops::Range<usize>, mut hit: impl FnMut(usize)) {
        use wide::{f32x4, CmpLt};
        let (px, py, pz, lim) = (
            f32x4::splat(p.x),
            f32x4::splat(p.y),
            f32x4::splat(p.z),
            f32x4::splat(h2),
        );
        let mut k = span.start;
        while k + 4 <= span.end {
            let lane = |a: &[f32]| f32x4::from(<[f32; 4]>::try_from(&a[k..k + 4]).unwrap());
            let (dx, dy, dz) = (px - lane(&self.x), py - lane(&self.y), pz - lane(&self.z));
            let r2 = dx * dx + dy * dy + dz * dz;
            let mut bits = r2.cmp_lt(lim).move_mask();
            while bits != 0 {
                hit(k + bits.trailing_zeros() as usize);
                bits &= bits - 1;
            }
            k += 4;
        }
        for k in k..span.end {
            let d = p - Vec3::new(self.x[k], self.y[k], self.z[k]);
            if d.length_squared() < h2 {
                hit(k);
            }
        }
    }
}

/// One query's hits, as slots in span order, packed without a branch per candidate (the
/// mask of a lane test is data, not control flow: a branch on it was mispredicted most of the
/// time). `docs/benchmarks-log.md#neighbour-lists-without-branches`.
#[derive(Default)]
struct Hits {
    slot: Vec<u32>,
    n: usize,
}

impl Hits {
    /// Room for `more` candidates after the current hits.
    #[inline]
    fn reserve(&mut self, more: usize) {
        if self.slot.len() < self.n + more + 4 {
            self.slot.resize(self.n + more + 4, 0);
        }
    }

    /// Pushes the hits as pairs of the query at `p`, W and ∇W four at a time
    /// (`Kernel::wendland_lanes`, with the offsets and squared distances in the lane test's
    /// arithmetic); returns Σ W in list order.
    #[inline]
    fn push_pairs<P: Neighbour>(
        &self,
        p: Vec3,
        soa: &Soa,
        kernel: &Kernel,
        pairs: &mut Vec<P>,
    ) -> f32 {
        use wide::f32x4;
        let (px, py, pz) = (f32x4::splat(p.x), f32x4::splat(p.y), f32x4::splat(p.z));
        let mut w_sum = 0.0f32;
        let mut at = 0;
        while at < self.n {
            let count = (self.n - at).min(4);
            let mut lanes = [[p.x; 4], [p.y; 4], [p.z; 4]];
            for l in 0..count {
                let k = self.slot[at + l] as usize;
                (lanes[0][l], lanes[1][l], lanes[2][l]) = (soa.x[k], soa.y[k], soa.z[k]);
            }
            let dx = px - f32x4::from(lanes[0]);
            let dy = py - f32x4::from(lanes[1]);
            let dz = pz - f32x4::from(lanes[2]);
            let r2 = dx * dx + dy * dy + dz * dz;
            let (w, g) = kernel
                .wendland_lanes(r2)
                .expect("the lane path is Wendland's");
            let (w, g) = (w.to_array(), g.to_array());
            let (dx, dy, dz) = (dx.to_array(), dy.to_array(), dz.to_array());
            for l in 0..count {
                w_sum += w[l];
                let x = Vec3::new(dx[l], dy[l], dz[l]);
                pairs.push(P::new(self.slot[at + l], w[l], x * g[l]));
            }
            at += count;
        }
        w_sum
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

/// The neighbour stage of `CpuIisph`: the stable counting sort and the lists every later pass
/// reads.
impl CpuIisph {
    /// Sorts the fluid into the grid's (cell, id) order, gathering x, v, p and id in one pass,
    /// with the kernel of the current gradient scale.
    pub(super) fn sort(&mut self) {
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
    }

    /// The fluid → fluid lists (with Σ_j W_ij for the density) and the fluid → wall lists.
    pub(super) fn build_lists(&mut self) {
        self.fluid_nbrs.build(
            &self.kernel,
            &self.x,
            &self.grid,
            &self.x,
            true,
            Some(&mut self.w_fluid),
        );
        self.wall_nbrs
            .build(&self.kernel, &self.x, &self.bgrid, &self.xb, false, None);
    }
}
