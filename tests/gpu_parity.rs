//! The GPU path computes what the CPU path computes: per stage on identical input (sort
//! exactly; density, s_i, a_ii, p and a^p within f32 tolerances), one whole step, a short dam
//! break by statistics, and two GPU runs bit for bit. Skips without an adapter unless
//! `WGSPH_REQUIRE_GPU=1`.

mod common;

use common::{both_on, cpu_on, disordered, gpu, gpu_on, max_difference, sampled_params, scene};
use wgsph::{Solver, StageData};

/// A small dam break with viscosity, so every pass runs: 1,800 particles.
const SMALL: &str = include_str!("scenes/parity-small.toml");

/// The same fluid in a large, mostly empty domain: 160,000 cells, a three-level scan.
const SPARSE: &str = include_str!("scenes/parity-sparse.toml");

/// max_i |a_i − b_i| and max_i |b_i| over paired slots.
fn worst(a: &[f32], b: &[f32]) -> (f32, f32) {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold((0.0f32, 0.0f32), |(d, m), (x, y)| {
        (d.max((x - y).abs()), m.max(y.abs()))
    })
}

fn compare_stages(label: &str, cpu: &StageData, gpu: &StageData, rho0: f32) {
    // The sort is integer work: exactly equal.
    assert_eq!(cpu.cell_start, gpu.cell_start, "{label}: cell offsets");
    assert_eq!(cpu.ids, gpu.ids, "{label}: sorted order");
    assert_eq!(
        cpu.positions, gpu.positions,
        "{label}: positions after reorder"
    );

    // Tolerances. f32 rounding is u = 6e-8; a sum of K ≈ 60 neighbour terms carries at most
    // ~K u ≈ 4e-6 of the sum of |terms|, and the GPU's sqrt and division may be a few ulp off
    // the CPU's (Vulkan allows 3 and 2.5 ulp) and may fuse multiply-adds. The bounds are that
    // estimate with a small margin; on lavapipe the measured maxima (printed) are 5–40× lower.
    let (d, _) = worst(&gpu.density, &cpu.density);
    eprintln!("{label}: max |Δρ| = {d:.3e} kg/m³ (ρ0 = {rho0})");
    assert!(d <= 5e-6 * rho0, "{label}: density differs by {d}");

    // s_i = min(ρ0 − ρ, 0) − Δt ∇·v*: the density error plus the divergence term's rounding.
    let (d, m) = worst(&gpu.source, &cpu.source);
    eprintln!("{label}: max |Δs| = {d:.3e} (max |s| = {m:.3e})");
    assert!(
        d <= 5e-6 * rho0 + 1e-5 * m,
        "{label}: source differs by {d}"
    );

    // a_ii: sums of products of such sums: relative 1e-5 of its largest magnitude.
    let (d, m) = worst(&gpu.diagonal, &cpu.diagonal);
    eprintln!("{label}: max |Δa_ii| = {d:.3e} (max |a_ii| = {m:.3e})");
    assert!(d <= 1e-5 * m, "{label}: a_ii differs by {d}");

    // After k Jacobi iterations the input differences are carried through p and a^p, each
    // iteration adding its own rounding (relaxed Jacobi with ω = 0.5 contracts, so they do not
    // grow): k × 4e-6 ≈ 2e-5 for k = 5, bound 1e-4 of the largest value.
    assert_eq!(cpu.iterations, gpu.iterations, "{label}: iterations");
    let (d, m) = worst(&gpu.pressure, &cpu.pressure);
    eprintln!("{label}: max |Δp| = {d:.3e} Pa (max p = {m:.3e})");
    assert!(m > 0.0, "{label}: the test needs pressure");
    assert!(d <= 1e-4 * m, "{label}: pressure differs by {d}");
    let ga: Vec<f32> = gpu
        .pressure_accel
        .iter()
        .flat_map(|a| a.to_array())
        .collect();
    let ca: Vec<f32> = cpu
        .pressure_accel
        .iter()
        .flat_map(|a| a.to_array())
        .collect();
    let (d, m) = worst(&ga, &ca);
    eprintln!("{label}: max |Δa^p| = {d:.3e} m/s² (max {m:.3e})");
    assert!(
        d <= 1e-4 * m,
        "{label}: pressure acceleration differs by {d}"
    );
}

