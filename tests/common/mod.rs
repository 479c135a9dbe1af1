//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use wgsph::cpu::CpuIisph;
use wgsph::gpu::shaders::KernelOptions;
use wgsph::gpu::GpuIisph;
use wgsph::sampling::{sample, Sampled};
use wgsph::step_rules::StepRules;
use wgsph::{Params, Scene, Solver};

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
    (cpu_on(scene, &sampled, params), params)
}

/// The CPU solver of `scene`'s settings on the particles `sampled`.
pub fn cpu_on(scene: &Scene, sampled: &Sampled, params: Params) -> CpuIisph {
    CpuIisph::new(params, StepRules::of(scene), sampled)
}

/// The GPU solver of `scene`'s settings on the particles `sampled` with the kernels'
/// `options`, or `None` without an adapter (see `gpu`).
pub fn gpu_on(
    scene: &Scene,
    sampled: &Sampled,
    params: Params,
    options: KernelOptions,
) -> Option<GpuIisph> {
    let ctx = gpu()?;
    Some(GpuIisph::with_options(ctx, params, StepRules::of(scene), sampled, options).unwrap())
}

/// Both paths on the same particles, or `None` without an adapter.
pub fn both_on(scene: &Scene, sampled: &Sampled, params: Params) -> Option<(CpuIisph, GpuIisph)> {
    let gpu = gpu_on(scene, sampled, params, KernelOptions::default())?;
    Some((cpu_on(scene, sampled, params), gpu))
}

/// A scene's solver on the GPU path (`None` without an adapter) or the CPU path, with its
/// params.
pub fn solver(scene: &Scene, on_gpu: bool) -> Option<(Box<dyn Solver>, Params)> {
    let (sampled, params) = sampled_params(scene);
    let solver: Box<dyn Solver> = if on_gpu {
        Box::new(gpu_on(scene, &sampled, params, KernelOptions::default())?)
    } else {
        Box::new(cpu_on(scene, &sampled, params))
    };
    Some((solver, params))
}

/// Steps `solver` to `end` (s), each step bounded by what is left; returns every step's
/// statistics.
pub fn run_to(solver: &mut dyn Solver, end: f64) -> Vec<wgsph::StepStats> {
    let mut stats = Vec::new();
    while solver.time() < end - 1e-9 {
        stats.push(solver.step(end - solver.time()).unwrap());
    }
    stats
}

