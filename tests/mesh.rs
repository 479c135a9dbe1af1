//! `wgsph mesh`: surface meshes of the default run are closed (every edge has two triangles)
//! and enclose the fluid's volume; third-party readers load the PLY and VTK meshes; bad input
//! is a clear error.

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

mod common;
use common::{run_ok, temp_dir, wgsph};

/// Vertices and triangles of an OBJ file with `v x y z` and `f a b c` lines (read here, not
/// by wgsph's code).
fn read_obj(path: &Path) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let text = std::fs::read_to_string(path).unwrap();
    let (mut v, mut t) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let c: Vec<f64> = w.map(|x| x.parse().unwrap()).collect();
                v.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let c: Vec<usize> = w.map(|x| x.parse::<usize>().unwrap() - 1).collect();
                assert_eq!(c.len(), 3, "triangles only");
                t.push([c[0], c[1], c[2]]);
            }
            _ => {}
        }
    }
    (v, t)
}

fn unpaired_edges(t: &[[usize; 3]]) -> usize {
    let mut count: HashMap<(usize, usize), u32> = HashMap::new();
    for f in t {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    count.values().filter(|&&c| c != 2).count()
}

fn volume(v: &[[f64; 3]], t: &[[usize; 3]]) -> f64 {
    t.iter()
        .map(|f| {
            let [a, b, c] = f.map(|k| v[k]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum()
}

/// The default run (the dam break, its first 0.2 s): every frame's mesh is closed and
/// encloses the fluid's volume at rest, N d³, within 10 %.
#[test]
fn meshes_of_the_default_run_are_closed_and_hold_its_volume() {
    let dir = temp_dir("mesh-default");
    let run = dir.join("run");
    let run_s = run.to_str().unwrap();
    run_ok(&[
        "run",
        "dam-break",
        "--backend",
        "cpu",
        "--end-time",
        "0.2",
        "--out",
        run_s,
        "--quiet",
    ]);
    let out = run_ok(&["mesh", run_s, "--quiet"]);
    assert!(out.contains("7 meshes"), "{out}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    let n = summary["fluid_particles"].as_f64().unwrap();
    let d = 2.0 * summary["particle_radius"].as_f64().unwrap();
    let rest = n * d * d * d;
    for frame in 0..=6 {
        let (v, t) = read_obj(&run.join(format!("meshes/frame_{frame:05}.obj")));
        let (open, vol) = (unpaired_edges(&t), volume(&v, &t));
        eprintln!(
            "frame {frame}: {} vertices, {} triangles, {open} unpaired edges, volume {vol:.6} m³ ({:+.2} % of N d³)",
            v.len(),
            t.len(),
            100.0 * (vol / rest - 1.0)
        );
        assert!(t.len() > 1000, "frame {frame}: a surface, not a speck");
        assert_eq!(open, 0, "frame {frame}: the mesh is not closed");
        assert!(
            (vol / rest - 1.0).abs() < 0.1,
            "frame {frame}: volume {vol} against {rest}"
        );
    }

    // PLY and VTK meshes of frames 2..3 only, and what a third-party reader finds in them.
    run_ok(&[
        "mesh", run_s, "--frames", "2..3", "--format", "ply", "--quiet",
    ]);
    run_ok(&[
        "mesh", run_s, "--frames", "2..3", "--format", "vtk", "--quiet",
    ]);
    for ext in ["ply", "vtk"] {
        assert!(run.join(format!("meshes/frame_00002.{ext}")).is_file());
        assert!(run.join(format!("meshes/frame_00003.{ext}")).is_file());
        assert!(!run.join(format!("meshes/frame_00004.{ext}")).exists());
    }
    let python = std::env::var("WGSPH_PYTHON").unwrap_or_else(|_| "python3".into());
    let have = Command::new(&python)
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        let required = std::env::var("WGSPH_REQUIRE_READERS").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "WGSPH_REQUIRE_READERS=1 but {python} cannot import meshio"
        );
        eprintln!("skipped the meshio check: {python} lacks meshio");
        return;
    }
    let (v, t) = read_obj(&run.join("meshes/frame_00002.obj"));
    let script = r#"
import sys, meshio
for path in sys.argv[1:]:
    m = meshio.read(path)
    tri = sum(len(c.data) for c in m.cells if c.type == "triangle")
    print(len(m.points), tri)
"#;
    let o = Command::new(&python)
        .args(["-c", script])
        .arg(run.join("meshes/frame_00002.ply"))
        .arg(run.join("meshes/frame_00002.vtk"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success(),
        "meshio: {text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let expected = format!("{} {}", v.len(), t.len());
    for line in text.lines() {
        assert_eq!(
            line, expected,
            "meshio reads the PLY and VTK meshes with the OBJ's counts"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn mesh_fails(args: &[&str]) -> String {
    let o = wgsph().args(args).output().unwrap();
    assert!(!o.status.success(), "{args:?} should fail");
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// A folder that is no run, a run without PLY frames and a frame range outside the run's are
/// errors that say what would work.
#[test]
fn bad_mesh_input_is_a_clear_error() {
    let dir = temp_dir("mesh-bad");
    let e = mesh_fails(&["mesh", dir.join("nothing").to_str().unwrap()]);
    assert!(e.contains("summary.json") && e.contains("wgsph run"), "{e}");

    let png_only =
        common::TINY.replace(r#"formats = ["ply", "vtk", "png"]"#, r#"formats = ["png"]"#);
    let png_case = common::Case::new("mesh-bad-png", &png_only);
    let (run, _) = png_case.run("png-only", &[]);
    let e = mesh_fails(&["mesh", run.to_str().unwrap()]);
    assert!(
        e.contains("no particle frames") && e.contains("output.formats"),
        "{e}"
    );

    let tiny = common::Case::new("mesh-bad-tiny", common::TINY);
    let (run, _) = tiny.run("tiny", &[]);
    let e = mesh_fails(&["mesh", run.to_str().unwrap(), "--frames", "40..50"]);
    assert!(
        e.contains("no frames in 40..50") && e.contains("0..5"),
        "{e}"
    );
    let e = mesh_fails(&["mesh", run.to_str().unwrap(), "--frames", "5..2"]);
    assert!(e.contains("after the last"), "{e}");

    // Meshes already there are refused, and kept, unless --overwrite.
    let run_s = run.to_str().unwrap();
    run_ok(&["mesh", run_s, "--frames", "1", "--quiet"]);
    let mesh = run.join("meshes/frame_00001.obj");
    let before = std::fs::metadata(&mesh).unwrap().modified().unwrap();
    let e = mesh_fails(&["mesh", run_s, "--frames", "0..2"]);
    assert!(
        e.contains("already holds 1 of these 3 meshes") && e.contains("--overwrite"),
        "{e}"
    );
    assert_eq!(
        std::fs::metadata(&mesh).unwrap().modified().unwrap(),
        before
    );
    assert!(
        !run.join("meshes/frame_00000.obj").exists(),
        "nothing written when refused"
    );
    run_ok(&["mesh", run_s, "--frames", "0..2", "--overwrite", "--quiet"]);
    assert!(run.join("meshes/frame_00002.obj").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `wgsph mesh` reads a run's VTK or bgeo frames where it has no PLY ones: the three hold the
/// same positions, and a run with only VTK (or only bgeo) frames meshes to the same surfaces.
#[test]
fn vtk_and_bgeo_frames_mesh_like_ply() {
    let all = common::TINY.replace(
        r#"formats = ["ply", "vtk", "png"]"#,
        r#"formats = ["ply", "vtk", "bgeo"]"#,
    );
    let case = common::Case::new("mesh-formats", &all);
    let (run, _) = case.run("all", &[]);
    let frame = |ext: &str| std::fs::read(run.join(format!("frames/frame_00003.{ext}"))).unwrap();
    let ply = wgsph::export::ply::positions(&frame("ply")).unwrap();
    assert_eq!(wgsph::export::vtk::positions(&frame("vtk")).unwrap(), ply);
    assert_eq!(wgsph::export::bgeo::positions(&frame("bgeo")).unwrap(), ply);
    run_ok(&["mesh", run.to_str().unwrap(), "--frames", "3", "--quiet"]);
    let from_ply = std::fs::read(run.join("meshes/frame_00003.obj")).unwrap();
    for ext in ["vtk", "bgeo"] {
        let one = common::TINY.replace(
            r#"formats = ["ply", "vtk", "png"]"#,
            &format!(r#"formats = ["{ext}"]"#),
        );
        let only = common::Case::new(&format!("mesh-{ext}-only"), &one);
        let (run, _) = only.run("run", &[]);
        run_ok(&["mesh", run.to_str().unwrap(), "--frames", "3", "--quiet"]);
        assert_eq!(
            std::fs::read(run.join("meshes/frame_00003.obj")).unwrap(),
            from_ply,
            "the mesh from {ext} frames differs from the PLY one"
        );
    }
}