fn per_stage(text: &str, label: &str) {
    per_stage_with(text, label, wgsph::gpu::shaders::KernelOptions::default());
}

fn per_stage_with(text: &str, label: &str, options: wgsph::gpu::shaders::KernelOptions) {
    let sc = scene(text);
    let (sampled, params) = disordered(&sc, 0.2, 0.2);
    let Some(mut gpu) = gpu_on(&sc, &sampled, params, options) else {
        return;
    };
    let mut cpu = cpu_on(&sc, &sampled, params);
    // These scenes' fluid indices fit 16 bits: the layout is the one asked for.
    assert_eq!(gpu.list_halves(), options.list_halves, "{label}");
    let dt = 2e-3;
    let c = cpu.probe_solve(dt);
    let g = gpu.probe_solve(dt).unwrap();
    compare_stages(label, &c, &g, params.rest_density);
}

#[test]
fn stages_match_the_cpu_on_a_disordered_dam_break() {
    per_stage(SMALL, "small");
}

/// A grid of 175,616 cells: the multi-level scan takes three levels, and the subgroup scan
/// (where the adapter runs it: a software adapter with fixed-size subgroups) 172 blocks whose
/// totals fill many subgroups.
#[test]
fn stages_match_the_cpu_with_a_three_level_scan() {
    let levels = wgsph::gpu::shaders::KernelOptions {
        software_subgroups: false,
        ..Default::default()
    };
    per_stage_with(SPARSE, "sparse, the levels", levels);
    per_stage(SPARSE, "sparse, the adapter's own scan");
}

/// The lists of fluid indices one entry a word, as for a scene of more than 65,536 particles
/// (two 16-bit entries a word below that): the stages match the CPU all the same.
#[test]
fn stages_match_the_cpu_with_whole_word_list_entries() {
    let whole = wgsph::gpu::shaders::KernelOptions {
        list_halves: false,
        ..Default::default()
    };
    per_stage_with(SMALL, "whole-word lists", whole);
}

/// The same with the cubic spline (`physics.kernel = "cubic"`; the default is Wendland C2).
#[test]
fn stages_match_the_cpu_with_the_cubic_spline() {
    let text = SMALL.replace("viscosity = 0.01", "viscosity = 0.01\nkernel = \"cubic\"");
    assert!(text.contains("cubic"));
    per_stage(&text, "cubic");
}

/// With lists of one entry nearly every particle and wall sample overflows its list, so every
/// pass takes the cell walk that stands in for it: the stages still match the CPU.
#[test]
fn the_cell_walk_for_overflowed_lists_matches_the_cpu() {
    let sc = scene(SMALL);
    let (sampled, params) = disordered(&sc, 0.2, 0.2);
    let options = wgsph::gpu::shaders::KernelOptions {
        list_capacity: [1, 1, 1],
        ..Default::default()
    };
    let Some(mut gpu) = gpu_on(&sc, &sampled, params, options) else {
        return;
    };
    let mut cpu = cpu_on(&sc, &sampled, params);
    assert!(
        gpu.lists_overflowed() as usize > sampled.fluid_positions.len() / 2,
        "{} lists overflowed",
        gpu.lists_overflowed()
    );
    let dt = 2e-3;
    let c = cpu.probe_solve(dt);
    let g = gpu.probe_solve(dt).unwrap();
    compare_stages("overflowed lists", &c, &g, params.rest_density);
}

