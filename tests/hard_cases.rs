//! Hard cases (VALIDATION.md's table), each with its measured symptom printed and asserted.
//! Small scenes, release mode; the cheapest also run on the GPU path when an adapter exists.
//! `cargo test --release --test hard_cases -- --nocapture` prints the figures `docs/validation.md`
//! keeps; still water for 10⁴ steps is in `hydrostatic.rs`.

mod common;

use common::{energy, scene, solver};
use glam::Vec3;
use wgsph::Solver;

fn dam_break(cfl: f64, kernel: &str) -> wgsph::Scene {
    scene(&format!(
        r#"
name = "cfl"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.6, 0.3, 0.04]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.15, 0.04]
[physics]
particle_radius = 0.005
kernel = "{kernel}"
[time]
end = 0.6
cfl = {cfl}
dt_max = 0.02
"#
    ))
}

/// What one large-time-step run measured.
struct LargeStep {
    cfl: f64,
    /// Largest speed while the surge runs along the floor (before it reaches the far wall).
    vmax_surge: f32,
    /// Largest speed after (the run-up jet at the far wall).
    vmax_jet: f32,
    /// Largest rise of the mechanical energy between two steps, and overall, over E0 − E_min
    /// (the energy the flow has to spend).
    rise_step: f64,
    /// When the largest one-step rise happened (s).
    rise_step_time: f64,
    rise_total: f64,
    escaped: u32,
    contacts: u32,
    /// Deepest overshoot the wall contact stopped, in spacings.
    overshoot: f64,
}

/// One run of `large_time_steps`, its initial positions jittered by `jitter` spacings.
fn large_time_step_run(kernel: &str, cfl: f64, jitter: f32) -> LargeStep {
    let sc = dam_break(cfl, kernel);
    let (sampled, params) = common::disordered(&sc, jitter, 0.0);
    let mut s = common::cpu_on(&sc, &sampled, params);
    let d = params.spacing();
    let (mut steps, mut it, mut capped) = (0u32, 0u64, 0u32);
    let mut r = LargeStep {
        cfl,
        vmax_surge: 0.0,
        vmax_jet: 0.0,
        rise_step: 0.0,
        rise_step_time: 0.0,
        rise_total: 0.0,
        escaped: 0,
        contacts: 0,
        overshoot: 0.0,
    };
    let e0 = energy(&s.snapshot().unwrap(), &params);
    // The lowest energy the fluid can reach: at rest, spread over the floor.
    let e_min = {
        let n = s.fluid_count() as f64;
        let depth = n * (d as f64).powi(3) / (0.6 * 0.04);
        n * params.particle_mass as f64 * 9.81 * 0.5 * depth
    };
    let mut e_prev = e0;
    let mut hit = false;
    while s.time() < sc.time.end - 1e-9 {
        let st = s.step(sc.time.end - s.time()).expect("no NaN");
        steps += 1;
        it += st.iterations as u64;
        r.escaped += st.escaped;
        r.contacts += st.wall_contacts;
        r.overshoot = r.overshoot.max(st.wall_overshoot / d as f64);
        capped += st.hit_iteration_cap as u32;
        let snap = s.snapshot().unwrap();
        hit |= snap.positions.iter().any(|x| x.x > 0.6 - d);
        if hit {
            r.vmax_jet = r.vmax_jet.max(st.max_speed as f32);
        } else {
            r.vmax_surge = r.vmax_surge.max(st.max_speed as f32);
        }
        let e = energy(&snap, &params);
        if (e - e_prev) / (e0 - e_min) > r.rise_step {
            r.rise_step = (e - e_prev) / (e0 - e_min);
            r.rise_step_time = s.time();
        }
        r.rise_total = r.rise_total.max((e - e0) / (e0 - e_min));
        e_prev = e;
        // Never lost: every particle is still there, finite and inside the domain.
        assert_eq!(snap.positions.len(), s.fluid_count());
        assert!(snap.positions.iter().all(|x| x.is_finite()
            && x.cmpge(Vec3::ZERO).all()
            && x.cmple(Vec3::new(0.6, 0.3, 0.04)).all()));
    }
    eprintln!(
        "{kernel}, CFL {cfl}, jitter {jitter:.0e} d: {steps} steps, {:.2} iterations/step, {capped} at the cap, max |v| {:.3} m/s on the floor, {:.3} m/s in the run-up jet, energy rise per step ≤ {:.1e} (at t = {:.3} s), overall ≤ {:.1e} of E0 − E_min; {} wall contacts (deepest overshoot stopped {:.3} d), {} put back",
        it as f64 / steps as f64,
        r.vmax_surge,
        r.vmax_jet,
        r.rise_step,
        r.rise_step_time,
        r.rise_total,
        r.contacts,
        r.overshoot,
        r.escaped
    );
    r
}

