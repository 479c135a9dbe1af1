//! Moving obstacles and a moving domain on the GPU path: side by side with the CPU path step
//! for step (the same Δt every step, positions within 10⁻³ d: bit-identical for boxes and the
//! domain where the driver rounds like the CPU), two GPU runs and a restored one
//! bit-identical, nothing inside a moving box or sphere after any GPU step and nothing put
//! back. `cargo test --release --test motion_gpu -- --nocapture` prints the figures.

mod common;

use std::path::Path;

use common::{max_difference, scene};
use glam::Vec3;
use wgsph::{Scene, Solver};

/// A tank moved one sine cycle sideways, then held (the sloshing test's).
const SLOSH: &str = r#"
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
viscosity = 0.001
[time]
end = 1.0
"#;

/// A tank pitching ±4° about the middle of its floor while it surges ±1 cm, with a baffle on
/// its floor riding with it.
const PITCH: &str = r#"
name = "pitch"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.2, 0.04]
[domain.motion]
translate = { amplitude = [0.01, 0.0, 0.0], period = 0.5 }
rotate = { axis = [0.0, 0.0, 1.0], center = [0.15, 0.0, 0.02], amplitude = 4.0, period = 0.6 }
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.08, 0.04]
[[obstacle]]
name = "baffle"
min = [0.14, 0.0, 0.0]
max = [0.16, 0.05, 0.04]
[physics]
particle_radius = 0.005
[time]
end = 1.0
"#;

/// A sphere (mesh) stirred through a pool on a swing about its own axis and a stroke, at a
/// fixed Δt: a mesh's field rounds differently on the device even standing still
/// (`tests/meshes.rs`), so the adaptive steps of the two paths would part.
fn stirred_sphere(dir: &Path) -> Scene {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes");
    std::fs::copy(assets.join("sphere.obj"), dir.join("sphere.obj")).unwrap();
    let text = r#"
name = "stirred-sphere"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.25, 0.1]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.1, 0.1]
[[obstacle]]
name = "ball"
mesh = "sphere.obj"
scale = 0.03
translate = [0.2, 0.06, 0.05]
[obstacle.motion]
translate = { amplitude = [0.04, 0.0, 0.0], period = 0.5 }
rotate = { axis = [0.0, 0.0, 1.0], center = [0.2, 0.06, 0.05], amplitude = 20.0, period = 0.5 }
[physics]
particle_radius = 0.005
[time]
end = 1.0
dt = 0.002
"#;
    let path = common::write_scene(dir, text);
    Scene::from_file(&path).unwrap()
}

/// The paddle and the flap moving in a tank that pitches ±3° about its floor's middle: their
/// poses composed with the tank's (`Motion::frame`).
fn in_a_pitching_tank() -> Scene {
    let text = common::PADDLE_AND_FLAP
        .replace("name = \"paddle-and-flap\"", "name = \"paddle-and-flap-in-a-pitching-tank\"")
        .replace(
            "[[fluid]]",
            "[domain.motion]\nrotate = { axis = [0.0, 0.0, 1.0], center = [0.4, 0.0, 0.02], amplitude = 3.0, period = 1.0 }\n[[fluid]]",
        );
    assert_ne!(text, common::PADDLE_AND_FLAP);
    scene(&text)
}

/// The scenes, and how long each runs side by side.
fn cases() -> Vec<(Scene, f64)> {
    let dir = common::temp_dir("motion-gpu-sphere");
    vec![
        (scene(common::PADDLE_AND_FLAP), 0.3),
        (in_a_pitching_tank(), 0.3),
        (scene(SLOSH), 0.5),
        (scene(PITCH), 0.5),
        (stirred_sphere(&dir), 0.3),
    ]
}

#[test]
fn cpu_and_gpu_agree_with_moving_walls() {
    for (sc, end) in cases() {
        let (sampled, params) = common::sampled_params(&sc);
        let Some((mut cpu, mut gpu)) = common::both_on(&sc, &sampled, params) else {
            return;
        };
        let d = params.spacing();
        let (mut apart, mut first_apart, mut steps) = (0.0f32, None, 0u64);
        while cpu.time() < end - 1e-9 {
            let (a, b) = (
                cpu.step(end - cpu.time()).unwrap(),
                gpu.step(end - gpu.time()).unwrap(),
            );
            steps += 1;
            assert_eq!(
                (a.dt, a.escaped, b.escaped),
                (b.dt, 0, 0),
                "{}, step {steps}",
                sc.name
            );
            let (c, g) = (cpu.snapshot().unwrap(), gpu.snapshot().unwrap());
            let now = max_difference(&c.positions, &g.positions) / d;
            if now > 0.0 && first_apart.is_none() {
                first_apart = Some(steps);
            }
            apart = apart.max(now);
        }
        eprintln!(
            "{}: CPU and GPU side by side to {end} s, {steps} steps: at most {apart:.2e} d apart (first apart at step {first_apart:?})",
            sc.name
        );
        assert!(apart <= 1e-3, "{}: CPU and GPU {apart} d apart", sc.name);
    }
}

