//! The `wgsph` command: outputs, refusals and error messages.

mod common;
use common::{outcome, summary, wgsph, Case};

use wgsph::export::ply::decode;

const TINY: &str = include_str!("scenes/cli.toml");

#[test]
fn run_writes_frames_stats_and_summary() {
    let case = Case::new("cli-run", TINY);
    let (out, _) = case.run("out", &[]);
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
        assert_eq!(r.len(), 14);
        assert_eq!(r[0] as usize, k);
        assert!(
            (r[1] - k as f64 / 50.0).abs() < 1e-6,
            "frame {k} at t = {}",
            r[1]
        );
    }
    let summary = summary(&out);
    assert_eq!(summary.scene, "tiny");
    assert_eq!(summary.backend, "cpu");
    assert_eq!(summary.solver, "iisph");
    assert_eq!(summary.fluid_particles, 90);
    assert_eq!(summary.frames, 6);
    assert!((summary.sim_time - 0.1).abs() < 1e-9);
    assert_eq!(summary.steps, rows[5][2] as u64);
    common::no_temp_files(&out);
}

/// A run whose stdout and stderr are closed (`wgsph run | head`, a closed terminal) finishes
/// and writes all its files; the closing line names every file the run wrote.
#[test]
fn a_closed_pipe_costs_no_output() {
    let case = Case::new("cli-pipe", TINY);
    let mut child = case
        .command("out", "cpu", &[])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert!(status.success(), "exit {status} with the pipes closed");
    let out = case.at("out");
    for f in [
        "summary.json",
        "stats.csv",
        "checkpoint.bin",
        "plots.png",
        "frames/frame_00005.ply",
    ] {
        assert!(out.join(f).exists(), "{f} missing after a closed pipe");
    }
    assert_eq!(summary(&out).frames, 6);

    // With the pipes open, the closing line lists what is there.
    let o = case.command("listed", "cpu", &[]).output().unwrap();
    let line = String::from_utf8_lossy(&o.stdout).into_owned();
    let listed = case.at("listed");
    for entry in std::fs::read_dir(&listed).unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        assert!(
            line.contains(&name),
            "{name} is not in the closing line: {line}"
        );
    }
}