/// The initial jitters (spacings) of the runs each CFL number is measured with: rounding-level
/// differences, which are enough to move a single run's rarest events (the deepest overshoot,
/// the largest one-step energy rise, the fastest particle) by up to 2× (measured: only changing
/// the order of the mean pressure's sum moved the cubic spline's deepest overshoot at CFL 0.4
/// from 0.008 to 0.015 d). Those are held as the median of the runs; what must hold in every
/// run (nothing lost, energy never above E0, the surge within Ritter's bound) is held in each.
const ENSEMBLE: [f32; 3] = [0.0, 1e-6, 2e-6];

/// The median of three.
fn median3(mut v: [f64; 3]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[1]
}

/// Large time steps: CFL 0.1 → 1.0 on a small dam break that hits the far wall, with the
/// kernel `kernel`. Symptoms: iterations, particles through walls, speeds, energy, NaN. Each
/// CFL number's record holds the worst of the `ENSEMBLE` runs for the properties every run
/// must keep and the median for the rare events.
fn large_time_steps(kernel: &str) -> Vec<LargeStep> {
    let mut out = Vec::new();
    for cfl in [0.1, 0.4, 1.0] {
        let runs = ENSEMBLE.map(|j| large_time_step_run(kernel, cfl, j));
        let median =
            |f: &dyn Fn(&LargeStep) -> f64| median3([f(&runs[0]), f(&runs[1]), f(&runs[2])]);
        let worst = |f: &dyn Fn(&LargeStep) -> f64| runs.iter().map(f).fold(f64::MIN, f64::max);
        out.push(LargeStep {
            cfl,
            vmax_surge: worst(&|r| r.vmax_surge as f64) as f32,
            vmax_jet: median(&|r| r.vmax_jet as f64) as f32,
            rise_step: median(&|r| r.rise_step),
            rise_step_time: median(&|r| r.rise_step_time),
            rise_total: worst(&|r| r.rise_total),
            escaped: runs.iter().map(|r| r.escaped).sum(),
            contacts: median(&|r| r.contacts as f64) as u32,
            overshoot: median(&|r| r.overshoot),
        });
    }
    out
}

