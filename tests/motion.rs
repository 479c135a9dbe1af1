//! Moving obstacles (`[obstacle.motion]`) and a moving tank: a piston paddle's waves and a
//! sloshing tank's period (on both paths), nothing inside a moving or swinging body, and bad
//! motions refused by name (the GPU path's side-by-side runs are in `tests/motion_gpu.rs`).
//! `cargo test --release --test motion -- --nocapture` prints the figures.

mod common;

use common::{scene, solver};
use glam::Vec3;
use wgsph::Scene;

/// A 1.5 m tank 0.1 m deep (10 layers at r = 5 mm), 4 particles across, with a piston paddle
/// at its left end: stroke `2 a` (m) over `period` (s), gauges at 0.5 and 0.9 m.
fn wave_tank(a: f64, period: f64, end: f64) -> String {
    format!(
        r#"
name = "piston"
[domain]
min = [0.0, 0.0, 0.0]
max = [1.5, 0.3, 0.04]
[[fluid]]
min = [0.06, 0.0, 0.0]
max = [1.5, 0.1, 0.04]
[[obstacle]]
name = "paddle"
min = [0.03, 0.0, 0.0]
max = [0.06, 0.25, 0.04]
[obstacle.motion]
translate = {{ amplitude = [{a:?}, 0.0, 0.0], period = {period:?} }}
[physics]
particle_radius = 0.005
[time]
end = {end:?}
[output]
fps = 10
formats = []
probe_dt = 0.01
[[probe]]
name = "G1"
kind = "height"
at = [0.5, 0.0, 0.02]
[[probe]]
name = "G2"
kind = "height"
at = [0.9, 0.0, 0.02]
"#
    )
}

/// ω, and k from the linear dispersion relation ω² = g k tanh(k h).
fn dispersion(period: f64, h: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI / period;
    let mut k = w * w / 9.81;
    for _ in 0..200 {
        k = w * w / (9.81 * (k * h).tanh());
    }
    (w, k)
}

/// (amplitude, phase, rms residual) of a sine of angular frequency `w` fitted to the gauge
/// `name`'s readings over [t0, t1], with a constant.
fn fit(rows: &[(f64, Vec<f64>)], col: usize, w: f64, t0: f64, t1: f64) -> (f64, f64, f64) {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.0 >= t0 && r.0 <= t1)
        .map(|r| (r.0, r.1[col]))
        .collect();
    let (x, res) = least_squares(&pts, |t| [(w * t).sin(), (w * t).cos(), 1.0]);
    (x[0].hypot(x[1]), x[1].atan2(x[0]), res)
}

/// The coefficients of y ≈ Σ x_i f_i(t) over `pts` for three functions `basis`, by the normal
/// equations, and the rms residual.
fn least_squares(pts: &[(f64, f64)], basis: impl Fn(f64) -> [f64; 3]) -> ([f64; 3], f64) {
    let mut a = [[0.0f64; 3]; 3];
    let mut b = [0.0f64; 3];
    for &(t, y) in pts {
        let f = basis(t);
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += f[i] * f[j];
            }
            b[i] += f[i] * y;
        }
    }
    let x = solve3(a, b);
    let sq: f64 = pts
        .iter()
        .map(|&(t, y)| {
            let f = basis(t);
            (y - x[0] * f[0] - x[1] * f[1] - x[2] * f[2]).powi(2)
        })
        .sum();
    (x, (sq / pts.len() as f64).sqrt())
}

fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    for i in 0..3 {
        let p = (i..3)
            .max_by(|&r, &s| a[r][i].abs().total_cmp(&a[s][i].abs()))
            .unwrap();
        a.swap(i, p);
        b.swap(i, p);
        for r in i + 1..3 {
            let f = a[r][i] / a[i][i];
            for c in i..3 {
                a[r][c] -= f * a[i][c];
            }
            b[r] -= f * b[i];
        }
    }
    let mut x = [0.0; 3];
    for i in (0..3).rev() {
        x[i] = (b[i] - (i + 1..3).map(|c| a[i][c] * x[c]).sum::<f64>()) / a[i][i];
    }
    x
}