/// The density walking in subgroup tiles (on a software adapter with subgroups of one fixed size)
/// finds each particle's neighbours in the same order as the walk lane by lane, and the scan one
/// subgroup per block gives the levels' cell offsets, so every stage and ten whole steps after it
/// are equal bit for bit; and so with lists of one entry, where the lists overflow and every wall
/// sample a particle reaches must still be made active.
#[test]
fn the_tiled_density_walk_matches_the_walk_lane_by_lane_bit_for_bit() {
    let Some(ctx) = gpu() else { return };
    let tiled = ctx.subgroup_size.is_some() && ctx.software;
    drop(ctx);
    if !tiled {
        // A hardware adapter never takes the tiled walk (`KernelOptions::software_subgroup`
        // is 0 there), so there is nothing of it to test; its own walk is what every other
        // parity test checks. Said, so that a pass here is not read as the tiles' test.
        eprintln!(
            "NOT TESTED on this adapter: the density walks in tiles only on a software adapter \
             with fixed-size subgroups, and this one takes the plain walk the other parity tests cover"
        );
        return;
    }
    // 1,740 particles: the last subgroup has lanes past the fluid.
    let text = SMALL.replace("max = [0.3, 0.15, 0.04]", "max = [0.29, 0.15, 0.04]");
    let sc = scene(&text);
    let (sampled, params) = disordered(&sc, 0.2, 0.2);
    assert_eq!(sampled.fluid_positions.len(), 1740);
    for capacity in [None, Some([1, 1, 1])] {
        let mut options = wgsph::gpu::shaders::KernelOptions::default();
        if let Some(c) = capacity {
            options.list_capacity = c;
        }
        let lanes_options = wgsph::gpu::shaders::KernelOptions {
            software_subgroups: false,
            ..options
        };
        let mut tiles = gpu_on(&sc, &sampled, params, options).unwrap();
        let mut lanes = gpu_on(&sc, &sampled, params, lanes_options).unwrap();
        assert!(tiles.software_subgroup().is_some() && lanes.software_subgroup().is_none());
        // Both count the overflowed lists alike; with none, s_i and a_ii come from the lists
        // alone (`source_diagonal_lists`), with one-entry lists from the entry that can walk.
        assert_eq!(tiles.lists_overflowed(), lanes.lists_overflowed());
        assert_eq!(tiles.lists_overflowed() > 0, capacity.is_some());
        let dt = 2e-3;
        let (a, b) = (
            tiles.probe_solve(dt).unwrap(),
            lanes.probe_solve(dt).unwrap(),
        );
        assert!(a == b, "stages differ (lists {capacity:?})");
        for _ in 0..10 {
            let (sa, sb) = (tiles.step(1.0).unwrap(), lanes.step(1.0).unwrap());
            assert_eq!(sa.iterations, sb.iterations);
        }
        let (sa, sb) = (tiles.snapshot().unwrap(), lanes.snapshot().unwrap());
        assert!(sa.positions == sb.positions && sa.velocities == sb.velocities);
        assert!(sa.densities == sb.densities && sa.pressures == sb.pressures);
    }
}

