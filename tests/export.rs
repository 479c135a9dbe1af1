//! Frames, plots, checkpoints and resume: third-party readers load the VTK and PLY frames
//! with the simulator's values, PNG frames show the fluid, and a resumed run (after a planned
//! stop or Ctrl-C) ends with the bytes of an uninterrupted one.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

fn wgsph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wgsph"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wgsph-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const TINY: &str = r#"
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

fn write_scene(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run_ok(args: &[&str]) -> String {
    let o = wgsph().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "wgsph {args:?}: {stderr}");
    stderr
}

fn no_temp_files(dir: &Path) {
    for e in walk(dir) {
        assert!(
            !e.to_string_lossy().ends_with(".tmp"),
            "half-written file left: {}",
            e.display()
        );
    }
}

fn walk(dir: &Path) -> Vec<PathBuf> {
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

#[test]
fn independent_readers_load_vtk_and_ply_frames_with_the_simulators_values() {
    let dir = temp_dir("readers");
    let scene_text = TINY;
    let sc = common::scene(scene_text);
    let out = dir.join("run");
    let folder = wgsph::export::RunFolder::create(&out, false).unwrap();
    let mut sim = wgsph::Simulation::new(sc, wgsph::Backend::Cpu).unwrap();
    sim.run(Some(&folder), &mut |_| {}).unwrap();
    // What the simulator holds now is the last frame (frame 5 at t = 0.1 s).
    let snap = sim.solver.snapshot().unwrap();
    let n = snap.positions.len();
    let mut reference = Vec::with_capacity(n * 32);
    for i in 0..n {
        let (x, v) = (snap.positions[i], snap.velocities[i]);
        for f in [
            x.x,
            x.y,
            x.z,
            v.x,
            v.y,
            v.z,
            snap.densities[i],
            snap.pressures[i],
        ] {
            reference.extend_from_slice(&f.to_le_bytes());
        }
    }
    let ref_path = dir.join("reference.bin");
    std::fs::write(&ref_path, reference).unwrap();

    let python = std::env::var("WGSPH_PYTHON").unwrap_or_else(|_| "python3".into());
    let required = std::env::var("WGSPH_REQUIRE_READERS").is_ok_and(|v| v == "1");
    let have = Command::new(&python)
        .args(["-c", "import meshio, plyfile, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            !required,
            "WGSPH_REQUIRE_READERS=1 but {python} cannot import meshio, plyfile and numpy"
        );
        eprintln!("skipped: {python} lacks meshio/plyfile (pip install meshio plyfile; WGSPH_PYTHON selects the interpreter)");
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/readers/check_frames.py");
    let o = Command::new(&python)
        .arg(&script)
        .arg(out.join("frames"))
        .arg("5")
        .arg(&ref_path)
        .arg(n.to_string())
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "third-party readers disagree:\n{text}");
    eprintln!("{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn png_frames_have_the_size_asked_for_and_show_the_fluid() {
    let dir = temp_dir("png");
    let scene = write_scene(&dir, TINY);
    let out = dir.join("run");
    run_ok(&[
        "run",
        scene.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    for k in [0, 5] {
        let (rgb, w, h) =
            wgsph::export::png::read(&out.join(format!("frames/frame_{k:05}.png"))).unwrap();
        assert_eq!((w, h), (320, 180));
        // The background and the box edges are grey; the fluid is coloured (viridis). Count
        // coloured pixels left of the colour bar.
        let coloured = (0..h as usize)
            .flat_map(|y| (0..(w as usize * 4 / 5)).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let p = &rgb[3 * (y * w as usize + x)..3 * (y * w as usize + x) + 3];
                p.iter().max().unwrap() - p.iter().min().unwrap() > 40
            })
            .count();
        let fraction = coloured as f64 / (w as f64 * 0.8 * h as f64);
        eprintln!("frame {k}: {:.1} % of the image is fluid", 100.0 * fraction);
        assert!(fraction > 0.01, "frame {k} looks blank ({fraction})");
    }
    let (_, w, h) = wgsph::export::png::read(&out.join("contact_sheet.png")).unwrap();
    assert!(w > 320 && h > 80, "contact sheet {w} x {h}");
    let (_, w, h) = wgsph::export::png::read(&out.join("plots.png")).unwrap();
    assert_eq!((w, h), (1200, 800));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn attributes_can_be_left_out_of_frames() {
    let dir = temp_dir("attrs");
    let scene = write_scene(&dir, TINY);
    let out = dir.join("run");
    run_ok(&[
        "run",
        scene.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
        "--format",
        "ply,vtk",
        "--attributes",
        "pressure",
        "--quiet",
        "--end-time",
        "0.02",
    ]);
    let ply = std::fs::read(out.join("frames/frame_00001.ply")).unwrap();
    let header =
        String::from_utf8_lossy(&ply[..ply.windows(10).position(|w| w == b"end_header").unwrap()]);
    assert!(
        header.contains("property float pressure")
            && !header.contains("vx")
            && !header.contains(" id"),
        "{header}"
    );
    let vtk = std::fs::read(out.join("frames/frame_00001.vtk")).unwrap();
    let text = String::from_utf8_lossy(&vtk);
    assert!(
        text.contains("SCALARS pressure")
            && !text.contains("velocity")
            && !text.contains("SCALARS density")
    );
    assert!(!out.join("frames/frame_00001.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// 0 → T in one go, and 0 → T/2 then --resume → T, end with identical frames and stats.
/// T/2 is a frame time, so the first half ends on a step the uninterrupted run also takes
/// (a run that ends between frames lands its last step on the end time instead).
#[test]
fn a_resumed_run_ends_with_the_bytes_of_an_uninterrupted_one() {
    let dir = temp_dir("resume");
    let scene = write_scene(
        &dir,
        &TINY.replace("[\"ply\", \"vtk\", \"png\"]", "[\"ply\", \"vtk\"]"),
    );
    let (whole, half) = (dir.join("whole"), dir.join("half"));
    run_ok(&[
        "run",
        scene.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        whole.to_str().unwrap(),
        "--quiet",
        "--end-time",
        "0.12",
    ]);
    run_ok(&[
        "run",
        scene.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        half.to_str().unwrap(),
        "--quiet",
        "--end-time",
        "0.06",
    ]);
    assert!(!half.join("frames/frame_00004.ply").exists());
    let stderr = run_ok(&[
        "run",
        "--resume",
        half.to_str().unwrap(),
        "--backend",
        "cpu",
        "--end-time",
        "0.12",
    ]);
    assert!(stderr.contains("resuming"), "{stderr}");
    for f in [
        "frames/frame_00004.ply",
        "frames/frame_00006.ply",
        "frames/frame_00006.vtk",
        "frames/frames.vtk.series",
        "stats.csv",
    ] {
        assert!(
            std::fs::read(whole.join(f)).unwrap() == std::fs::read(half.join(f)).unwrap(),
            "{f} differs after resume"
        );
    }
    no_temp_files(&half);
    // Resuming a finished run without a later end time is refused, and touches nothing.
    let before = std::fs::read(half.join("stats.csv")).unwrap();
    let o = wgsph()
        .args([
            "run",
            "--resume",
            half.to_str().unwrap(),
            "--backend",
            "cpu",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("already reached"));
    assert_eq!(before, std::fs::read(half.join("stats.csv")).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Ctrl-C finishes the step, writes a checkpoint, exits 130 saying how to resume, leaves no
/// half-written file; resuming then ends exactly where an uninterrupted run does.
#[cfg(unix)]
#[test]
fn ctrl_c_writes_a_checkpoint_and_the_run_resumes_exactly() {
    let dir = temp_dir("ctrlc");
    let text = TINY
        .replace("[\"ply\", \"vtk\", \"png\"]", "[\"ply\"]")
        .replace("end = 0.1", "end = 0.6");
    let scene = write_scene(&dir, &text);
    let (whole, cut) = (dir.join("whole"), dir.join("cut"));
    run_ok(&[
        "run",
        scene.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        whole.to_str().unwrap(),
        "--quiet",
    ]);
    let child = wgsph()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            cut.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the run is under way (its handler is installed before the first step).
    let started = std::time::Instant::now();
    while !cut.join("frames/frame_00002.ply").exists() {
        assert!(started.elapsed().as_secs() < 60, "the run never started");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    if o.status.success() {
        // The run finished before the signal landed: nothing to resume (rare on a fast machine).
        eprintln!("the run ended before Ctrl-C arrived; skipping the resume half");
        return;
    }
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("Resume with: wgsph run --resume"),
        "{stderr}"
    );
    assert!(cut.join("checkpoint.bin").exists());
    no_temp_files(&cut);
    let summary: wgsph::export::stats::Summary =
        serde_json::from_str(&std::fs::read_to_string(cut.join("summary.json")).unwrap()).unwrap();
    assert!(summary.interrupted && summary.sim_time < 0.6);
    run_ok(&[
        "run",
        "--resume",
        cut.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    for f in ["frames/frame_00030.ply", "stats.csv"] {
        assert!(
            std::fs::read(whole.join(f)).unwrap() == std::fs::read(cut.join(f)).unwrap(),
            "{f} differs after an interrupted and resumed run"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