/// The gauges' readings of a run of `text` (time, then one column per probe).
fn gauges(name: &str, text: &str, backend: &str) -> Vec<(f64, Vec<f64>)> {
    let case = common::Case::new(name, text);
    let (out, _) = case.run_on(backend, "out", &[]);
    let csv = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    csv.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[0], v[1..].to_vec())
        })
        .collect()
}

/// A piston with a 4 cm stroke at T = 1 s in 0.1 m of water (kh = 0.68, L = 0.92 m) makes a
/// wave train at its own period whose crests travel from the 0.5 m to the 0.9 m gauge at the
/// linear phase speed ω/k = 0.92 m/s, within 10 % (the phase is fitted over the last second,
/// before the reflection from the far wall returns at 3.0 s; a spacing is 1/92 of the
/// wavelength). The sine at the paddle's period carries the signal: its residual is under half
/// its amplitude (at this steepness, k a ≈ 0.08 in 0.1 m, Stokes' second order alone puts a
/// harmonic of 0.27 of the first into the trace). On both paths.
#[test]
fn a_piston_paddle_makes_waves_at_the_linear_phase_speed() {
    for backend in backends() {
        piston_phase_speed(backend);
    }
}

/// The paths the tests run on: the CPU, and the GPU where there is an adapter.
fn backends() -> Vec<&'static str> {
    let mut b = vec!["cpu"];
    if common::gpu().is_some() {
        b.push("gpu");
    }
    b
}

fn piston_phase_speed(backend: &str) {
    let (a, period, h) = (0.02, 1.0, 0.1);
    let rows = gauges("motion-piston", &wave_tank(a, period, 3.0), backend);
    let (w, k) = dispersion(period, h);
    let (a1, p1, r1) = fit(&rows, 0, w, 2.0, 2.98);
    let (a2, p2, r2) = fit(&rows, 1, w, 2.0, 2.98);
    let lag = (p1 - p2).rem_euclid(2.0 * std::f64::consts::PI);
    let speed = w * 0.4 / lag;
    let kh = k * h;
    let biesel = 2.0 * ((2.0 * kh).cosh() - 1.0) / ((2.0 * kh).sinh() + 2.0 * kh);
    eprintln!(
        "{backend} path, piston, S/h = {:.2}, kh = {kh:.2}: G1 H = {:.4} m (residual {r1:.4}), G2 H = {:.4} m (residual {r2:.4}); H/S = {:.3} / {:.3} against Biesel's {biesel:.3}; phase speed {speed:.3} m/s against ω/k = {:.3}",
        2.0 * a / h,
        2.0 * a1,
        2.0 * a2,
        a1 / a,
        a2 / a,
        w / k
    );
    assert!(
        r1 < 0.5 * a1 && r2 < 0.5 * a2,
        "the gauges do not follow the paddle's period"
    );
    assert!(
        (speed * k / w - 1.0).abs() < 0.1,
        "crests travel at {speed} m/s, linear theory {}",
        w / k
    );
}

/// Biesel's wave height H/S = 2 (cosh 2kh − 1)/(sinh 2kh + 2kh) at the issue's S/h ≤ 0.05.
#[test]
#[ignore = "known problem (docs/known-problems.md): at r = 5 mm a wave of H ≈ 2 d loses 10–30 % of its height within a wavelength, and S/h ≤ 0.05 needs a depth of ~100 spacings for H ≫ d"]
fn a_piston_wave_has_biesels_height() {
    let (a, period, h) = (0.02, 1.0, 0.1);
    let rows = gauges("motion-biesel", &wave_tank(a, period, 3.0), "cpu");
    let (w, k) = dispersion(period, h);
    let (a1, _, _) = fit(&rows, 0, w, 2.0, 2.98);
    let kh = k * h;
    let biesel = 2.0 * ((2.0 * kh).cosh() - 1.0) / ((2.0 * kh).sinh() + 2.0 * kh);
    eprintln!("H/S = {:.3} against {biesel:.3}", a1 / a);
    assert!((a1 / a / biesel - 1.0).abs() < 0.1);
}