#[test]
fn one_whole_step_matches_the_cpu() {
    let sc = scene(&SMALL.replace("min_iterations = 5\nmax_iterations = 5", ""));
    let (sampled, params) = disordered(&sc, 0.1, 0.3);
    let Some((mut cpu, mut gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    let a = cpu.step(1.0).unwrap();
    let b = gpu.step(1.0).unwrap();
    eprintln!("cpu {a:?}\ngpu {b:?}");
    assert!(
        (a.dt - b.dt).abs() <= 1e-6 * a.dt,
        "Δt {} vs {}",
        a.dt,
        b.dt
    );
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.escaped, b.escaped);
    assert_eq!(a.retries, b.retries);
    assert!(
        (a.density_error_mean - b.density_error_mean).abs() <= 0.05 * a.density_error_mean + 1e-7
    );
    let (sa, sb) = (cpu.snapshot().unwrap(), gpu.snapshot().unwrap());
    let dx = max_difference(&sa.positions, &sb.positions);
    let dv = max_difference(&sa.velocities, &sb.velocities);
    eprintln!("after one step: max |Δx| = {dx:.3e} m, max |Δv| = {dv:.3e} m/s");
    // Δx = Δt Δv, and Δv comes from a^p's relative 1e-3 bound times Δt.
    assert!(dx <= 1e-3 * params.spacing(), "positions differ by {dx}");
    assert!(
        dv <= 1e-3 * b.max_speed as f32 + 1e-5,
        "velocities differ by {dv}"
    );
}

/// A column walled in on every side, at rest: the hydrostatic first guess, the pressure
/// time-step limit (it binds: √(2 p̄/ρ0) ≈ 1 m/s) and the gradient scale.
const TANK: &str = include_str!("scenes/parity-tank.toml");

/// The pieces of the still-water solver on both paths: the first guess is the same pressure
/// field bit for bit; the gradient scale each path derives from the moment of a disordered
/// state (the cubic spline's; Wendland C2's stays the lattice's) agrees to f32 rounding of the
/// sums (the CPU adds f64 chunks, the GPU f32 trees); the
/// time steps that the pressure limit sets agree over 20 steps, as do the iterations and the
/// pressures; and the first solve's tighter η takes the same iterations.
#[test]
fn first_guess_gradient_scale_and_pressure_limit_match_the_cpu() {
    let sc = scene(TANK);
    let (sampled, params) = sampled_params(&sc);
    assert!(sampled.fluid_pressures.iter().any(|&p| p > 900.0));
    let Some((mut cpu, mut gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    let (a, b) = (cpu.snapshot().unwrap(), gpu.snapshot().unwrap());
    assert_eq!(a.pressures, b.pressures, "the first guess");
    assert_eq!(a.pressures, sampled.fluid_pressures);
    let mut dp = 0.0f32;
    for step in 0..20 {
        let (x, y) = (cpu.step(1.0).unwrap(), gpu.step(1.0).unwrap());
        // Δt from f32 sums of the pressure in two orders: within a few ulp.
        assert!(
            (x.dt - y.dt).abs() <= 1e-6 * x.dt,
            "step {step}: Δt {} vs {}",
            x.dt,
            y.dt
        );
        assert!(
            x.dt < 0.9 * sc.time.dt_max,
            "the pressure limit binds: Δt {}",
            x.dt
        );
        assert_eq!(x.iterations, y.iterations, "step {step}");
        let (pa, pb) = (cpu.snapshot().unwrap(), gpu.snapshot().unwrap());
        dp = dp.max(worst(&pb.pressures, &pa.pressures).0);
    }
    eprintln!("tank, 20 steps: max |Δp| = {dp:.3e} Pa (ρ0 g H = 981 Pa)");
    assert!(dp < 1e-3 * 981.0, "pressures differ by {dp} Pa");
    // A disordered block: a moment away from the lattice's moves the cubic spline's scale,
    // the same on both paths. (Wendland C2 keeps the lattice's by rule, `Params::
    // next_gradient_scale`: nothing to compare.)
    let sc = scene(&SMALL.replace("viscosity = 0.01", "viscosity = 0.01\nkernel = \"cubic\""));
    assert_eq!(sc.physics.kernel, wgsph::scene::KernelShape::Cubic);
    let (sampled, params) = disordered(&sc, 0.2, 0.2);
    let Some((cpu, gpu)) = both_on(&sc, &sampled, params) else {
        return;
    };
    let (sc_cpu, sc_gpu) = (cpu.next_gradient_scale(), gpu.next_gradient_scale());
    eprintln!(
        "disordered block: gradient scale {sc_cpu} (cpu) / {sc_gpu} (gpu), lattice {}",
        params.gradient_correction
    );
    assert!(
        (sc_cpu / params.gradient_correction - 1.0).abs() > 1e-3,
        "the moment of a disordered block moves the scale"
    );
    assert!(
        (sc_cpu - sc_gpu).abs() <= 1e-5 * sc_cpu,
        "gradient scale {sc_cpu} vs {sc_gpu}"
    );
}
