//! The WCSPH baseline's own physics: a column at rest compressed as its state equation says,
//! and pressure travelling at its speed of sound. `--nocapture` prints the figures.

mod common;

use common::{run_to, scene, solver};

/// A 0.3 m column, 8 × 4 particles across, with the linear state equation p = c² (ρ − ρ0) at
/// c = 20 m/s, released from ρ0 everywhere (so with no pressure at first).
fn column(viscosity: f64, end: f64) -> wgsph::Scene {
    scene(&format!(
        r#"
name = "wcsph-column"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.08, 0.4, 0.04]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.08, 0.3, 0.04]
[physics]
particle_radius = 0.005
viscosity = {viscosity}
[solver]
method = "wcsph"
equation = "linear"
speed_of_sound = 20.0
[time]
end = {end}
"#
    ))
}

/// Mean (density, pressure) of the particles whose centre lies in [y0, y1).
fn layer(s: &wgsph::Snapshot, y0: f32, y1: f32) -> (f64, f64) {
    let (mut rho, mut p, mut n) = (0.0, 0.0, 0);
    for ((x, r), q) in s.positions.iter().zip(&s.densities).zip(&s.pressures) {
        if x.y >= y0 && x.y < y1 {
            rho += *r as f64;
            p += *q as f64;
            n += 1;
        }
    }
    (rho / n as f64, p / n as f64)
}

/// At rest (ν = 0.01 damps the column's sound, 1 s) each layer is compressed by
/// g (H − y)/c², which p = c² (ρ − ρ0) turns into ρ0 g (H − y): the layers between a quarter
/// and three quarters of the depth (away from the floor's and the surface's kernel
/// deficiencies) within 5 % of it, and the fastest particle below 1 cm/s.
fn at_rest(gpu: bool) {
    let sc = column(0.01, 1.0);
    let Some((mut s, params)) = solver(&sc, gpu) else {
        return;
    };
    let stats = run_to(s.as_mut(), sc.time.end);
    let snap = s.snapshot().unwrap();
    let (g, c, rho0, d) = (
        9.81f64,
        20.0f64,
        params.rest_density as f64,
        params.spacing() as f64,
    );
    let top = snap.positions.iter().map(|x| x.y).fold(0.0f32, f32::max) as f64 + 0.5 * d;
    let vmax = stats.last().unwrap().max_speed;
    let mut worst = 0.0f64;
    for k in 8..22 {
        let (y0, y1) = (k as f64 * d, (k + 1) as f64 * d);
        let (rho, p) = layer(&snap, y0 as f32, y1 as f32);
        let y = 0.5 * (y0 + y1);
        let expected = g * (top - y) / (c * c);
        let compression = rho / rho0 - 1.0;
        worst = worst.max((compression / expected - 1.0).abs());
        if k % 4 == 0 {
            eprintln!(
                "  y = {y:.3} m: (ρ − ρ0)/ρ0 = {compression:.3e}, g (H − y)/c² = {expected:.3e}; p = {:.1} Pa, ρ0 g (H − y) = {:.1}",
                p,
                rho0 * g * (top - y)
            );
        }
    }
    eprintln!(
        "{}: {} steps, surface {top:.4} m, worst layer {worst:.3} off g (H − y)/c², fastest particle {:.2e} m/s",
        if gpu { "GPU" } else { "CPU" },
        stats.len(),
        vmax
    );
    assert!(
        worst < 0.05,
        "layers {worst} off the state equation's compression"
    );
    assert!(vmax < 0.01, "the column moves at {vmax} m/s");
}

#[test]
fn a_wcsph_column_at_rest_is_compressed_as_its_state_equation_says_on_the_cpu() {
    at_rest(false);
}

#[test]
fn a_wcsph_column_at_rest_is_compressed_as_its_state_equation_says_on_the_gpu() {
    at_rest(true);
}

/// Released with no pressure, the column falls onto the floor and the floor's pressure rises
/// through it as a wave at c: the time the layers at 5 and 20 cm first reach 0.05 ρ0 g H
/// differs by (0.15 m)/c = 7.5 ms, within 15 % (each arrival is found to one step, 0.2 ms,
/// and the front spreads over a few spacings).
fn sound(gpu: bool) {
    let sc = column(0.0, 0.03);
    let Some((mut s, _)) = solver(&sc, gpu) else {
        return;
    };
    let threshold = 0.05 * 1000.0 * 9.81 * 0.3;
    let (mut low, mut high) = (None, None);
    while s.time() < sc.time.end - 1e-9 {
        s.step(sc.time.end - s.time()).unwrap();
        let snap = s.snapshot().unwrap();
        let t = s.time();
        if low.is_none() && layer(&snap, 0.045, 0.055).1 > threshold {
            low = Some(t);
        }
        if high.is_none() && layer(&snap, 0.195, 0.205).1 > threshold {
            high = Some(t);
        }
    }
    let (low, high) = (
        low.expect("no pressure at 5 cm"),
        high.expect("no pressure at 20 cm"),
    );
    let speed = 0.15 / (high - low);
    eprintln!(
        "{}: arrivals at 5 cm {low:.4} s, at 20 cm {high:.4} s: {speed:.1} m/s against c = 20",
        if gpu { "GPU" } else { "CPU" }
    );
    assert!(
        (speed / 20.0 - 1.0).abs() < 0.15,
        "the pressure travels at {speed} m/s"
    );
}

#[test]
fn pressure_travels_up_a_wcsph_column_at_its_speed_of_sound_on_the_cpu() {
    sound(false);
}

#[test]
fn pressure_travels_up_a_wcsph_column_at_its_speed_of_sound_on_the_gpu() {
    sound(true);
}