#[test]
fn a_non_empty_output_folder_is_refused_and_left_alone() {
    let case = Case::new("cli-refuse", TINY);
    let out = case.at("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("keep.txt"), b"earlier work").unwrap();
    let (ok, err) = outcome(case.command("out", "cpu", &["--quiet"]));
    assert!(!ok);
    assert!(
        err.contains("is not empty") && err.contains("--overwrite"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(out.join("keep.txt")).unwrap(),
        b"earlier work"
    );
    assert!(!out.join("frames").exists());
}

/// One case of `tests/data/bad_scenes.toml`.
#[derive(serde::Deserialize)]
struct BadScene {
    name: String,
    replace: [String; 2],
    mentions: Vec<String>,
}

#[derive(serde::Deserialize)]
struct BadScenes {
    case: Vec<BadScene>,
}

#[test]
fn bad_scenes_get_one_clear_line() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/bad_scenes.toml");
    let cases: BadScenes = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert!(cases.case.len() >= 19);
    for BadScene {
        name,
        replace: [from, to],
        mentions,
    } in cases.case
    {
        assert!(TINY.contains(&from), "{name}: the edit must apply");
        let case = Case::new(&name, &TINY.replace(&from, &to));
        let (ok, err) = outcome(case.command("out", "auto", &["--quiet"]));
        assert!(!ok, "{name}: must fail");
        assert!(
            !case.at("out").exists(),
            "{name}: a refused scene must not create its output folder"
        );
        let first = err.lines().next().unwrap_or("");
        assert!(first.starts_with("error: "), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        for n in &mentions {
            assert!(
                err.contains(n.as_str()),
                "{name}: message should mention '{n}': {err}"
            );
        }
    }
}

#[test]
fn a_missing_scene_names_the_presets() {
    let mut run = wgsph();
    run.args(["run", "no-such-scene.toml", "--quiet"]);
    let (ok, err) = outcome(run);
    assert!(!ok);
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

#[test]
fn backend_gpu_runs_and_names_the_adapter() {
    if common::gpu().is_none() {
        return;
    }
    let case = Case::new("cli-gpu", TINY);
    let (ok, stderr) = outcome(case.command("out", "gpu", &[]));
    assert!(ok, "{stderr}");
    let out = case.at("out");
    let summary = summary(&out);
    assert_eq!(summary.backend, "gpu");
    let adapter = summary.adapter.expect("summary.json names the adapter");
    assert!(!adapter.name.is_empty() && !adapter.backend.is_empty());
    assert!(
        stderr.contains(&adapter.name),
        "the run says which adapter: {stderr}"
    );
    assert_eq!(summary.frames, 6);
    let frame = decode(&std::fs::read(out.join("frames/frame_00005.ply")).unwrap()).unwrap();
    assert_eq!(frame.rows.len(), 90);
}

/// With no adapter (here: a backend this machine lacks), `--backend gpu` is a clear error
/// that writes nothing, and `auto` falls back to the CPU path with a note.
#[test]
fn without_an_adapter_gpu_is_an_error_and_auto_falls_back() {
    let case = Case::new("cli-noadapter", TINY);
    let missing = if cfg!(target_os = "macos") {
        "dx12"
    } else {
        "metal"
    };
    let mut gpu = case.command("out", "gpu", &[]);
    gpu.env("WGPU_BACKEND", missing);
    let (ok, stderr) = outcome(gpu);
    assert!(!ok);
    assert!(
        stderr.contains("no GPU adapter") && stderr.contains("--backend cpu"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !case.at("out").exists(),
        "nothing is written on a refused run"
    );

    let mut auto = case.command("out", "auto", &[]);
    auto.env("WGPU_BACKEND", missing);
    let (ok, stderr) = outcome(auto);
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("note: no GPU adapter found; running on the CPU path"),
        "{stderr}"
    );
    let summary = summary(&case.at("out"));
    assert_eq!(summary.backend, "cpu");
    assert_eq!(summary.adapter, None);
}

/// Before set-up a run says what it will cost: its particle counts, memory (with what this
/// machine has) and a wall-time estimate; a CPU run estimated over an hour is refused, with
/// the estimate and nothing written, unless `--yes`.
#[test]
fn a_long_run_says_so_and_needs_yes() {
    let case = Case::new("cli-long", TINY);
    let (ok, stderr) = outcome(case.command("short", "cpu", &[]));
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("about 90 fluid + ")
            && stderr.contains("available")
            && stderr.contains("of wall time"),
        "{stderr}"
    );
    // 10⁶ simulated seconds of 90 particles: hundreds of hours.
    let (ok, stderr) = outcome(case.command("long", "cpu", &["--end-time", "1e6"]));
    assert!(!ok);
    assert!(
        stderr.contains(" h of wall time") && stderr.contains("--yes"),
        "{stderr}"
    );
    assert!(
        !case.at("long").exists(),
        "nothing is written on a refused run"
    );
    // With --yes it starts (and is stopped here).
    let mut child = case
        .command("long", "cpu", &["--end-time", "1e6", "--yes"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let _ = child.kill();
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("running scene 'tiny'"), "{stderr}");
}

/// On a software adapter the device's memory is the host's: a scene whose host part fits but
/// whose host and device parts together do not is refused on the GPU path before set-up
/// (naming both figures), while its scene check passes.
#[test]
fn a_gpu_run_beyond_a_software_adapters_memory_is_refused() {
    let Some(ctx) = common::gpu() else { return };
    let Some(available) = wgsph::footprint::available_memory() else {
        return;
    };
    if !ctx.software {
        return;
    }
    drop(ctx);
    let base = wgsph::Scene::load("dam-break").unwrap();
    // The radius at which the host part is 85 % of what is available (counts go as r⁻³).
    let at = |r: f64| {
        let mut s = base.clone();
        s.physics.particle_radius = r;
        wgsph::footprint::Footprint::of(&s, 1)
    };
    let (mut lo, mut hi) = (1e-4f64, 5e-3f64);
    for _ in 0..40 {
        let mid = (lo * hi).sqrt();
        if at(mid).host_bytes > 0.85 * available {
            lo = mid
        } else {
            hi = mid
        }
    }
    let f = at(hi);
    assert!(
        f.host_bytes + f.device_bytes > available,
        "{f:?} against {available}"
    );
    let r = format!("{hi:.6e}");
    let start = std::time::Instant::now();
    let o = wgsph()
        .args([
            "run",
            "dam-break",
            "--backend",
            "gpu",
            "--quiet",
            "--particle-radius",
            &r,
            "--out",
        ])
        .arg(std::env::temp_dir().join(format!("wgsph-software-mem-{}", std::process::id())))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "accepted: {err}");
    assert!(
        err.contains("software adapter")
            && err.contains("on the device")
            && err.contains("available"),
        "{err}"
    );
    // Refused before sampling millions of particles.
    assert!(
        start.elapsed().as_secs_f64() < 20.0,
        "took {:?}",
        start.elapsed()
    );
}

/// The warning about fluid seeded inside obstacles says how much went into which.
#[test]
fn removed_fluid_is_counted_per_obstacle() {
    let scene = TINY.replace(
        "[physics]",
        "[[obstacle]]\nname = \"step\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.03]\n\
         [[obstacle]]\nmin = [0.03, 0.0, 0.0]\nmax = [0.05, 0.01, 0.03]\n[physics]",
    );
    let case = Case::new("cli-removed", &scene);
    let (_, stderr) = case.run("out", &[]);
    // 2 × 2 × 3 sites under "step", 2 × 1 × 3 under the second.
    assert!(
        stderr.contains(
            "removed 18 fluid particles seeded inside obstacles (12 in \"step\", 6 in obstacle[1])"
        ),
        "{stderr}"
    );
}

/// A machine without a session's runtime folder (`XDG_RUNTIME_DIR`, as on the development
/// machine) probes its Vulkan devices without a word: a run that succeeds prints no `error:`.
#[test]
fn a_run_without_a_runtime_folder_prints_no_error() {
    let case = Case::new("cli-no-runtime-dir", TINY);
    let mut auto = case.command("out", "auto", &["--end-time", "0.02"]);
    auto.env_remove("XDG_RUNTIME_DIR");
    let (ok, stderr) = outcome(auto);
    assert!(ok, "{stderr}");
    assert!(
        !stderr.lines().any(|l| l.starts_with("error")),
        "a successful run printed an error:\n{stderr}"
    );
}

/// An output folder that cannot be created (its parent is a file) is a clear error before any
/// simulation, and the file in the way is left alone.
#[test]
fn an_unwritable_output_folder_is_refused_before_running() {
    let case = Case::new("cli-unwritable", TINY);
    let blocker = case.at("a-file");
    std::fs::write(&blocker, b"keep me").unwrap();
    let (ok, err) = outcome(case.command("a-file/run", "cpu", &[]));
    assert!(!ok);
    // The estimate line, then one error line.
    let last = err.lines().last().unwrap_or("");
    assert!(
        last.starts_with("error: ") && last.contains("--out") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(err.matches("error:").count(), 1, "{err}");
    assert_eq!(std::fs::read(&blocker).unwrap(), b"keep me");
}

/// `wgsph bench SCENE ARGS…`: its JSON rows, asserting success.
fn bench_rows(case: &Case, args: &[&str]) -> Vec<serde_json::Value> {
    let o = wgsph()
        .args(["bench", case.scene.to_str().unwrap()])
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// `wgsph bench --json` prints one row per configuration with the cost and the stage split.
#[test]
fn bench_prints_rows_with_costs_and_stages() {
    let case = Case::new("cli-bench", TINY);
    let args = [
        "--backend",
        "cpu",
        "--steps",
        "3",
        "--warmup",
        "1",
        "--json",
    ];
    let row = &bench_rows(&case, &args)[0];
    assert_eq!(row["backend"], "cpu");
    assert_eq!(row["fluid_particles"], 90);
    assert_eq!(row["steps"], 3);
    assert!(row["ms_per_step"].as_f64().unwrap() > 0.0);
    // The host bytes per particle hold at least the per-particle arrays every step keeps:
    // x, v, v*, a^p and the integrated x, v (12 B each), p, ρ, s_i, a_ii and the error (4 B).
    let host = row["host_bytes_per_particle"].as_f64().unwrap();
    assert!(host >= 6.0 * 12.0 + 5.0 * 4.0, "{host} B per particle");
    assert!(row["device_bytes_per_particle"].is_null());
    // Every stage of the CPU step, each a share of the step's wall time, and the rest as
    // "other": disjoint, so they sum to 1.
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
            "integrate",
            "other (host, waiting)"
        ]
    );
    let shares: Vec<f64> = stages.iter().map(|s| s[1].as_f64().unwrap()).collect();
    assert!(
        shares.iter().all(|&s| s >= 0.0) && (shares.iter().sum::<f64>() - 1.0).abs() < 1e-6,
        "stage shares {shares:?}"
    );
    // The CPU path makes no round trips: its row says so with a dash, not 0.00.
    let o = wgsph()
        .args([
            "bench",
            case.scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--steps",
            "2",
            "--warmup",
            "1",
        ])
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&o.stdout);
    let cpu_row = table
        .lines()
        .find(|l| l.starts_with("| cpu |"))
        .expect("a cpu row");
    let cells: Vec<&str> = cpu_row.split('|').map(str::trim).collect();
    assert_eq!(cells[10], "–", "round trips/step on the CPU: {cpu_row}");
}

/// `wgsph bench --rounds` times every configuration in rounds taken in turn: each row holds
/// every round's ms per step and counts the steps of all of them.
#[test]
fn bench_rounds_take_turns_and_count_every_step() {
    let case = Case::new("cli-bench-rounds", TINY);
    let args = [
        "--backend",
        "cpu,cpu",
        "--steps",
        "2",
        "--warmup",
        "1",
        "--rounds",
        "3",
        "--json",
    ];
    let rows = bench_rows(&case, &args);
    assert_eq!(rows.len(), 2);
    for row in &rows {
        assert_eq!(row["steps"], 6);
        let rounds = row["round_ms"].as_array().unwrap();
        assert_eq!(rounds.len(), 3);
        assert!(rounds.iter().all(|r| r.as_f64().unwrap() > 0.0));
    }
    let o = wgsph()
        .args(["bench", case.scene.to_str().unwrap(), "--rounds", "0"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--rounds"));
}

/// The CPU path's frames and statistics do not depend on how many threads rayon runs: every
/// sum is taken in fixed chunks in the sorted order (`cpu/reduce.rs`), so 1, 2 and 4 threads
/// write the same bytes. 2,737 particles (more than ten chunks) with viscosity, 0.15 s.
#[test]
fn cpu_runs_are_byte_identical_at_any_thread_count() {
    let case = Case::new(
        "cli-threads",
        "name = \"threads\"\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [0.3, 0.2, 0.05]\n\
         [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.12, 0.16, 0.05]\n[physics]\n\
         particle_radius = 0.0035\nviscosity = 0.01\n[time]\nend = 0.15\n[output]\nfps = 20\n",
    );
    let files = |threads: &str| {
        let out = format!("out-{threads}");
        let o = case
            .command(&out, "cpu", &["--quiet"])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let dir = case.at(&out);
        let mut names: Vec<_> = std::fs::read_dir(dir.join("frames"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        names.sort();
        names.push(dir.join("stats.csv"));
        let bytes: Vec<(String, Vec<u8>)> = names
            .iter()
            .map(|p| {
                (
                    p.file_name().unwrap().to_string_lossy().into(),
                    std::fs::read(p).unwrap(),
                )
            })
            .collect();
        bytes
    };
    let one = files("1");
    assert_eq!(one.len(), 5, "frames 0–3 and stats.csv");
    let frame = decode(&one[1].1).unwrap();
    // The domain is not a whole number of spacings, so the block lies on the walls' stretched
    // lattice: 17 × 23 × 7 sites (`lattice::cubic_steps`).
    assert_eq!(frame.rows.len(), 2737);
    for threads in ["2", "4"] {
        let other = files(threads);
        for ((name, a), (_, b)) in one.iter().zip(&other) {
            assert!(a == b, "{name} differs between 1 and {threads} threads");
        }
        assert_eq!(one.len(), other.len());
    }
}