/// Two GPU runs of each scene end with the same bytes, and after every step no particle lies
/// inside a moving box (a baffle riding with its tank too) or sphere or outside the moving tank
/// (in its own frame, by more than a hundredth of a spacing).
#[test]
fn the_gpu_path_moves_walls_deterministically_and_nothing_enters_them() {
    if common::gpu().is_none() {
        return;
    }
    for (sc, end) in cases() {
        let run = || {
            let (mut s, params) = common::solver(&sc, true).unwrap();
            let d = params.spacing();
            let mut worst = 0.0f32;
            while s.time() < end - 1e-9 {
                s.step(end - s.time()).unwrap();
                let snap = s.snapshot().unwrap();
                worst = worst.max(deepest_inside(&sc, s.time(), &snap.positions) / d);
            }
            (s.snapshot().unwrap(), worst)
        };
        let ((a, worst), (b, _)) = (run(), run());
        eprintln!(
            "{}: GPU to {end} s, deepest inside a moving body {worst:.4} d",
            sc.name
        );
        assert!(
            a.positions == b.positions
                && a.velocities == b.velocities
                && a.pressures == b.pressures,
            "{}: two GPU runs differ",
            sc.name
        );
        assert!(worst < 0.01, "{}: a particle is {worst} d inside", sc.name);
    }
}

/// How deep the deepest of `positions` lies inside a moving obstacle at `time` (m): a box's
/// nearest face, or 0.99 of the sphere's radius less the distance from its centre (its mesh
/// lies within 0.2 % of r inside the sphere); or how far outside a moving domain, in its frame.
fn deepest_inside(sc: &Scene, time: f64, positions: &[Vec3]) -> f32 {
    let mut worst = 0.0f32;
    if let Some(m) = &sc.domain.motion {
        let pose = m.pose(time);
        let (lo, hi) = (
            sc.domain.min.map(|v| v as f32),
            sc.domain.max.map(|v| v as f32),
        );
        for x in positions {
            let y = pose.to_body(*x);
            for a in 0..3 {
                worst = worst.max(lo[a] - y[a]).max(y[a] - hi[a]);
            }
        }
    }
    for o in &sc.obstacle {
        let Some(m) = sc.obstacle_motion(o) else {
            continue;
        };
        let pose = m.pose(time);
        for x in positions {
            let y = pose.to_body(*x);
            let depth = if o.mesh.is_some() {
                let c = Vec3::from_array(o.translate.map(|v| v as f32));
                0.03 * 0.99 - (y - c).length()
            } else {
                let (lo, hi) = (o.min.map(|v| v as f32), o.max.map(|v| v as f32));
                (0..3)
                    .map(|a| (y[a] - lo[a]).min(hi[a] - y[a]))
                    .fold(f32::INFINITY, f32::min)
            };
            worst = worst.max(depth);
        }
    }
    worst
}

/// A GPU run of each moving scene saved halfway and restored into a new solver goes on with
/// the same steps and ends with the bytes of the run that was not stopped.
#[test]
fn a_restored_gpu_run_with_moving_walls_continues_bit_for_bit() {
    if common::gpu().is_none() {
        return;
    }
    for (sc, end) in cases() {
        let (mut first, _) = common::solver(&sc, true).unwrap();
        while first.time() < 0.5 * end - 1e-9 {
            first.step(0.5 * end - first.time()).unwrap();
        }
        let saved = first.state().unwrap();
        let (mut second, _) = common::solver(&sc, true).unwrap();
        second.restore(&saved).unwrap();
        while first.time() < end - 1e-9 {
            let (a, b) = (
                first.step(end - first.time()).unwrap(),
                second.step(end - second.time()).unwrap(),
            );
            assert_eq!((a.dt, a.iterations), (b.dt, b.iterations), "{}", sc.name);
        }
        let bytes = |s: &wgsph::Snapshot| wgsph::export::ply::encode(s);
        assert!(
            bytes(&first.snapshot().unwrap()) == bytes(&second.snapshot().unwrap()),
            "{}: the restored run differs",
            sc.name
        );
    }
}
