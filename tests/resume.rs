//! Checkpoints and resume: a run ended at any frame time, between frames or by Ctrl-C, then
//! extended with `--resume DIR --end-time T2`, ends with the bytes of a run made in one go to
//! T2, on both paths; checkpoints of another format are refused by name.

mod common;
use common::{no_temp_files, outcome, resume_command, run_ok, summary, temp_dir, Case, TINY};

use std::path::Path;
use std::process::Command;

/// The `drop` preset coarsened: a cube of 125 particles falls into a pool of 400 and hits it
/// at about 0.2 s, when the pressure is high (the case that exposed the resume defect).
const DROP_ARGS: [&str; 6] = [
    "--particle-radius",
    "0.01",
    "--fps",
    "20",
    "--format",
    "ply",
];
const DROP_END: f64 = 0.4;

/// `wgsph run drop` (coarsened) to `end` on `backend` into `out`.
fn run_drop(out: &Path, backend: &str, end: f64) {
    run_drop_with(out, backend, end, &[]);
}

/// The same with `extra` flags.
fn run_drop_with(out: &Path, backend: &str, end: f64, extra: &[&str]) {
    run_coarsened("drop", out, backend, end, extra);
}

/// `wgsph run SCENE` (a preset or a file), coarsened as the drop is, to `end`.
fn run_coarsened(scene: &str, out: &Path, backend: &str, end: f64, extra: &[&str]) {
    let end = end.to_string();
    let mut args = vec![
        "run",
        scene,
        "--backend",
        backend,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--end-time",
        &end,
    ];
    args.extend(DROP_ARGS);
    args.extend(extra);
    run_ok(&args);
}

/// `wgsph run --resume DIR --end-time END` on `backend`, asserting success; returns stderr.
fn resume(dir: &Path, backend: &str, end: f64) -> String {
    let (ok, stderr) = outcome(resume_command(
        dir,
        backend,
        &["--end-time", &end.to_string()],
    ));
    assert!(ok, "resume {}: {stderr}", dir.display());
    stderr
}

/// Asserts that resuming `dir` without a later end time is refused with `says`, and leaves
/// its `stats.csv` alone.
fn resume_refused(dir: &Path, backend: &str, says: &str) {
    let before = std::fs::read(dir.join("stats.csv")).unwrap();
    let (ok, stderr) = outcome(resume_command(dir, backend, &[]));
    assert!(!ok && stderr.contains(says), "{stderr}");
    assert_eq!(before, std::fs::read(dir.join("stats.csv")).unwrap());
}

