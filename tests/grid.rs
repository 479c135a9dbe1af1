//! The counting sort and the neighbour lists against brute force.

mod common;

use glam::Vec3;
use wgsph::cpu::neighbours::{Csr, FluidPair};
use wgsph::grid::{permute, Grid};
use wgsph::Params;

/// A tiny deterministic generator (xorshift), so the clouds are the same every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn params() -> Params {
    let scene = common::scene(&common::tank(
        [0.2, 0.15, 0.1],
        [[0.0, 0.0, 0.0], [0.05, 0.05, 0.05]],
        "",
    ));
    Params::new(&scene, 0, 0)
}

/// Clouds that stress the grid: uniform, on cell borders, in the first and last cell, all in one cell.
fn clouds(p: &Params) -> Vec<(&'static str, Vec<Vec3>)> {
    let o = Vec3::new(p.grid_origin[0], p.grid_origin[1], p.grid_origin[2]);
    let h = p.grid_origin[3];
    let dims = Vec3::new(
        p.grid_dims[0] as f32,
        p.grid_dims[1] as f32,
        p.grid_dims[2] as f32,
    );
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let mut out = Vec::new();
    let uniform: Vec<Vec3> = (0..3000)
        .map(|_| o + Vec3::new(rng.next(), rng.next(), rng.next()) * dims * h)
        .collect();
    out.push(("uniform", uniform));
    let borders: Vec<Vec3> = (0..2000)
        .map(|_| {
            let c = (Vec3::new(rng.next(), rng.next(), rng.next()) * (dims - 1.0)).floor();
            // Exactly on a cell border along one or more axes, jittered along the others.
            let mut q = o + c * h;
            if rng.next() < 0.5 {
                q.y += rng.next() * h;
            }
            q
        })
        .collect();
    out.push(("cell borders", borders));
    let first: Vec<Vec3> = (0..400)
        .map(|_| o + Vec3::new(rng.next(), rng.next(), rng.next()) * h)
        .collect();
    let last: Vec<Vec3> = (0..400)
        .map(|_| o + (dims - Vec3::new(rng.next(), rng.next(), rng.next()) * 0.999) * h)
        .collect();
    out.push(("first and last cell", [first, last].concat()));
    let centre = o + (dims * 0.5).floor() * h;
    let one: Vec<Vec3> = (0..500)
        .map(|_| centre + Vec3::new(rng.next(), rng.next(), rng.next()) * h * 0.999)
        .collect();
    out.push(("all in one cell", one));
    out
}

#[test]
fn sorted_order_is_by_cell_then_id() {
    let p = params();
    for (name, cloud) in clouds(&p) {
        let n = cloud.len();
        // Ids in a scrambled order, as after earlier reorders.
        let ids: Vec<u32> = (0..n as u32).map(|k| (k * 7919) % n as u32).collect();
        let mut grid = Grid::new(&p);
        grid.build(&cloud, &ids);
        let mut expected: Vec<u32> = (0..n as u32).collect();
        expected.sort_by_key(|&i| (grid.cell_id(cloud[i as usize]), ids[i as usize]));
        assert_eq!(grid.order, expected, "{name}: order must be (cell, id)");
        // Offsets: cell c holds exactly its particles.
        for c in 0..grid.cell_count() {
            for k in grid.cell_start[c]..grid.cell_start[c + 1] {
                assert_eq!(
                    grid.cell_id(cloud[grid.order[k as usize] as usize]) as usize,
                    c,
                    "{name}"
                );
            }
        }
        assert_eq!(grid.cell_start[grid.cell_count()] as usize, n);
    }
}

#[test]
fn neighbour_lists_equal_brute_force() {
    let p = params();
    let kernel = p.kernel();
    let h2 = kernel.h * kernel.h;
    for (name, cloud) in clouds(&p) {
        let n = cloud.len();
        let ids: Vec<u32> = (0..n as u32).collect();
        let mut grid = Grid::new(&p);
        grid.build(&cloud, &ids);
        let mut sorted = Vec::new();
        permute(&grid.order, &cloud, &mut sorted);
        let mut lists: Csr = Csr::default();
        lists.build(&kernel, &sorted, &grid, &sorted, true, None);
        // The 16-byte fluid lists: the same neighbours and gradients, and the W sums the
        // density uses equal the sums of the stored W, bit for bit.
        let mut fluid: Csr<FluidPair> = Csr::default();
        let mut sums = Vec::new();
        fluid.build(&kernel, &sorted, &grid, &sorted, true, Some(&mut sums));
        assert_eq!(sums.len(), n);
        for (i, sum) in sums.iter().enumerate() {
            let full = lists.of(i);
            assert!(full
                .iter()
                .zip(fluid.of(i))
                .all(|(a, b)| a.k == b.k && a.grad == b.grad));
            assert_eq!(full.len(), fluid.of(i).len());
            let w = full.iter().fold(0.0f32, |a, pr| a + pr.w);
            assert_eq!(w.to_bits(), sum.to_bits(), "{name}: W sum of {i}");
        }
        for i in 0..n {
            let mut found: Vec<u32> = lists
                .of(i)
                .iter()
                .map(|pr| grid.order[pr.k as usize])
                .collect();
            found.sort_unstable();
            let mut brute: Vec<u32> = (0..n)
                .filter(|&j| j != i && (sorted[i] - sorted[j]).length_squared() < h2)
                .map(|j| grid.order[j])
                .collect();
            brute.sort_unstable();
            assert_eq!(
                found, brute,
                "{name}: neighbours of particle {}",
                grid.order[i]
            );
            // Each pair's W and ∇W are the scalar kernel's at x_i − x_k, bit for bit (the
            // build evaluates Wendland's four hits at a time).
            for pr in lists.of(i) {
                let x = sorted[i] - sorted[pr.k as usize];
                let (w, g) = kernel.w_and_grad_factor(x.length_squared().sqrt());
                assert_eq!(pr.w.to_bits(), w.to_bits(), "{name}: W of {i}, {}", pr.k);
                assert_eq!(pr.grad, x * g, "{name}: ∇W of {i}, {}", pr.k);
            }
            // Pairs come in sorted-slot order: the order of every sum is fixed.
            assert!(
                lists.of(i).windows(2).all(|w| w[0].k < w[1].k),
                "{name}: pair order"
            );
        }
    }
}
