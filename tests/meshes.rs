//! Mesh obstacles: a mesh box is a box obstacle (the same samples, the same flow), nothing
//! passes a sphere's surface on either path and the paths agree, and bad meshes are clear
//! errors that name the obstacle.

mod common;

use std::path::{Path, PathBuf};

use common::{max_difference, temp_dir};
use wgsph::{Scene, Solver};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes")
}

/// A scene file in `dir` beside copies of the meshes, so its mesh paths are relative.
fn scene_in(dir: &Path, text: &str) -> Scene {
    for m in ["sphere.obj", "cube.stl"] {
        std::fs::copy(assets().join(m), dir.join(m)).unwrap();
    }
    let path = common::write_scene(dir, text);
    Scene::from_file(&path).unwrap()
}

/// A dam break (0.2 m × 0.3 m column, `width` m wide) towards an obstacle: `obstacle` is the
/// `[[obstacle]]` section's body.
fn dam(obstacle: &str) -> String {
    dam_of(obstacle, 0.04)
}

fn dam_of(obstacle: &str, width: f64) -> String {
    format!(
        r#"
name = "mesh-obstacle"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.8, 0.4, {width}]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.3, {width}]
[[obstacle]]
{obstacle}
[physics]
particle_radius = 0.005
[time]
end = 1.0
dt = 0.002
"#
    )
}

/// The front: the 5th-largest x of the fluid.
fn front(s: &wgsph::Snapshot) -> f32 {
    let mut x: Vec<f32> = s.positions.iter().map(|p| p.x).collect();
    x.sort_by(|a, b| b.total_cmp(a));
    x[4]
}

