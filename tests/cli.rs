//! The `wgsph` command: outputs, refusals and error messages.

mod common;
use common::{temp_dir, wgsph, write_scene};

use wgsph::export::ply::decode;
use wgsph::export::stats::Summary;

const TINY: &str = r#"
name = "tiny"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.12, 0.1, 0.03]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.05, 0.06, 0.03]
[physics]
particle_radius = 0.005
[time]
end = 0.1
[output]
fps = 50
"#;

#[test]
fn run_writes_frames_stats_and_summary() {
    let dir = temp_dir("cli-run");
    let scene = write_scene(&dir, TINY);
    let out = dir.join("out");
    let o = wgsph()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Frames at k / fps for k = 0 ..= 5.
    for k in 0..=5 {
        let bytes = std::fs::read(out.join(format!("frames/frame_{k:05}.ply"))).unwrap();
        let frame = decode(&bytes).expect("a PLY frame as specified");
        assert_eq!(frame.rows.len(), 5 * 6 * 3);
        assert!(
            frame.rows.iter().enumerate().all(|(i, r)| r.1 == i as u32),
            "frames are in id order"
        );
        if k == 0 {
            // Frame 0 is the initial lattice at rest.
            assert!(frame.rows.iter().all(|r| r.0[3..6] == [0.0, 0.0, 0.0]));
            assert_eq!(frame.rows[0].0[..3], [0.005, 0.005, 0.005]);
        }
    }
    assert!(!out.join("frames/frame_00006.ply").exists());
    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    let mut lines = stats.lines();
    assert_eq!(lines.next().unwrap(), wgsph::export::stats::CSV_HEADER);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 6);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), 11);
        assert_eq!(r[0] as usize, k);
        assert!(
            (r[1] - k as f64 / 50.0).abs() < 1e-6,
            "frame {k} at t = {}",
            r[1]
        );
    }
    let summary: Summary =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary.scene, "tiny");
    assert_eq!(summary.backend, "cpu");
    assert_eq!(summary.solver, "iisph");
    assert_eq!(summary.fluid_particles, 90);
    assert_eq!(summary.frames, 6);
    assert!((summary.sim_time - 0.1).abs() < 1e-9);
    assert_eq!(summary.steps, rows[5][2] as u64);
    // No temporary file is left behind.
    assert!(std::fs::read_dir(out.join("frames")).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".tmp")));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_non_empty_output_folder_is_refused_and_left_alone() {
    let dir = temp_dir("cli-refuse");
    let scene = write_scene(&dir, TINY);
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("keep.txt"), b"earlier work").unwrap();
    let o = wgsph()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("is not empty") && err.contains("--overwrite"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(out.join("keep.txt")).unwrap(),
        b"earlier work"
    );
    assert!(!out.join("frames").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `wgsph run` on a scene text and returns (success, stderr).
fn run_scene(name: &str, text: &str) -> (bool, String) {
    let dir = temp_dir(name);
    let scene = write_scene(&dir, text);
    let out = dir.join("out");
    let o = wgsph()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    let created = out.exists();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        o.status.success() || !created,
        "a refused scene must not create its output folder"
    );
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn bad_scenes_get_one_clear_line() {
    let cases: &[(&str, String, &[&str])] = &[
        (
            "unknown-key",
            TINY.replace("[physics]", "[physics]\nparticle_radiuss = 1.0"),
            &["unknown field", "particle_radiuss"],
        ),
        (
            "malformed",
            TINY.replace("fps = 50", "fps = = 50"),
            &["line", "column"],
        ),
        (
            "wrong-type",
            TINY.replace("fps = 50", "fps = \"fast\""),
            &["fps"],
        ),
        (
            "negative-radius",
            TINY.replace("particle_radius = 0.005", "particle_radius = -0.005"),
            &["particle_radius", "-0.005"],
        ),
        (
            "zero-density",
            TINY.replace("[physics]", "[physics]\nrest_density = 0.0"),
            &["rest_density"],
        ),
        (
            "unknown-measure",
            TINY.replace("[physics]", "[solver]\nerror_measure = \"rms\"\n[physics]"),
            &["unknown variant", "rms"],
        ),
        (
            "zero-fps",
            TINY.replace("fps = 50", "fps = 0"),
            &["output.fps"],
        ),
        (
            "negative-end",
            TINY.replace("end = 0.1", "end = -1.0"),
            &["time.end"],
        ),
        (
            "outside",
            TINY.replace("max = [0.05, 0.06, 0.03]", "max = [0.5, 0.06, 0.03]"),
            &["fluid[0]", "inside the domain"],
        ),
        (
            "empty-block",
            TINY.replace("max = [0.05, 0.06, 0.03]", "max = [0.05, 0.06, 0.001]"),
            &["fluid[0]", "no particle"],
        ),
        (
            "too-large",
            TINY.replace("particle_radius = 0.005", "particle_radius = 0.00001"),
            &["particle_radius", "exceeds the limit", "larger radius"],
        ),
        (
            "obstacle-covers-fluid",
            TINY.replace(
                "[physics]",
                "[[obstacle]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.06, 0.07, 0.03]\n[physics]",
            ),
            &["no fluid particle is left", "obstacles"],
        ),
        (
            "bad-format",
            TINY.replace("fps = 50", "fps = 50\nformats = [\"gif\"]"),
            &["formats", "unknown variant", "gif", "vtk"],
        ),
        (
            "unknown-method",
            TINY.replace("[physics]", "[solver]\nmethod = \"sph\"\n[physics]"),
            &["method", "unknown variant", "sph", "iisph", "wcsph"],
        ),
        (
            "unknown-equation",
            TINY.replace("[physics]", "[solver]\nequation = \"cubic\"\n[physics]"),
            &["equation", "unknown variant", "cubic", "tait", "linear"],
        ),
        (
            "unknown-colour",
            TINY.replace("fps = 50", "fps = 50\n[render]\ncolor_by = \"heat\""),
            &[
                "color_by",
                "unknown variant",
                "heat",
                "speed",
                "pressure",
                "density",
            ],
        ),
        (
            "bad-render",
            TINY.replace("[physics]", "[render]\nwidth = 0\n[physics]"),
            &["render.width"],
        ),
        (
            "wcsph-negative-sound",
            TINY.replace(
                "[physics]",
                "[solver]\nmethod = \"wcsph\"\nspeed_of_sound = -3.0\n[physics]",
            ),
            &["speed_of_sound", "-3"],
        ),
        (
            "no-fluid",
            TINY.replace(
                "[[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.05, 0.06, 0.03]\n",
                "",
            ),
            &["fluid"],
        ),
    ];
    for (name, text, needles) in cases {
        let (ok, err) = run_scene(name, text);
        assert!(!ok, "{name}: must fail");
        let first = err.lines().next().unwrap_or("");
        assert!(first.starts_with("error: "), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        for n in needles.iter() {
            assert!(
                err.contains(n),
                "{name}: message should mention '{n}': {err}"
            );
        }
    }
}

#[test]
fn a_missing_scene_names_the_presets() {
    let o = wgsph()
        .args(["run", "no-such-scene.toml", "--quiet"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no-such-scene.toml") && err.contains("dam-break"),
        "{err}"
    );
}

#[test]
fn scenes_lists_the_presets() {
    let o = wgsph().arg("scenes").output().unwrap();
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for name in ["dam-break", "hydrostatic", "double-dam-break", "drop"] {
        assert!(
            text.lines().any(|l| l.starts_with(name)),
            "{name} missing from:\n{text}"
        );
        // Every preset parses and validates.
        assert!(wgsph::Scene::preset(name).is_some());
    }
}

fn gpu_required() -> bool {
    std::env::var("WGSPH_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

#[test]
fn backend_gpu_runs_and_names_the_adapter() {
    if wgsph::gpu::GpuContext::new().ok().flatten().is_none() {
        assert!(
            !gpu_required(),
            "WGSPH_REQUIRE_GPU=1 but no GPU adapter exists"
        );
        eprintln!("skipped: no GPU adapter");
        return;
    }
    let dir = temp_dir("cli-gpu");
    let scene = write_scene(&dir, TINY);
    let out = dir.join("out");
    let o = wgsph()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--backend",
            "gpu",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Summary =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary.backend, "gpu");
    let adapter = summary.adapter.expect("summary.json names the adapter");
    assert!(!adapter.name.is_empty() && !adapter.backend.is_empty());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains(&adapter.name),
        "the run says which adapter: {stderr}"
    );
    assert_eq!(summary.frames, 6);
    let frame = decode(&std::fs::read(out.join("frames/frame_00005.ply")).unwrap()).unwrap();
    assert_eq!(frame.rows.len(), 90);
    let _ = std::fs::remove_dir_all(&dir);
}

/// With no adapter (here: a backend this machine lacks), `--backend gpu` is a clear error
/// that writes nothing, and `auto` falls back to the CPU path with a note.
#[test]
fn without_an_adapter_gpu_is_an_error_and_auto_falls_back() {
    let dir = temp_dir("cli-noadapter");
    let scene = write_scene(&dir, TINY);
    let out = dir.join("out");
    let missing = if cfg!(target_os = "macos") {
        "dx12"
    } else {
        "metal"
    };
    let o = wgsph()
        .env("WGPU_BACKEND", missing)
        .args([
            "run",
            scene.to_str().unwrap(),
            "--backend",
            "gpu",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("no GPU adapter") && stderr.contains("--backend cpu"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.exists(), "nothing is written on a refused run");

    let o = wgsph()
        .env("WGPU_BACKEND", missing)
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("note: no GPU adapter found; running on the CPU path"),
        "{stderr}"
    );
    let summary: Summary =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary.backend, "cpu");
    assert_eq!(summary.adapter, None);
    let _ = std::fs::remove_dir_all(&dir);
}

/// An output folder that cannot be created (its parent is a file) is a clear error before any
/// simulation, and the file in the way is left alone.
#[test]
fn an_unwritable_output_folder_is_refused_before_running() {
    let dir = temp_dir("cli-unwritable");
    let scene = write_scene(&dir, TINY);
    let blocker = dir.join("a-file");
    std::fs::write(&blocker, b"keep me").unwrap();
    let out = blocker.join("run");
    let o = wgsph()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: ") && err.contains("--out") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(std::fs::read(&blocker).unwrap(), b"keep me");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `wgsph bench --json` prints one row per configuration with the cost and the stage split.
#[test]
fn bench_prints_rows_with_costs_and_stages() {
    let dir = temp_dir("cli-bench");
    let scene = write_scene(&dir, TINY);
    let o = wgsph()
        .args([
            "bench",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--steps",
            "3",
            "--warmup",
            "1",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let row: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(row["backend"], "cpu");
    assert_eq!(row["fluid_particles"], 90);
    assert_eq!(row["steps"], 3);
    assert!(row["ms_per_step"].as_f64().unwrap() > 0.0);
    // Every stage of the CPU step, each a share of the step's wall time; disjoint, so they sum
    // to at most 1. (How much of the step they cover is a timing, which a loaded machine moves:
    // benchmarks report it, this test does not assert it.)
    let stages = row["stages"].as_array().unwrap();
    let names: Vec<&str> = stages.iter().map(|s| s[0].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "sort",
            "neighbour lists",
            "density",
            "active boundary",
            "viscosity bound",
            "v*, source, a_ii",
            "Jacobi",
            "integrate"
        ]
    );
    let shares: Vec<f64> = stages.iter().map(|s| s[1].as_f64().unwrap()).collect();
    assert!(
        shares.iter().all(|&s| s >= 0.0) && shares.iter().sum::<f64>() <= 1.0 + 1e-6,
        "stage shares {shares:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `wgsph bench --rounds` times every configuration in rounds taken in turn: each row holds
/// every round's ms per step and counts the steps of all of them.
#[test]
fn bench_rounds_take_turns_and_count_every_step() {
    let dir = temp_dir("cli-bench-rounds");
    let scene = write_scene(&dir, TINY);
    let o = wgsph()
        .args([
            "bench",
            scene.to_str().unwrap(),
            "--backend",
            "cpu,cpu",
            "--steps",
            "2",
            "--warmup",
            "1",
            "--rounds",
            "3",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 2);
    for row in &rows {
        assert_eq!(row["steps"], 6);
        let rounds = row["round_ms"].as_array().unwrap();
        assert_eq!(rounds.len(), 3);
        assert!(rounds.iter().all(|r| r.as_f64().unwrap() > 0.0));
    }
    let o = wgsph()
        .args(["bench", scene.to_str().unwrap(), "--rounds", "0"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--rounds"));
    let _ = std::fs::remove_dir_all(&dir);
}