/// A paddle moving 2 cm each way and a flap swinging 15° about its foot, both in water: after
/// every step no particle lies inside either body (in the body's own frame, by more than a
/// hundredth of a spacing: the contact leaves particles on its faces), none leaves the domain,
/// and the fluid moves.
#[test]
fn nothing_enters_a_moving_paddle_or_a_swinging_flap() {
    let sc = scene(common::PADDLE_AND_FLAP);
    let (mut s, params) = solver(&sc, false).unwrap();
    let d = params.spacing();
    let bodies: Vec<(Vec3, Vec3, wgsph::motion::Motion)> = sc
        .obstacle
        .iter()
        .map(|o| {
            let v = |a: [f64; 3]| Vec3::from_array(a.map(|x| x as f32));
            (v(o.min), v(o.max), o.motion.clone().unwrap())
        })
        .collect();
    let (mut worst, mut escaped, mut steps, mut vmax) = (0.0f32, 0, 0, 0.0f64);
    while s.time() < sc.time.end - 1e-9 {
        let st = s.step(sc.time.end - s.time()).unwrap();
        escaped += st.escaped;
        steps += 1;
        vmax = vmax.max(st.max_speed);
        let snap = s.snapshot().unwrap();
        for (lo, hi, m) in &bodies {
            let pose = m.pose(s.time());
            for x in &snap.positions {
                let y = pose.to_body(*x);
                // How deep inside the box: the distance to its nearest face.
                let depth = (0..3)
                    .map(|a| (y[a] - lo[a]).min(hi[a] - y[a]))
                    .fold(f32::INFINITY, f32::min);
                worst = worst.max(depth);
            }
        }
    }
    eprintln!(
        "{steps} steps: deepest inside a moving body {:.4} d, {escaped} put back, fastest particle {vmax:.3} m/s",
        worst / d
    );
    assert!(
        worst < 0.01 * d,
        "a particle is {} d inside a moving body",
        worst / d
    );
    assert_eq!(escaped, 0);
    assert!(vmax > 0.1, "the bodies did not move the fluid ({vmax} m/s)");
}

#[test]
fn bad_motions_are_refused_by_name() {
    let base = wave_tank(0.02, 1.0, 0.1);
    for (from, to, says) in [
        ("period = 1.0 }", "period = 0.0 }", "translate.period = 0"),
        (
            "amplitude = [0.02, 0.0, 0.0]",
            "amplitude = [0.5, 0.0, 0.0]",
            "outside the domain",
        ),
        (
            "translate = { amplitude = [0.02, 0.0, 0.0], period = 1.0 }",
            "rotate = { axis = [0.0, 0.0, 0.0], center = [0.0, 0.0, 0.0], amplitude = 5.0, period = 1.0 }",
            "rotate.axis",
        ),
        (
            "translate = { amplitude = [0.02, 0.0, 0.0], period = 1.0 }",
            "translate = { amplitude = [0.02, 0.0, 0.0], period = 1.0, speed = 2.0 }",
            "speed",
        ),
    ] {
        let text = base.replace(from, to);
        assert_ne!(text, base, "{from} not in the scene");
        check(&text, says);
    }
    // A force probe may name a moving obstacle: it reads the faces where they stand
    // (`tests/probes.rs`).
    let probed = base.replace(
        "[physics]",
        "[[probe]]\nname = \"F\"\nkind = \"force\"\nobstacle = \"paddle\"\n[physics]",
    );
    assert_ne!(probed, base);
    assert!(Scene::from_toml(&probed, "tank").is_ok_and(|s| s.validate("tank").is_ok()));
    // A moving domain, its obstacle moving in it; no open faces or flows with it.
    let tank = base.replace(
        "[[fluid]]",
        "[domain.motion]\ntranslate = { amplitude = [0.01, 0.0, 0.0], period = 0.4 }\n[[fluid]]",
    );
    assert_ne!(tank, base);
    assert!(Scene::from_toml(&tank, "tank").is_ok_and(|s| s.validate("tank").is_ok()));
    let still = tank.replace(
        "[obstacle.motion]\ntranslate = { amplitude = [0.02, 0.0, 0.0], period = 1.0 }\n",
        "",
    );
    assert_ne!(still, tank);
    assert!(Scene::from_toml(&still, "tank").is_ok_and(|s| s.validate("tank").is_ok()));
    // It may turn too.
    let pitching = still.replace("period = 0.4 }", "period = 0.4 }\nrotate = { axis = [0.0, 0.0, 1.0], center = [0.0, 0.0, 0.0], amplitude = 5.0, period = 1.0 }");
    assert_ne!(pitching, still);
    assert!(Scene::from_toml(&pitching, "tank").is_ok_and(|s| s.validate("tank").is_ok()));
    check(
        &still.replace("[domain.motion]", "open = [\"+x\"]\n[domain.motion]"),
        "open faces",
    );
    check(
        &still
            .replace("cycles", "x")
            .replace("period = 0.4 }", "period = 0.4 }\ncycles = -1.0"),
        "cycles = -1",
    );
}