/// VALIDATION.md: no particle faster than the flow can be, and nothing through the walls.
/// While the surge runs along the floor the bound is the Ritter front speed 2√(g h0) =
/// 2.43 m/s (1.1× allowed). After it hits the far wall the run-up jet concentrates energy in
/// few particles (about 3 m/s), so there the bound is on the whole fluid: its mechanical energy
/// may rise above E0 by at most `above_e0` of E0 − E_min (the cubic spline: never; Wendland:
/// one impact step's rise, `docs/known-problems.md`). No particle is put back from a wall, and
/// the wall contact only stops micro-overshoots: at CFL ≤ 0.4 the deepest step past a wall
/// plane it stops is under a twentieth of a spacing. CFL 1 is measured and printed (README,
/// Known problems). The largest one-step energy rise must fall with Δt: by at least 1.5× from
/// CFL 0.4 to 0.1, beyond the ±30 % its median moves between ensembles.
fn assert_large_time_steps(kernel: &str, above_e0: f64) {
    let ritter = 2.0 * (9.81f32 * 0.15).sqrt();
    let runs = large_time_steps(kernel);
    for r in &runs {
        let cfl = r.cfl;
        assert!(
            r.vmax_surge <= 1.1 * ritter,
            "{kernel}, CFL {cfl}: surge speed {} exceeds 1.1 · 2√(g h0) = {}",
            r.vmax_surge,
            1.1 * ritter
        );
        // f64 sums of f32 states: rounding is far below 1e-6 of the energy.
        assert!(
            r.rise_total < above_e0.max(1e-6),
            "{kernel}, CFL {cfl}: energy rose {} of E0 − E_min above E0",
            r.rise_total
        );
        assert_eq!(
            r.escaped, 0,
            "{kernel}, CFL {cfl}: particles passed the walls"
        );
    }
    for r in runs.iter().filter(|r| r.cfl <= 0.4) {
        let cfl = r.cfl;
        assert!(
            r.overshoot < 0.05,
            "{kernel}, CFL {cfl}: overshoot {} d",
            r.overshoot
        );
        assert!(
            r.rise_step < 5e-3,
            "{kernel}, CFL {cfl}: step energy rise {}",
            r.rise_step
        );
    }
    // The largest one-step rise comes in the run-up and its impact (t ≈ 0.27–0.42 s) and
    // shrinks with Δt.
    assert!(
        runs[0].rise_step * 1.5 < runs[1].rise_step,
        "{kernel}: the step energy rise does not shrink 1.5× with Δt: {} at CFL 0.1, {} at 0.4",
        runs[0].rise_step,
        runs[1].rise_step
    );
    // The jet's speed converges with Δt: the fastest particle of a thin sheet, so within 15 %.
    let (jet01, jet04) = (runs[0].vmax_jet, runs[1].vmax_jet);
    assert!(
        (jet04 / jet01 - 1.0).abs() < 0.15,
        "{kernel}: jet {jet01} m/s at CFL 0.1, {jet04} at CFL 0.4"
    );
}

/// The default kernel, Wendland C2. Measured (medians of the ensemble) at CFL 0.1 / 0.4 / 1:
/// deepest overshoot stopped 0.000 / 0.015 / 0.064 d; the largest one-step energy rise 1.8e-3 /
/// 3.1e-3 / 6.4e-3 of E0 − E_min, in the impact on the far wall's foot (1.7× from CFL 0.4 to
/// 0.1, where the cubic spline's falls 4.5×); jet 3.17 / 2.84 / 3.10 m/s. One run of three at
/// CFL 0.1 ends that impact step 1.8e-3 above E0 (2.4e-3 in an ensemble of the same code
/// without the expansion term): the energy may rise above E0 by one impact step's bound.
#[test]
fn large_time_steps_keep_speeds_bounded_and_nothing_passes_walls() {
    assert_large_time_steps("wendland", 5e-3);
}

/// The bound of `large_time_steps_keep_speeds_bounded_and_nothing_passes_walls` from starts
/// that differ: each site moved by up to j·10⁻³ d (j = 0–9, one pattern scaled), where the
/// `ENSEMBLE` starts, 10⁻⁶ d apart, follow one trajectory. Measured at CFL 0.1 (2026-12-25):
/// 0 / 0 / 0 / 0 / 1.9 / 4.1 / 6.3 / 8.4 / 10.5 / 12.5·10⁻³ of E0 − E_min above E0, all within
/// the first 12 steps, where the solve's velocity kicks remove the jitter's density noise.
#[test]
#[ignore = "known problem (docs/known-problems.md): from starts jittered by 0.006 d and more the energy ends up to 1.25e-2 above E0"]
fn the_energy_stays_under_its_bound_from_disordered_starts() {
    let rises: Vec<f64> = (0..10)
        .map(|j| large_time_step_run("wendland", 0.1, j as f32 * 1e-3).rise_total)
        .collect();
    let list: Vec<String> = rises.iter().map(|r| format!("{r:.1e}")).collect();
    eprintln!(
        "energy above E0 over E0 − E_min, j = 0–9: {}",
        list.join(" / ")
    );
    for (j, r) in rises.iter().enumerate() {
        assert!(*r < 5e-3, "j = {j}: energy rose {r} of E0 − E_min above E0");
    }
}