/// The cube mesh scaled to 0.1 × 0.06 × 0.04 and moved to x = 0.4 gives the box obstacle's
/// samples exactly, and the flow over it keeps the box's surge front within 1 % at every
/// 0.05 s to 0.3 s, on both paths.
#[test]
fn a_mesh_box_flows_like_a_box_obstacle() {
    let dir = temp_dir("mesh-box");
    let boxed = Scene::from_toml(
        &dam("min = [0.4, 0.0, 0.0]\nmax = [0.5, 0.06, 0.04]"),
        "box",
    )
    .unwrap();
    let meshed = scene_in(
        &dir,
        &dam("mesh = \"cube.stl\"\nscale = [0.1, 0.06, 0.04]\ntranslate = [0.4, 0.0, 0.0]"),
    );
    let (sb, pb) = common::sampled_params(&boxed);
    let (sm, pm) = common::sampled_params(&meshed);
    let key = |v: &glam::Vec3| v.to_array().map(|c| (c * 1e5).round() as i64);
    let mut a: Vec<_> = sb.boundary_positions.iter().map(key).collect();
    let mut b: Vec<_> = sm.boundary_positions.iter().map(key).collect();
    a.sort();
    b.sort();
    assert_eq!(a.len(), b.len(), "as many samples");
    assert!(a == b, "the mesh box's samples are the box's");
    type BoxAndMesh = (&'static str, Box<dyn Solver>, Box<dyn Solver>);
    let mut solvers: Vec<BoxAndMesh> = vec![(
        "cpu",
        Box::new(common::cpu_on(&boxed, &sb, pb)),
        Box::new(common::cpu_on(&meshed, &sm, pm)),
    )];
    let options = wgsph::gpu::shaders::KernelOptions::default();
    if let Some(by_box) = common::gpu_on(&boxed, &sb, pb, options) {
        let by_mesh = common::gpu_on(&meshed, &sm, pm, options).unwrap();
        solvers.push(("gpu", Box::new(by_box), Box::new(by_mesh)));
    }
    for (label, mut by_box, mut by_mesh) in solvers {
        for k in 1..=6 {
            for _ in 0..25 {
                by_box.step(1.0).unwrap();
                by_mesh.step(1.0).unwrap();
            }
            let (fa, fb) = (
                front(&by_box.snapshot().unwrap()),
                front(&by_mesh.snapshot().unwrap()),
            );
            eprintln!(
                "{label}: t = {:.2} s: front {fa:.4} m (box) / {fb:.4} m (mesh)",
                0.05 * k as f64
            );
            assert!(
                (fb / fa - 1.0).abs() < 0.01,
                "{label}, t = {:.2}: front {fb} against {fa}",
                0.05 * k as f64
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A dam break (0.1 m wide) against a sphere (r = 0.04 m, 1,280 triangles) just off the
/// floor, in the middle of the width: after
/// every one of 150 steps of 2 ms no particle is inside it, on either path (the contact stops
/// the few the samples' pressure does not), and the paths agree: the same contacts,
/// positions within 10⁻³ d.
#[test]
fn nothing_passes_a_sphere_and_the_paths_agree() {
    let dir = temp_dir("mesh-sphere");
    let sc = scene_in(
        &dir,
        &dam_of(
            "name = \"ball\"\nmesh = \"sphere.obj\"\nscale = 0.04\ntranslate = [0.4, 0.05, 0.05]",
            0.1,
        ),
    );
    let (sampled, params) = common::sampled_params(&sc);
    let field = &sampled.sdfs[0];
    let d = params.spacing();
    let mut cpu = common::cpu_on(&sc, &sampled, params);
    let options = wgsph::gpu::shaders::KernelOptions::default();
    let mut gpu_solver = common::gpu_on(&sc, &sampled, params, options);
    let (mut cc, mut cg, mut deepest, mut near) = (0u32, 0u32, 0.0f32, 0usize);
    let centre = glam::Vec3::new(0.4, 0.05, 0.05);
    for step in 0..150 {
        let a = cpu.step(1.0).unwrap();
        cc += a.wall_contacts;
        let mut snaps = vec![("cpu", cpu.snapshot().unwrap())];
        if let Some(g) = gpu_solver.as_mut() {
            let b = g.step(1.0).unwrap();
            cg += b.wall_contacts;
            snaps.push(("gpu", g.snapshot().unwrap()));
        }
        for (label, s) in &snaps {
            near = near.max(
                s.positions
                    .iter()
                    .filter(|x| field.sample(**x).0 < d)
                    .count(),
            );
            for x in &s.positions {
                // Both the field and the sphere itself (its mesh lies within 0.2 % of r inside).
                // The field's bound allows 0.01 d: the contact moves a particle onto φ = 0 along
                // the trilinear gradient, which lands within the interpolation's error of it
                // (measured: 0 here; 0.028 d with the contact off).
                let phi = field.sample(*x).0;
                deepest = deepest.max(-phi);
                assert!(
                    phi > -0.01 * d,
                    "{label}, step {step}: a particle at {x} is {:.4} d inside the sphere",
                    -phi / d
                );
                assert!(
                    (*x - centre).length() > 0.04 * 0.99,
                    "{label}, step {step}: a particle at {x} inside the sphere"
                );
            }
        }
    }
    eprintln!(
        "sphere: {cc} / {cg} contacts (cpu / gpu), up to {near} particles within d of its surface, deepest at the end of a step {:.2e} d",
        deepest / d
    );
    assert!(
        near > 50 && cc > 0,
        "the fluid must reach the sphere ({near} near, {cc} contacts)"
    );
    if let Some(g) = gpu_solver.as_ref() {
        let (sa, sb) = (cpu.snapshot().unwrap(), g.snapshot().unwrap());
        let dx = max_difference(&sa.positions, &sb.positions);
        eprintln!("sphere: max |Δx| cpu / gpu {:.2e} d", dx / d);
        assert_eq!(cc, cg, "the same contacts on both paths");
        assert!(dx <= 1e-3 * d, "positions differ by {dx}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A missing file, a mesh with a hole, a flat one, one inside out, one larger than the domain,
/// and a mesh with min / max too are errors that name the obstacle and say what would work.
#[test]
fn bad_meshes_are_clear_errors() {
    let dir = temp_dir("mesh-bad");
    let cube = wgsph::geometry::TriMesh::unit_cube();
    let corners: Vec<[f64; 3]> = cube.vertices.iter().map(|v| v.to_array()).collect();
    let faces: Vec<[usize; 3]> = cube
        .triangles
        .iter()
        .map(|t| t.map(|k| k as usize))
        .collect();
    let obj = |name: &str, corners: &[[f64; 3]], faces: &[[usize; 3]]| {
        let mut s = String::new();
        for c in corners {
            s += &format!("v {} {} {}\n", c[0], c[1], c[2]);
        }
        for f in faces {
            s += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
        }
        std::fs::write(dir.join(name), s).unwrap();
    };
    obj("open.obj", &corners, &faces[1..]);
    let flat: Vec<[f64; 3]> = corners.iter().map(|c| [c[0], c[1], 0.0]).collect();
    obj("flat.obj", &flat, &faces);
    let flipped: Vec<[usize; 3]> = faces.iter().map(|f| [f[0], f[2], f[1]]).collect();
    obj("inside-out.obj", &corners, &flipped);
    obj("cube.obj", &corners, &faces);
    let fails = |obstacle: &str| -> String {
        let path = common::write_scene(&dir, &dam(obstacle));
        Scene::from_file(&path).unwrap_err().to_string()
    };
    let cases = [
        (
            "name = \"gone\"\nmesh = \"missing.stl\"",
            vec!["\"gone\"", "no such file", "relative to the scene file"],
        ),
        (
            "mesh = \"open.obj\"\nscale = 0.1",
            vec!["obstacle[0]", "not closed"],
        ),
        ("mesh = \"flat.obj\"\nscale = 0.1", vec!["degenerate"]),
        (
            "mesh = \"inside-out.obj\"\nscale = 0.1",
            vec!["inside out", "invert = true"],
        ),
        (
            "mesh = \"cube.obj\"\nscale = 2.0",
            vec!["larger than the domain"],
        ),
        (
            "mesh = \"cube.obj\"\nscale = 0.1\nmin = [0.1, 0.0, 0.0]\nmax = [0.2, 0.1, 0.04]",
            vec!["both a mesh", "leave min and max out"],
        ),
        (
            "min = [0.4, 0.0, 0.0]\nmax = [0.5, 0.06, 0.04]\nscale = 2.0",
            vec!["place a mesh"],
        ),
        (
            "mesh = \"cube.obj\"\nscale = -0.1",
            vec!["scale must be positive"],
        ),
    ];
    for (obstacle, wanted) in cases {
        let e = fails(obstacle);
        eprintln!("{e}");
        for w in wanted {
            assert!(e.contains(w), "{obstacle:?}: {e:?} should say {w:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fluid block from a mesh: the cube mesh placed as a box block gives the box's particles,
/// and a sphere of radius 0.1 m (10 d) holds its volume's worth (N d³ within 3 % of the
/// mesh's volume).
#[test]
fn a_mesh_fluid_block_fills_its_mesh() {
    let dir = temp_dir("mesh-fluid");
    let scene = |fluid: &str| {
        format!(
            r#"
name = "mesh-fluid"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.3, 0.3]
[[fluid]]
{fluid}
[physics]
particle_radius = 0.005
"#
        )
    };
    let boxed = Scene::from_toml(
        &scene("min = [0.05, 0.0, 0.1]\nmax = [0.15, 0.2, 0.14]"),
        "box",
    )
    .unwrap();
    let meshed = scene_in(
        &dir,
        &scene("mesh = \"cube.stl\"\nscale = [0.1, 0.2, 0.04]\ntranslate = [0.05, 0.0, 0.1]"),
    );
    let (a, b) = (
        wgsph::sampling::sample(&boxed).fluid_positions,
        wgsph::sampling::sample(&meshed).fluid_positions,
    );
    assert_eq!(a.len(), 800);
    assert_eq!(a, b, "the cube mesh's particles are the box block's");
    let ball = scene_in(
        &dir,
        &scene("mesh = \"sphere.obj\"\nscale = 0.1\ntranslate = [0.15, 0.15, 0.15]"),
    );
    let n = wgsph::sampling::sample(&ball).fluid_positions.len() as f64;
    let volume = ball.fluid[0].geometry.as_ref().unwrap().volume();
    let d = 0.01f64;
    let ratio = n * d * d * d / volume;
    eprintln!("sphere of fluid: {n} particles, N d³ / (the mesh's volume) = {ratio:.4}");
    assert!((ratio - 1.0).abs() < 0.03, "{ratio}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A container (`invert = true`): a sphere of radius 0.14 m holding a block of water that
/// falls and sloshes in it; after each of 120 steps of 2 ms no particle is outside it, on
/// either path, and the paths agree.
#[test]
fn an_inverted_sphere_holds_its_fluid() {
    let dir = temp_dir("mesh-bowl");
    let sc = scene_in(
        &dir,
        r#"
name = "bowl"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.3, 0.3]
[[fluid]]
min = [0.09, 0.1, 0.09]
max = [0.21, 0.2, 0.21]
velocity = [0.5, 0.0, 0.0]
[[obstacle]]
mesh = "sphere.obj"
scale = 0.14
translate = [0.15, 0.15, 0.15]
invert = true
[physics]
particle_radius = 0.005
[time]
end = 1.0
dt = 0.002
"#,
    );
    let (sampled, params) = common::sampled_params(&sc);
    let field = &sampled.sdfs[0];
    let d = params.spacing();
    let centre = glam::Vec3::splat(0.15);
    let mut cpu = common::cpu_on(&sc, &sampled, params);
    let options = wgsph::gpu::shaders::KernelOptions::default();
    let mut gpu_solver = common::gpu_on(&sc, &sampled, params, options);
    let mut far = 0.0f32;
    for step in 0..120 {
        cpu.step(1.0).unwrap();
        let mut snaps = vec![("cpu", cpu.snapshot().unwrap())];
        if let Some(g) = gpu_solver.as_mut() {
            g.step(1.0).unwrap();
            snaps.push(("gpu", g.snapshot().unwrap()));
        }
        for (label, s) in &snaps {
            for x in &s.positions {
                far = far.max((*x - centre).length());
                // 0.01 d for the trilinear field, as in the sphere test.
                assert!(
                    field.sample(*x).0 > -0.01 * d,
                    "{label}, step {step}: {x} is outside the bowl"
                );
                assert!(
                    (*x - centre).length() < 0.14,
                    "{label}, step {step}: {x} is outside the bowl"
                );
            }
        }
    }
    eprintln!("bowl: the farthest particle from the centre at {far:.4} m (the bowl's radius 0.14)");
    assert!(far > 0.14 - 2.0 * d, "the water must reach the bowl's wall");
    if let Some(g) = gpu_solver.as_ref() {
        let dx = max_difference(
            &cpu.snapshot().unwrap().positions,
            &g.snapshot().unwrap().positions,
        );
        assert!(dx <= 1e-3 * d, "positions differ by {dx}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