/// The scene `text` is refused with a message containing `says`.
fn check(text: &str, says: &str) {
    let err = match Scene::from_toml(text, "bad motion") {
        Ok(s) => s
            .validate("bad motion")
            .map(|_| String::new())
            .unwrap_or_else(|e| e.to_string()),
        Err(e) => e.to_string(),
    };
    assert!(err.contains(says), "expected {says:?} in: {err}");
}

/// Sloshing: a tank 0.4 m long holding 0.1 m of water is moved one sine cycle sideways (1 cm,
/// 0.4 s) and then held still; it rings at its first mode, ω² = g k tanh(k h) with k = π/L
/// (T₁ = 0.884 s). The period of a damped sine fitted to the difference of the end walls'
/// gauges over [0.5, 4] s is within 3 % of T₁, and nothing leaves the moving tank. On both
/// paths.
#[test]
fn a_tank_rings_at_its_first_sloshing_mode() {
    let text = r#"
name = "slosh"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.25, 0.04]
[domain.motion]
translate = { amplitude = [0.01, 0.0, 0.0], period = 0.4 }
cycles = 1.0
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.1, 0.04]
[physics]
particle_radius = 0.005
[time]
end = 4.0
[output]
fps = 10
formats = []
probe_dt = 0.01
[[probe]]
name = "left"
kind = "height"
at = [0.02, 0.0, 0.02]
[[probe]]
name = "right"
kind = "height"
at = [0.38, 0.0, 0.02]
"#;
    for backend in backends() {
        slosh_period(text, backend);
    }
}

fn slosh_period(text: &str, backend: &str) {
    let case = common::Case::new("motion-slosh", text);
    let (out, _) = case.run_on(backend, "out", &[]);
    let summary = common::summary(&out);
    let csv = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    let pts: Vec<(f64, f64)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[0], v[1] - v[2])
        })
        .filter(|p| p.0 >= 0.5)
        .collect();
    // Least squares of y ≈ e^{−a t} (s sin ωt + c cos ωt) + m over a grid of (T, a).
    let mut best = (f64::INFINITY, 0.0, 0.0);
    for i in 0..=400 {
        let period = 0.7 + 0.001 * i as f64;
        let w = 2.0 * std::f64::consts::PI / period;
        for j in 0..=30 {
            let decay = 0.05 * j as f64;
            let (_, res) = least_squares(&pts, |t| {
                let e = (-decay * t).exp();
                [e * (w * t).sin(), e * (w * t).cos(), 1.0]
            });
            if res < best.0 {
                best = (res, period, decay);
            }
        }
    }
    let (l, h) = (0.4f64, 0.1f64);
    let k = std::f64::consts::PI / l;
    let t1 = 2.0 * std::f64::consts::PI / (9.81 * k * (k * h).tanh()).sqrt();
    eprintln!(
        "{backend} path, slosh: period {:.4} s against T₁ = {t1:.4} s ({:+.3}), decay {:.2} /s; {} put back",
        best.1,
        best.1 / t1 - 1.0,
        best.2,
        summary.escaped_particles
    );
    assert!(
        (best.1 / t1 - 1.0).abs() < 0.03,
        "rings at {} s, T₁ = {t1}",
        best.1
    );
    assert_eq!(
        summary.escaped_particles, 0,
        "particles left the moving tank"
    );
}