/// The cubic spline (`physics.kernel = "cubic"`). Measured (medians) at CFL 0.1 / 0.4 / 1:
/// deepest overshoot stopped 0.001 / 0.016 / 0.059 d; the largest one-step energy rise 7.0e-4 /
/// 3.2e-3 / 9.1e-3 of E0 − E_min; jet 2.95 / 2.88 / 2.91 m/s. Its energy never rose above E0.
#[test]
fn large_time_steps_with_the_cubic_spline() {
    assert_large_time_steps("cubic", 0.0);
}

/// A column of `layers`, `across` × `across` particles wide (ν = 0.01), at the default solver
/// and time settings, settled for 1 s: iterations per step and the bottom layer's mean
/// pressure over t ∈ [0.8, 1] s against ρ0 g (H − d/2).
fn column(layers: usize, across: usize) -> (f64, f64) {
    let (d, h) = (0.01, layers as f64 * 0.01);
    let sc = common::column_scene(across, layers, 0.01, 1.0);
    let (mut s, params) = solver(&sc, false).unwrap();
    let (mut steps, mut it) = (0u32, 0u64);
    let mut bottom = Vec::new();
    while s.time() < 1.0 - 1e-9 {
        let st = s.step(1.0 - s.time()).unwrap();
        steps += 1;
        it += st.iterations as u64;
        if s.time() > 0.8 {
            let snap = s.snapshot().unwrap();
            let (sum, count) = snap
                .positions
                .iter()
                .zip(&snap.pressures)
                .filter(|(x, _)| x.y < d as f32)
                .fold((0.0f64, 0usize), |(a, c), (_, p)| (a + *p as f64, c + 1));
            bottom.push(sum / count as f64);
        }
    }
    let p_ref = params.rest_density as f64 * 9.81 * h;
    // The bottom layer sits at y = d/2: its hydrostatic pressure is ρ0 g (H − d/2).
    let ratio = bottom.iter().sum::<f64>() / bottom.len() as f64 / (p_ref * (1.0 - 0.5 * d / h));
    let iterations = it as f64 / steps as f64;
    eprintln!(
        "{layers} layers, {across} × {across} across: {iterations:.1} iterations/step, bottom-layer pressure {ratio:.4} ρ0 g (H − d/2) over t ∈ [0.8, 1] s"
    );
    (iterations, ratio)
}

/// Deep columns at the default settings. The warm start carries the hydrostatic field from
/// the first guess on, so depth costs no iterations (before: 29 / 68 / 152 per step at 10 / 20
/// / 40 layers with a hand-tuned η = 0.001 % and Δt ≤ 0.5 ms). The side walls carry none of
/// the weight: the bottom pressure is ρ0 g (H − d/2) at 4 and at 8 across (before 4–5 % low at
/// 4 across, 2.8 % at 8, because the viscosity smoothed v + Δt g and the no-slip walls braked
/// the fluid's Δt g). Asserted within 2 % over [0.8, 1] s; the test prints its figures, and
/// `docs/validation.md` keeps them.
#[test]
fn deep_columns_hold_the_hydrostatic_bottom_pressure_in_a_few_iterations() {
    let (i10, r10) = column(10, 4);
    let (i20, r20) = column(20, 4);
    let (i40, r40) = column(40, 4);
    let (i10_wide, r10_wide) = column(10, 8);
    for (label, i, r) in [
        ("10 layers, 4 across", i10, r10),
        ("20 layers, 4 across", i20, r20),
        ("40 layers, 4 across", i40, r40),
        ("10 layers, 8 across", i10_wide, r10_wide),
    ] {
        assert!((r - 1.0).abs() < 0.02, "{label}: bottom pressure ratio {r}");
        assert!(i <= 3.0, "{label}: {i} iterations per step");
    }
}