/// The text of a box tank at r = 5 mm named "tank": `domain` its upper corner (the lower is the
/// origin), one fluid block from `fluid[0]` to `fluid[1]`, and `physics` the rest of the
/// `[physics]` section and any sections after it (TOML).
pub fn tank(domain: [f64; 3], fluid: [[f64; 3]; 2], physics: &str) -> String {
    let [lo, hi] = fluid;
    format!(
        "name = \"tank\"\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = {domain:?}\n\
         [[fluid]]\nmin = {lo:?}\nmax = {hi:?}\n[physics]\nparticle_radius = 0.005\n{physics}\n"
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

/// A test's own folder holding its scene as `scene.toml`; removed when dropped.
pub struct Case {
    pub dir: PathBuf,
    pub scene: PathBuf,
}

impl Case {
    pub fn new(name: &str, text: &str) -> Case {
        let dir = temp_dir(name);
        let scene = write_scene(&dir, text);
        Case { dir, scene }
    }

    /// `DIR/name`.
    pub fn at(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The command `wgsph run SCENE --out DIR/out --backend BACKEND ARGS…`.
    pub fn command(&self, out: &str, backend: &str, args: &[&str]) -> std::process::Command {
        let mut c = wgsph();
        c.args(["run", self.scene.to_str().unwrap(), "--out"])
            .arg(self.at(out))
            .args(["--backend", backend])
            .args(args);
        c
    }

    /// Runs the scene on the CPU path into `DIR/out`, quietly, with `args`; asserts that it
    /// succeeded and returns the output folder and stderr.
    pub fn run(&self, out: &str, args: &[&str]) -> (PathBuf, String) {
        self.run_on("cpu", out, args)
    }

    /// The same on `backend`.
    pub fn run_on(&self, backend: &str, out: &str, args: &[&str]) -> (PathBuf, String) {
        let o = self
            .command(out, backend, &[&["--quiet"], args].concat())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "wgsph run {out} {args:?}: {stderr}");
        (self.at(out), stderr)
    }
}

impl Drop for Case {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// `wgsph run --resume DIR --backend BACKEND ARGS…`.
pub fn resume_command(dir: &Path, backend: &str, args: &[&str]) -> std::process::Command {
    let mut c = wgsph();
    c.args(["run", "--resume"])
        .arg(dir)
        .args(["--backend", backend])
        .args(args);
    c
}

/// (success, stderr) of a command.
pub fn outcome(mut command: std::process::Command) -> (bool, String) {
    let o = command.output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A run's `summary.json`.
pub fn summary(out: &Path) -> wgsph::export::stats::Summary {
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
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
pub const TINY: &str = include_str!("../scenes/tiny.toml");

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

/// Kinetic plus potential energy of a state (J), the potential from the origin.
pub fn energy(s: &wgsph::Snapshot, p: &Params) -> f64 {
    let m = p.particle_mass as f64;
    let g = p.gravity();
    s.positions
        .iter()
        .zip(&s.velocities)
        .map(|(x, v)| 0.5 * m * v.length_squared() as f64 - m * g.dot(*x) as f64)
        .sum()
}

/// Whether the test interpreter (`WGSPH_PYTHON`, default `python3`) has the third-party
/// readers (meshio, plyfile, numpy); with `WGSPH_REQUIRE_READERS=1` (as CI sets) their absence
/// is a failure instead of a skip.
pub fn have_readers() -> bool {
    let python = std::env::var("WGSPH_PYTHON").unwrap_or_else(|_| "python3".into());
    let required = std::env::var("WGSPH_REQUIRE_READERS").is_ok_and(|v| v == "1");
    let have = std::process::Command::new(&python)
        .args(["-c", "import meshio, plyfile, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            !required,
            "WGSPH_REQUIRE_READERS=1 but {python} cannot import meshio, plyfile and numpy"
        );
        eprintln!("skipped: {python} lacks meshio/plyfile (pip install meshio plyfile; WGSPH_PYTHON selects the interpreter)");
    }
    have
}

/// Runs `tests/readers/SCRIPT ARGS…` with the test interpreter: whether it succeeded, and what
/// it printed.
pub fn reader(script: &str, args: &[String]) -> (bool, String) {
    let python = std::env::var("WGSPH_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/readers")
        .join(script);
    let o = std::process::Command::new(&python)
        .arg(&script)
        .args(args)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    eprintln!("{text}");
    (o.status.success(), text)
}

/// A paddle that strokes and a flap that swings in a 0.8 m tank 0.12 m deep.
pub const PADDLE_AND_FLAP: &str = r#"
name = "paddle-and-flap"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.8, 0.3, 0.04]
[[fluid]]
min = [0.06, 0.0, 0.0]
max = [0.8, 0.12, 0.04]
[[obstacle]]
name = "paddle"
min = [0.03, 0.0, 0.0]
max = [0.06, 0.25, 0.04]
[obstacle.motion]
translate = { amplitude = [0.02, 0.0, 0.0], period = 0.6 }
[[obstacle]]
name = "flap"
min = [0.5, 0.0, 0.0]
max = [0.53, 0.1, 0.04]
[obstacle.motion]
rotate = { axis = [0.0, 0.0, 1.0], center = [0.515, 0.0, 0.02], amplitude = 15.0, period = 0.8 }
[physics]
particle_radius = 0.005
[time]
end = 1.0
"#;

/// The device's probe sums are the CPU twin's (`probes::point_sums`) at the same points: each
/// component within 1e-5 of its largest magnitude over the points (the momentum's components of
/// the largest momentum), since the two add the same terms in another order.
pub fn assert_sums_agree(
    device: &[wgsph::probes::PointSums],
    twin: &[wgsph::probes::PointSums],
    at: &str,
) {
    assert_eq!(device.len(), twin.len(), "{at}: one sum per point");
    let parts = |s: &wgsph::probes::PointSums| {
        [
            s.pressure,
            s.weight,
            s.volume,
            s.fraction,
            s.momentum.x,
            s.momentum.y,
            s.momentum.z,
        ]
    };
    for c in 0..7 {
        let size = |s: &wgsph::probes::PointSums| match c {
            0..4 => parts(s)[c].abs(),
            _ => s.momentum.abs().max_element(),
        };
        let scale = twin.iter().map(size).fold(1e-12, f32::max);
        for (k, (a, b)) in device.iter().zip(twin).enumerate() {
            let (a, b) = (parts(a)[c], parts(b)[c]);
            assert!(
                (a - b).abs() <= 1e-5 * scale,
                "{at}, point {k}, component {c}: device {a} vs cpu {b}"
            );
        }
    }
}