/// A keyframed paddle (`path = "stroke.csv"`, a triangle stroke of 2 cm each way in 1 s, read
/// relative to the scene file): nothing enters it after any step, none is put back, and the
/// water moves; a path whose times do not increase is refused naming its line.
#[test]
fn a_keyframed_paddle_holds_its_fluid() {
    let text = wave_tank(0.02, 1.0, 1.0).replace(
        "translate = { amplitude = [0.02, 0.0, 0.0], period = 1.0 }",
        "path = \"stroke.csv\"",
    );
    let case = common::Case::new("motion-path", &text);
    std::fs::write(
        case.at("stroke.csv"),
        "t,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n0.25,0.02,0,0,0,0,0\n0.75,-0.02,0,0,0,0,0\n1.0,0,0,0,0,0,0\n",
    )
    .unwrap();
    let sc = Scene::from_file(&case.scene).unwrap();
    let m = sc.obstacle[0].motion.clone().unwrap();
    assert_eq!(m.keyframes.len(), 4);
    let (mut s, params) = solver(&sc, false).unwrap();
    let (lo, hi) = (
        Vec3::from_array(sc.obstacle[0].min.map(|x| x as f32)),
        Vec3::from_array(sc.obstacle[0].max.map(|x| x as f32)),
    );
    let (mut worst, mut escaped, mut vmax) = (0.0f32, 0, 0.0f64);
    while s.time() < sc.time.end - 1e-9 {
        let st = s.step(sc.time.end - s.time()).unwrap();
        escaped += st.escaped;
        vmax = vmax.max(st.max_speed);
        let pose = m.pose(s.time());
        for x in &s.snapshot().unwrap().positions {
            let y = pose.to_body(*x);
            let depth = (0..3)
                .map(|a| (y[a] - lo[a]).min(hi[a] - y[a]))
                .fold(f32::INFINITY, f32::min);
            worst = worst.max(depth);
        }
    }
    let d = params.spacing();
    eprintln!(
        "keyframed paddle: deepest inside {:.4} d, {escaped} put back, fastest {vmax:.3} m/s",
        worst / d
    );
    assert!(worst < 0.01 * d && escaped == 0 && vmax > 0.05);
    std::fs::write(
        case.at("stroke.csv"),
        "0,0,0,0,0,0,0\n0.5,0.01,0,0,0,0,0\n0.5,0,0,0,0,0,0\n",
    )
    .unwrap();
    let err = Scene::from_file(&case.scene).unwrap_err().to_string();
    assert!(err.contains("line 3: times must increase"), "{err}");
}

/// A run split while a keyframed paddle moves, and one split while the tank itself moves,
/// each resumed, end with the bytes of runs made in one go: the poses are functions of time,
/// and the checkpoint's scene finds the path again.
#[test]
fn moving_runs_resume_exactly() {
    let paddle = wave_tank(0.02, 1.0, 0.6)
        .replace(
            "translate = { amplitude = [0.02, 0.0, 0.0], period = 1.0 }",
            "path = \"stroke.csv\"",
        )
        .replace("formats = []", "formats = [\"ply\"]");
    let tank = "name = \"tank\"\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [0.3, 0.2, 0.04]\n\
        [domain.motion]\ntranslate = { amplitude = [0.01, 0.0, 0.0], period = 0.4 }\n\
        [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.3, 0.08, 0.04]\n[physics]\n\
        particle_radius = 0.005\n[time]\nend = 0.6\n[output]\nfps = 10\n";
    for (name, text) in [
        ("motion-resume-path", paddle.as_str()),
        ("motion-resume-tank", tank),
    ] {
        let case = common::Case::new(name, text);
        std::fs::write(
            case.at("stroke.csv"),
            "0,0,0,0,0,0,0\n0.2,0.02,0,0,0,0,0\n0.6,-0.02,0,0,0,0,0\n",
        )
        .unwrap();
        let (whole, _) = case.run("whole", &[]);
        let (part, _) = case.run("part", &["--end-time", "0.25"]);
        let (ok, stderr) = common::outcome(common::resume_command(
            &part,
            "cpu",
            &["--quiet", "--end-time", "0.6"],
        ));
        assert!(ok, "{name}: {stderr}");
        for f in ["frames/frame_00006.ply", "stats.csv"] {
            assert!(
                std::fs::read(whole.join(f)).unwrap() == std::fs::read(part.join(f)).unwrap(),
                "{name}: {f} differs after the resume"
            );
        }
    }
}