/// A block thrown at 4 m/s against a wall: (escapes, largest compression, front x, deepest
/// overshoot the wall contact stopped in spacings).
fn impact() -> (u32, f64, f32, f64) {
    let sc = scene(
        r#"
name = "impact"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.2, 0.04]
[[fluid]]
min = [0.2, 0.0, 0.0]
max = [0.3, 0.1, 0.04]
velocity = [4.0, 0.0, 0.0]
[physics]
particle_radius = 0.005
[time]
end = 0.15
"#,
    );
    let (mut s, params) = solver(&sc, false).unwrap();
    let (mut escaped, mut worst, mut contacts, mut overshoot) = (0u32, 0.0f64, 0u32, 0.0f64);
    while s.time() < sc.time.end - 1e-9 {
        let st = s.step(sc.time.end - s.time()).expect("no NaN");
        escaped += st.escaped;
        contacts += st.wall_contacts;
        overshoot = overshoot.max(st.wall_overshoot / params.spacing() as f64);
        worst = worst.max(st.compression_max);
    }
    let snap = s.snapshot().unwrap();
    let xmax = snap.positions.iter().map(|x| x.x).fold(f32::MIN, f32::max);
    eprintln!(
        "impact at 4 m/s: {contacts} wall contacts (deepest overshoot stopped {overshoot:.3} d), {escaped} of {} put back, largest compression {:.2} %, front x {xmax:.4} (wall 0.4)",
        s.fluid_count(),
        100.0 * worst
    );
    (escaped, worst, xmax, overshoot)
}

/// The impact: no NaN, nothing through the wall (nothing put back, and the pressure solve
/// holds the fluid to within 1 % of a spacing of the wall plane), compression bounded.
#[test]
fn a_fast_block_hits_a_wall_without_nan_loss_or_penetration() {
    let (escaped, worst, xmax, overshoot) = impact();
    // The wall's samples hold the fluid off the plane (the contact could only stop a particle
    // on the plane itself, and the clamp inside it): measured 0.38 spacings at the end with
    // Wendland C2 (the cubic spline: 0.125; 0.36 before the first solve was tightened 30×
    // rather than 100×), asserted 0.05.
    assert!(
        xmax < 0.4 - 0.05 * 0.01,
        "the fluid reached x = {xmax}, within 0.05 spacings of the wall at 0.4"
    );
    assert_eq!(escaped, 0);
    assert!(overshoot < 0.01, "overshoot {overshoot} d");
    assert!(worst < 0.5, "compression {worst}");
}

/// The double dam break: two blocks in opposite corners, symmetric under a half turn about the
/// vertical axis, so horizontal momentum stays 0; with viscosity and no inflow the energy
/// never rises (beyond f32 noise).
#[test]
fn double_dam_break_keeps_symmetry_and_loses_energy() {
    for gpu in [false, true] {
        let mut sc = wgsph::Scene::load("double-dam-break").unwrap();
        sc.time.end = if gpu { 0.3 } else { 1.0 };
        let Some((mut s, params)) = solver(&sc, gpu) else {
            continue;
        };
        let mut e_prev = energy(&s.snapshot().unwrap(), &params);
        let e0 = e_prev;
        let (mut worst_p, mut worst_rise) = (0.0f64, 0.0f64);
        let mut next = 0.05;
        while s.time() < sc.time.end - 1e-9 {
            s.step(next - s.time()).unwrap();
            if s.time() >= next - 1e-9 {
                next += 0.05;
                let snap = s.snapshot().unwrap();
                let m = params.particle_mass as f64;
                let p: Vec3 = snap.velocities.iter().copied().sum();
                let scale: f64 = snap.velocities.iter().map(|v| v.length() as f64).sum();
                let horizontal = (p.x as f64).hypot(p.z as f64) / scale.max(1e-12);
                worst_p = worst_p.max(horizontal);
                let e = energy(&snap, &params);
                worst_rise = worst_rise.max((e - e_prev) / e0.abs());
                e_prev = e;
                let _ = m;
            }
        }
        eprintln!(
            "double dam break ({}): |horizontal momentum| ≤ {worst_p:.2e} of Σ m|v|, largest energy rise between frames {worst_rise:.2e} of E0",
            if gpu { "gpu" } else { "cpu" }
        );
        assert!(worst_p < 1e-2, "horizontal momentum {worst_p}");
        assert!(worst_rise < 1e-3, "energy rose by {worst_rise} of E0");
    }
}

