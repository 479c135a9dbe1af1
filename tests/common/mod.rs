//! Helpers shared by the integration tests.
#![allow(dead_code)]

use wgsph::cpu::CpuIisph;
use wgsph::sampling::sample;
use wgsph::{Params, Scene};

/// Parses a scene from TOML text (panics on invalid test input).
pub fn scene(text: &str) -> Scene {
    Scene::from_toml(text, "test scene").expect("test scene is valid")
}

/// A scene's particles and the params for them.
pub fn sampled_params(scene: &Scene) -> (wgsph::sampling::Sampled, Params) {
    let sampled = sample(scene);
    let params = Params::new(
        scene,
        sampled.fluid_positions.len(),
        sampled.boundary_positions.len(),
    );
    (sampled, params)
}

/// The CPU solver for a scene, together with its params.
pub fn cpu_solver(scene: &Scene) -> (CpuIisph, Params) {
    let (sampled, params) = sampled_params(scene);
    (
        CpuIisph::new(params, wgsph::step_rules::StepRules::of(&scene), &sampled),
        params,
    )
}

/// The largest distance between corresponding vectors of two lists.
pub fn max_difference(a: &[glam::Vec3], b: &[glam::Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (*p - *q).length())
        .fold(0.0f32, f32::max)
}

/// A GPU context for the parity tests, or `None` (with a message) where the machine has no
/// adapter. With `WGSPH_REQUIRE_GPU=1` (as CI sets) a missing adapter is a failure instead.
pub fn gpu() -> Option<wgsph::gpu::GpuContext> {
    let required = std::env::var("WGSPH_REQUIRE_GPU").is_ok_and(|v| v == "1");
    match wgsph::gpu::GpuContext::new() {
        Ok(Some(ctx)) => {
            eprintln!("GPU adapter: {}", ctx.info);
            Some(ctx)
        }
        Ok(None) if required => {
            panic!("WGSPH_REQUIRE_GPU=1 but no GPU adapter exists (install mesa-vulkan-drivers)")
        }
        Err(e) if required => panic!("WGSPH_REQUIRE_GPU=1 but the GPU failed: {e}"),
        Ok(None) => {
            eprintln!("skipped: no GPU adapter (set WGSPH_REQUIRE_GPU=1 to make this a failure)");
            None
        }
        Err(e) => {
            eprintln!("skipped: the GPU failed: {e}");
            None
        }
    }
}

/// Scene, sampled particles and params, with positions jittered by up to `jitter` spacings
/// and velocities up to `speed` m/s from a fixed hash, so a sort and every sum see an
/// irregular field (identical input for both paths).
pub fn disordered(scene: &Scene, jitter: f32, speed: f32) -> (wgsph::sampling::Sampled, Params) {
    let mut sampled = sample(scene);
    let d = 2.0 * scene.physics.particle_radius as f32;
    let hash = |k: u32, salt: u32| -> f32 {
        let mut h = k.wrapping_mul(0x9E37_79B9) ^ salt.wrapping_mul(0x85EB_CA6B);
        h ^= h >> 15;
        h = h.wrapping_mul(0x2C1B_3C6D);
        h ^= h >> 12;
        (h as f32 / u32::MAX as f32) * 2.0 - 1.0
    };
    for (k, (x, v)) in sampled
        .fluid_positions
        .iter_mut()
        .zip(sampled.fluid_velocities.iter_mut())
        .enumerate()
    {
        let k = k as u32;
        *x += glam::Vec3::new(hash(k, 1), hash(k, 2), hash(k, 3)) * (jitter * d);
        *v += glam::Vec3::new(hash(k, 4), hash(k, 5), hash(k, 6)) * speed;
    }
    let params = Params::new(
        scene,
        sampled.fluid_positions.len(),
        sampled.boundary_positions.len(),
    );
    (sampled, params)
}

/// The `wgsph` binary built with the tests.
pub fn wgsph() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_wgsph"))
}

/// A fresh, empty folder `wgsph-NAME-PID` in the system's temporary folder.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("wgsph-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `text` as `DIR/scene.toml` and returns its path.
pub fn write_scene(dir: &std::path::Path, text: &str) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs `wgsph ARGS`, asserts it succeeded and returns its stderr.
pub fn run_ok(args: &[&str]) -> String {
    let o = wgsph().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "wgsph {args:?}: {stderr}");
    stderr
}

/// Every file under `dir`, recursively.
pub fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// Asserts that no half-written (`.tmp`) file is left under `dir`.
pub fn no_temp_files(dir: &std::path::Path) {
    for e in walk(dir) {
        assert!(
            !e.to_string_lossy().ends_with(".tmp"),
            "half-written file left: {}",
            e.display()
        );
    }
}

/// A still column in a tank that fits it sideways: `across` × `across` particles wide and
/// `layers` deep at r = 5 mm, 5 cm of air above, viscosity ν, `end` seconds, every solver and
/// time setting at its default.
pub fn column_scene(across: usize, layers: usize, viscosity: f64, end: f64) -> Scene {
    let d = 0.01;
    let (h, w) = (layers as f64 * d, across as f64 * d);
    scene(&format!(
        r#"
name = "column"
[domain]
min = [0.0, 0.0, 0.0]
max = [{w}, {top}, {w}]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [{w}, {h}, {w}]
[physics]
particle_radius = 0.005
viscosity = {viscosity}
[time]
end = {end}
"#,
        top = h + 0.05
    ))
}

/// A small tank with a fluid block in its corner, for the CLI and export tests: 90 particles,
/// 0.1 s, 50 fps, PLY, VTK and PNG frames of 320 × 180.
pub const TINY: &str = r#"
name = "tiny"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.12, 0.03]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.08, 0.03]
[physics]
particle_radius = 0.005
[time]
end = 0.1
[output]
fps = 50
formats = ["ply", "vtk", "png"]
[render]
width = 320
height = 180
"#;

/// A block thrown at 3 m/s at an obstacle that stands off the floor (so the fluid meets its
/// face, its top and bottom faces and its edges), 1,200 particles at r = 5 mm, with `time` as
/// the `[time]` section's body; and the obstacle's box.
pub fn obstacle_impact_scene(time: &str) -> (String, glam::Vec3, glam::Vec3) {
    (
        format!(
            r#"
name = "obstacle-impact"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.5, 0.3, 0.04]
[[fluid]]
min = [0.05, 0.04, 0.0]
max = [0.15, 0.16, 0.04]
velocity = [3.0, 0.5, 0.0]
[[obstacle]]
min = [0.25, 0.06, 0.0]
max = [0.32, 0.12, 0.04]
[physics]
particle_radius = 0.005
[time]
{time}
"#
        ),
        glam::Vec3::new(0.25, 0.06, 0.0),
        glam::Vec3::new(0.32, 0.12, 0.04),
    )
}