/// A tank 0.3 m long holding 8 cm of water, turned 6° about the middle of its floor over a
/// second (a quarter period of a 4 s swing, `cycles = 0.25`) and then held there.
const TILTED: &str = r#"
name = "tilted"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.2, 0.04]
[domain.motion]
rotate = { axis = [0.0, 0.0, 1.0], center = [0.15, 0.0, 0.02], amplitude = 6.0, period = 4.0 }
cycles = 0.25
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.08, 0.04]
[physics]
particle_radius = 0.005
[time]
end = 3.0
"#;

/// The water of `TILTED` stands level in the world, not in its tank. Averaged over [2, 3] s
/// (its first mode rings at 0.55 s), the top particles at the two ends (world x within 4 cm of
/// 0.04 and 0.26 m) stand within 0.25 d of each other, where water turned with its tank would
/// differ by 0.22 tan 6° = 2.3 d, and each at the level the volume gives, h cos θ less the half
/// spacing a top particle sits below the surface, within 0.5 d. No particle leaves the turning
/// tank: none put back, none outside it in its frame by 0.01 d after any step. At the default
/// settings (inviscid), on both paths.
#[test]
fn a_tilted_tank_keeps_its_water_level() {
    let sc = scene(TILTED);
    let motion = sc.domain.motion.clone().unwrap();
    for backend in backends() {
        let (mut s, params) = solver(&sc, backend == "gpu").unwrap();
        let d = params.spacing();
        let (lo, hi) = (params.domain_min.truncate(), params.domain_max.truncate());
        let (mut outside, mut escaped) = (0.0f32, 0u32);
        let (mut ends, mut samples) = ([0.0f64; 2], 0);
        while s.time() < 3.0 - 1e-9 {
            escaped += s.step(3.0 - s.time()).unwrap().escaped;
            let snap = s.snapshot().unwrap();
            let pose = motion.pose(s.time());
            for x in &snap.positions {
                let xl = pose.to_body(*x);
                outside = outside.max((lo - xl).max(xl - hi).max_element());
            }
            if s.time() >= 2.0 {
                for (k, centre) in [0.04f32, 0.26].into_iter().enumerate() {
                    let mut tops: Vec<f32> = snap
                        .positions
                        .iter()
                        .filter(|x| (x.x - centre).abs() < 0.04)
                        .map(|x| x.y)
                        .collect();
                    tops.sort_by(|a, b| b.total_cmp(a));
                    // The highest half of the 32 a layer holds over the 8 cm.
                    let top = &tops[..16];
                    ends[k] += top.iter().map(|&y| y as f64).sum::<f64>() / top.len() as f64;
                }
                samples += 1;
            }
        }
        let [left, right] = ends.map(|e| e / samples as f64);
        let level = 0.08 * 6f64.to_radians().cos() - 0.5 * d as f64;
        eprintln!(
            "{backend} path, tilted tank: the ends' top particles at {left:.4} / {right:.4} m \
             ({:+.3} d apart; turned with the tank 2.3 d), the volume's level {level:.4} m; \
             farthest outside {:.4} d, {escaped} put back",
            (right - left) / d as f64,
            outside / d
        );
        assert!(
            (right - left).abs() < 0.25 * d as f64,
            "{backend}: the surface is not level: {left} against {right}"
        );
        for end in [left, right] {
            assert!(
                (end - level).abs() < 0.5 * d as f64,
                "{backend}: the surface stands at {end}, the volume's level {level}"
            );
        }
        assert!(
            outside < 0.01 * d,
            "{backend}: a particle {outside} m outside"
        );
        assert_eq!(escaped, 0, "{backend}: particles put back");
    }
}