/// A one-particle-thick sheet in free fall: no compression, so p = 0 and the speed is g t.
#[test]
fn a_thin_sheet_falls_without_pressure() {
    let sc = scene(&common::tank(
        [0.3, 1.0, 0.3],
        [[0.05, 0.9, 0.05], [0.25, 0.91, 0.25]],
        "[time]\nend = 0.2",
    ));
    let (mut s, _) = solver(&sc, false).unwrap();
    let mut pmax = 0.0f32;
    while s.time() < sc.time.end - 1e-9 {
        let st = s.step(sc.time.end - s.time()).unwrap();
        let snap = s.snapshot().unwrap();
        pmax = pmax.max(snap.pressures.iter().copied().fold(0.0, f32::max));
        let expected = 9.81 * s.time() as f32;
        assert!(
            (st.max_speed as f32 - expected).abs() <= 1e-3 * expected + 1e-4,
            "speed {} vs g t {expected}",
            st.max_speed
        );
    }
    eprintln!(
        "thin sheet of {} particles: max pressure {pmax:.3e} Pa over 0.2 s of free fall",
        s.fluid_count()
    );
    assert!(pmax < 1.0, "a sheet in free fall got pressure {pmax}");
}

/// A block resting in a corner: corner particles keep ρ within 1 % of ρ0; none leaks.
#[test]
fn corner_particles_keep_their_density() {
    let sc = scene(&common::tank(
        [0.2, 0.2, 0.2],
        [[0.0, 0.0, 0.0], [0.06, 0.06, 0.06]],
        "viscosity = 0.01\n[solver]\nmax_density_error = 1e-4\n[time]\nend = 0.3",
    ));
    let (mut s, params) = solver(&sc, false).unwrap();
    let mut escaped = 0;
    while s.time() < sc.time.end - 1e-9 {
        escaped += s.step(sc.time.end - s.time()).unwrap().escaped;
    }
    let snap = s.snapshot().unwrap();
    let rho0 = params.rest_density;
    // The particle nearest the domain's corner.
    let (k, _) = snap
        .positions
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.length().total_cmp(&b.1.length()))
        .unwrap();
    let err = (snap.densities[k] / rho0 - 1.0).abs();
    eprintln!(
        "corner particle after 0.3 s: ρ/ρ0 − 1 = {:+.3e}, {escaped} put back",
        snap.densities[k] / rho0 - 1.0
    );
    assert!(err < 0.01);
    assert_eq!(escaped, 0);
}

