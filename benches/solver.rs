//! Criterion benches: the neighbour sort, one IISPH step and one Jacobi iteration on the CPU
//! path at about 10k, 40k and 160k fluid particles (the double dam break scaled), and one GPU
//! step where an adapter exists (`WGSPH_BENCH_GPU=1`; sizes as `WGSPH_BENCH_GPU_SIZES`).
//!
//! `cargo bench --bench solver` (add `-- sort` etc. to pick a group).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use wgsph::cpu::CpuIisph;
use wgsph::grid::Grid;
use wgsph::sampling::sample;
use wgsph::{Params, Scene, Solver};

const SIZES: [usize; 3] = [10_000, 40_000, 160_000];

fn scene(n: usize) -> Scene {
    let base = Scene::load("double-dam-break").unwrap();
    let mut s = base.clone();
    s.physics.particle_radius = wgsph::bench::radius_for(&base, n);
    s
}

/// A solver a few steps into the run, so velocities and pressures are not trivial.
fn warmed(n: usize) -> (CpuIisph, usize) {
    let sc = scene(n);
    let sampled = sample(&sc);
    let params = Params::new(
        &sc,
        sampled.fluid_positions.len(),
        sampled.boundary_positions.len(),
    );
    let mut s = CpuIisph::new(params, wgsph::step_rules::StepRules::of(&sc), &sampled);
    for _ in 0..3 {
        s.step(1.0).unwrap();
    }
    let count = s.fluid_count();
    (s, count)
}

fn sort(c: &mut Criterion) {
    let mut g = c.benchmark_group("sort");
    g.sample_size(20);
    for n in SIZES {
        let sc = scene(n);
        let sampled = sample(&sc);
        let params = Params::new(
            &sc,
            sampled.fluid_positions.len(),
            sampled.boundary_positions.len(),
        );
        let ids: Vec<u32> = (0..sampled.fluid_positions.len() as u32).collect();
        let mut grid = Grid::new(&params);
        g.bench_with_input(BenchmarkId::from_parameter(ids.len()), &ids, |b, ids| {
            b.iter(|| grid.build(&sampled.fluid_positions, ids))
        });
    }
    g.finish();
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("cpu_step");
    g.sample_size(10);
    for n in SIZES {
        let (mut s, count) = warmed(n);
        g.bench_function(BenchmarkId::from_parameter(count), |b| {
            b.iter(|| s.step(1.0).unwrap())
        });
    }
    g.finish();
}

fn jacobi(c: &mut Criterion) {
    let mut g = c.benchmark_group("cpu_jacobi_iteration");
    g.sample_size(20);
    for n in SIZES {
        let (mut s, count) = warmed(n);
        s.bench_predict(0.002);
        g.bench_function(BenchmarkId::from_parameter(count), |b| {
            b.iter(|| s.bench_jacobi_iteration(0.002))
        });
    }
    g.finish();
}

fn gpu_step(c: &mut Criterion) {
    if std::env::var("WGSPH_BENCH_GPU").map_or(true, |v| v != "1") {
        return;
    }
    let sizes: Vec<usize> = std::env::var("WGSPH_BENCH_GPU_SIZES")
        .ok()
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| SIZES.to_vec());
    let mut g = c.benchmark_group("gpu_step");
    g.sample_size(10);
    for n in sizes {
        let Some(ctx) = wgsph::gpu::GpuContext::new().unwrap() else {
            return;
        };
        let sc = scene(n);
        let sampled = sample(&sc);
        let params = Params::new(
            &sc,
            sampled.fluid_positions.len(),
            sampled.boundary_positions.len(),
        );
        let mut s =
            wgsph::gpu::GpuIisph::new(ctx, params, wgsph::step_rules::StepRules::of(&sc), &sampled)
                .unwrap();
        for _ in 0..3 {
            s.step(1.0).unwrap();
        }
        g.bench_function(BenchmarkId::from_parameter(s.fluid_count()), |b| {
            b.iter(|| s.step(1.0).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, sort, step, jacobi, gpu_step);
criterion_main!(benches);