/// Asserts that every frame and `stats.csv` of `whole` exist byte for byte in `part`.
fn assert_same_output(whole: &Path, part: &Path, what: &str) {
    let frames: Vec<_> = std::fs::read_dir(whole.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(
        frames.len() > 2,
        "{what}: the whole run wrote {} frames",
        frames.len()
    );
    for f in frames
        .iter()
        .map(|f| Path::new("frames").join(f))
        .chain(["stats.csv".into()])
    {
        let a = std::fs::read(whole.join(&f)).unwrap();
        let b = std::fs::read(part.join(&f))
            .unwrap_or_else(|e| panic!("{what}: {} is missing ({e})", f.display()));
        assert!(
            a == b,
            "{what}: {} differs from the run made in one go",
            f.display()
        );
    }
}

/// The frame times of the coarsened drop before its end.
fn split_points(count: Option<usize>) -> Vec<f64> {
    let all: Vec<f64> = (1..(DROP_END * 20.0).round() as usize)
        .map(|k| k as f64 / 20.0)
        .collect();
    match count {
        // Spread over the run, the impact (0.2 s) included.
        Some(c) => (0..c)
            .map(|k| all[(k * (all.len() - 1) + (c - 1) / 2) / (c - 1).max(1)])
            .collect(),
        None => all,
    }
}

/// Splits the drop at each of `points`, resumes to the end, and compares with one run.
fn splits_continue_exactly(backend: &str, points: &[f64]) {
    let dir = temp_dir(&format!("resume-{backend}"));
    let whole = dir.join("whole");
    run_drop(&whole, backend, DROP_END);
    for &t1 in points {
        let part = dir.join(format!("split-{t1}"));
        run_drop(&part, backend, t1);
        let stderr = resume(&part, backend, DROP_END);
        assert!(stderr.contains("resuming"), "{stderr}");
        assert_same_output(&whole, &part, &format!("{backend}, split at {t1} s"));
        no_temp_files(&part);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run on the BCC crystal (`--lattice bcc`), split at the impact and resumed, ends with the
/// bytes of one made in one go: the checkpoint's scene carries the lattice.
#[test]
fn a_bcc_run_split_at_the_impact_continues_exactly() {
    let dir = temp_dir("resume-bcc");
    let (whole, part) = (dir.join("whole"), dir.join("part"));
    let bcc = ["--lattice", "bcc"];
    run_drop_with(&whole, "cpu", DROP_END, &bcc);
    // The crystal's count (the cubic lattice's is 525).
    assert_eq!(summary(&whole).fluid_particles, 512);
    run_drop_with(&part, "cpu", 0.2, &bcc);
    let stderr = resume(&part, "cpu", DROP_END);
    assert!(stderr.contains("resuming"), "{stderr}");
    assert_same_output(&whole, &part, "BCC, split at 0.2 s");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run with the Smagorinsky eddy viscosity (`physics.smagorinsky`, from a scene file), split
/// at the impact and resumed, ends with the bytes of one made in one go: the checkpoint's scene
/// carries the constant, and ν_i is rebuilt from the state each step.
#[test]
fn an_eddy_viscous_run_split_at_the_impact_continues_exactly() {
    let dir = temp_dir("resume-eddy");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("drop-eddy.toml");
    let text =
        include_str!("../scenes/drop.toml").replace("[physics]", "[physics]\nsmagorinsky = 0.12");
    assert!(text.contains("smagorinsky = 0.12"));
    std::fs::write(&file, text).unwrap();
    let (whole, part) = (dir.join("whole"), dir.join("part"));
    let run = |out: &Path, end: f64| run_coarsened(file.to_str().unwrap(), out, "cpu", end, &[]);
    run(&whole, DROP_END);
    run(&part, 0.2);
    let stderr = resume(&part, "cpu", DROP_END);
    assert!(stderr.contains("resuming"), "{stderr}");
    assert_same_output(&whole, &part, "the eddy viscosity, split at 0.2 s");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every frame time of a run with an impact as the split point, on the CPU path. (At 0.2 s the
/// run used to take a sliver step of 5e-11 s to reach its end time, f32 steps having left it
/// that short; its pressures, ∝ 1/Δt², were saved as the warm start and threw the fluid up.)
#[test]
fn a_cpu_run_split_at_any_frame_time_continues_exactly() {
    splits_continue_exactly("cpu", &split_points(None));
}

/// The same on the GPU path, at three split points (the impact among them), bit for bit
/// against an uninterrupted GPU run.
#[test]
fn a_gpu_run_split_at_frame_times_continues_bit_for_bit() {
    if common::gpu().is_none() {
        return;
    }
    let points = split_points(Some(3));
    assert!(points.contains(&0.2), "{points:?}");
    splits_continue_exactly("gpu", &points);
}

/// A run that ends between frames lands its last steps on its end time, which a longer run
/// does not; its checkpoint therefore holds the state at its last frame, so that resuming it
/// is exact too, on both paths. Resuming it without a later end time is refused.
#[test]
fn a_run_ended_between_frames_resumes_exactly() {
    let gpu = common::gpu().is_some();
    for backend in ["cpu", "gpu"].into_iter().filter(|b| *b == "cpu" || gpu) {
        let dir = temp_dir(&format!("resume-between-{backend}"));
        let (whole, part) = (dir.join("whole"), dir.join("part"));
        run_drop(&whole, backend, DROP_END);
        run_drop(&part, backend, 0.225);
        let summary = summary(&part);
        assert!(
            (summary.sim_time - 0.225).abs() < 1e-9,
            "{}",
            summary.sim_time
        );
        assert_eq!(summary.frames, 5, "frames 0 … 4 (0.2 s)");
        // Not past where it got to ...
        resume_refused(&part, backend, "already reached t = 0.225000");
        // ... but from its last frame on, exactly as the run made in one go.
        let stderr = resume(&part, backend, DROP_END);
        assert!(stderr.contains("from t = 0.200000 s"), "{stderr}");
        assert_same_output(&whole, &part, &format!("{backend}, ended at 0.225 s"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A checkpoint of another format version, or a file that is not a checkpoint, is refused
/// with a message naming what it is, and the run folder is left as it was.
#[test]
fn checkpoints_of_another_format_are_refused_by_name() {
    let dir = temp_dir("resume-version");
    let part = dir.join("part");
    run_drop(&part, "cpu", 0.1);
    let path = part.join("checkpoint.bin");
    let good = std::fs::read(&path).unwrap();
    assert_eq!(&good[..8], b"WGSPH-CK");
    let mut older = good.clone();
    older[8..12].copy_from_slice(&1u32.to_le_bytes());
    let mut newer = good.clone();
    newer[8..12].copy_from_slice(&(wgsph::export::checkpoint::VERSION + 1).to_le_bytes());
    let mut v1 = b"WGSPHCK1".to_vec();
    v1.extend_from_slice(&good[20..]);
    let foreign = std::fs::read(part.join("frames/frame_00001.ply")).unwrap();
    for (bytes, says) in [
        (older, "format 1, written by an older wgsph"),
        (newer, "written by a newer wgsph"),
        (v1, "format 1, written by an older wgsph"),
        (foreign, "is not a wgsph checkpoint"),
    ] {
        std::fs::write(&path, &bytes).unwrap();
        let stats = std::fs::read(part.join("stats.csv")).unwrap();
        let (ok, stderr) = outcome(resume_command(&part, "cpu", &["--end-time", "0.2"]));
        assert!(!ok, "a bad checkpoint was read: {stderr}");
        assert!(
            stderr.contains(says) && stderr.contains("checkpoint.bin"),
            "{stderr}"
        );
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert_eq!(
            std::fs::read(&path).unwrap(),
            bytes,
            "the checkpoint was touched"
        );
        assert_eq!(std::fs::read(part.join("stats.csv")).unwrap(), stats);
        assert!(!part.join("frames/frame_00003.ply").exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// 0 → T in one go, and 0 → T/2 then --resume → T, end with identical frames and stats.
/// T/2 is a frame time, so the first half ends on a step the uninterrupted run also takes
/// (a run that ends between frames lands its last step on the end time instead).
#[test]
fn a_resumed_run_ends_with_the_bytes_of_an_uninterrupted_one() {
    let case = Case::new(
        "resume-half",
        &TINY.replace("[\"ply\", \"vtk\", \"png\"]", "[\"ply\", \"vtk\"]"),
    );
    let (whole, _) = case.run("whole", &["--end-time", "0.12"]);
    let (half, _) = case.run("half", &["--end-time", "0.06"]);
    assert!(!half.join("frames/frame_00004.ply").exists());
    let stderr = resume(&half, "cpu", 0.12);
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
    resume_refused(&half, "cpu", "already reached");
}

/// Ctrl-C finishes the step, writes a checkpoint, exits 130 saying how to resume, leaves no
/// half-written file; resuming then ends exactly where an uninterrupted run does. The run that
/// is interrupted is set to 100 s, far more than the signal takes to land, so it cannot
/// finish first; it resumes to the uninterrupted run's 0.6 s.
#[cfg(unix)]
#[test]
fn ctrl_c_writes_a_checkpoint_and_the_run_resumes_exactly() {
    let text = TINY
        .replace("[\"ply\", \"vtk\", \"png\"]", "[\"ply\"]")
        .replace("end = 0.1", "end = 0.6");
    let case = Case::new("resume-ctrlc", &text);
    let (whole, _) = case.run("whole", &[]);
    let cut = case.at("cut");
    let child = case
        .command("cut", "cpu", &["--end-time", "100"])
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
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("Resume with: wgsph run --resume"),
        "{stderr}"
    );
    assert!(cut.join("checkpoint.bin").exists());
    no_temp_files(&cut);
    let summary = summary(&cut);
    assert!(summary.interrupted && summary.sim_time < 0.6);
    let (ok, stderr) = outcome(resume_command(
        &cut,
        "cpu",
        &["--quiet", "--end-time", "0.6"],
    ));
    assert!(ok, "{stderr}");
    for f in ["frames/frame_00030.ply", "stats.csv"] {
        assert!(
            std::fs::read(whole.join(f)).unwrap() == std::fs::read(cut.join(f)).unwrap(),
            "{f} differs after an interrupted and resumed run"
        );
    }
}