/// A block thrown at 3 m/s at an obstacle that stands off the floor (so the fluid meets its
/// face, its top and bottom faces and its edges), and falls onto it: no particle is ever
/// inside the obstacle's box, on the CPU and the GPU path, and nothing is put back.
fn obstacle_impact(gpu: bool) -> Option<(u32, u32, f64, usize)> {
    let (text, lo, hi) = common::obstacle_impact_scene("end = 0.25");
    let sc = scene(&text);
    let (mut s, params) = solver(&sc, gpu)?;
    let (mut escaped, mut contacts, mut overshoot, mut inside_max) = (0u32, 0u32, 0.0f64, 0usize);
    while s.time() < sc.time.end - 1e-9 {
        let st = s.step(sc.time.end - s.time()).expect("no NaN");
        escaped += st.escaped;
        contacts += st.wall_contacts;
        overshoot = overshoot.max(st.wall_overshoot / params.spacing() as f64);
        let snap = s.snapshot().unwrap();
        let inside = snap
            .positions
            .iter()
            .filter(|x| (0..2).all(|a| x[a] > lo[a] && x[a] < hi[a]))
            .count();
        inside_max = inside_max.max(inside);
    }
    eprintln!(
        "obstacle impact ({}): {contacts} contacts (deepest overshoot stopped {overshoot:.3} d), at most {inside_max} particles inside the obstacle, {escaped} put back",
        if gpu { "gpu" } else { "cpu" }
    );
    Some((escaped, contacts, overshoot, inside_max))
}

#[test]
fn nothing_passes_an_obstacle() {
    for gpu in [false, true] {
        let Some((escaped, contacts, _, inside)) = obstacle_impact(gpu) else {
            continue;
        };
        assert_eq!(inside, 0, "gpu {gpu}: particles inside the obstacle");
        assert_eq!(escaped, 0, "gpu {gpu}: particles put back");
        assert!(contacts > 0, "gpu {gpu}: the contact never fired");
    }
}

/// A pool 20 layers deep (1.5 m long, 2 particles across) moving at 3 cm/s into its end
/// wall, run for `end` s with the solver settings `settings` (TOML lines): the fastest particle
/// of any step (m/s).
fn disturbed_deep_pool(end: f64, settings: &str) -> f64 {
    let sc = scene(&format!(
        r#"
name = "disturbed-pool"
[domain]
min = [0.0, 0.0, 0.0]
max = [1.5, 0.32, 0.02]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [1.5, 0.2, 0.02]
velocity = [0.03, 0.0, 0.0]
[physics]
particle_radius = 0.005
[solver]
{settings}
[time]
end = {end:?}
"#
    ));
    let (mut s, _) = solver(&sc, false).unwrap();
    common::run_to(s.as_mut(), sc.time.end)
        .iter()
        .map(|st| st.max_speed)
        .fold(0.0f64, f64::max)
}

/// The pool above: stopping it makes a surge a few millimetres high, with speeds of the order of
/// the 3 cm/s it had, so no particle should pass 10 cm/s. (The stop's pressure impulse lifts the
/// water line at the wall fastest: (2U/π) ln coth(πx/4h) at x from it, 0.075 m/s half a spacing
/// away.)
#[test]
#[ignore = "known problem (docs/known-problems.md): with 2 Jacobi iterations per step the surface of a disturbed pool 20 layers deep runs away (0.6 m/s by 0.2 s); η = 1e-4 keeps it below 0.14 m/s, and 4–6 iterations or a fixed 1 ms Δt hold it"]
fn a_disturbed_deep_pool_stays_calm() {
    let vmax = disturbed_deep_pool(0.2, "");
    eprintln!("disturbed 20-layer pool: fastest particle {vmax:.3} m/s in 0.2 s");
    assert!(vmax < 0.1, "the pool ran away: {vmax} m/s");
}

/// What the README offers for such a pool, `--eta 0.0001`: it keeps the pool from running away.
/// The defaults pass 0.5 m/s by 0.2 s and reach 0.8 m/s within a second; at η = 1e-4 the
/// fastest particle of any step in the first second was measured at 0.139 m/s (0.04–0.12 m/s
/// in frames over 3 s), the surge of the stop and the pool's slosh.
#[test]
fn a_disturbed_deep_pool_does_not_run_away_at_a_tighter_eta() {
    let vmax = disturbed_deep_pool(1.0, "max_density_error = 0.0001");
    eprintln!("disturbed 20-layer pool at η = 1e-4: fastest particle {vmax:.3} m/s in 1 s");
    assert!(vmax < 0.2, "the pool ran away at η = 1e-4: {vmax} m/s");
}
