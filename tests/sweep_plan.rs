//! `wgsph sweep --plan`: the grid as a folder of `wgsph run` commands that any runner can
//! execute (here `xargs -P 2` over `task.sh`), collected into the report the in-process sweep
//! writes; a killed run and a broken one are named by `--collect`, and running the plan again
//! redoes only those two.

use std::path::Path;
use std::process::Command;

mod common;

/// The sweep's tank: 192 particles, to `end` seconds.
fn tank(end: f64) -> String {
    common::tank(
        [0.3, 0.12, 0.03],
        [[0.0, 0.0, 0.0], [0.08, 0.08, 0.03]],
        &format!("[time]\nend = {end}"),
    )
}

/// `wgsph sweep ARGS…`: whether it succeeded, and its stderr.
fn sweep(args: &[&str]) -> (bool, String) {
    let mut c = common::wgsph();
    c.arg("sweep").args(args);
    common::outcome(c)
}

/// Runs tasks `tasks` of the plan in `dir` two at a time, as a cluster's array would.
fn run_tasks(dir: &Path, tasks: &[usize]) {
    let list: String = tasks.iter().map(|k| format!("{k}\n")).collect();
    let mut c = Command::new("sh");
    c.arg("-c").arg(format!(
        "printf '{}' | xargs -P 2 -n 1 sh '{}/task.sh'",
        list.replace('\n', "\\n"),
        dir.display()
    ));
    // A task that fails exits non-zero, and so does xargs: the outcome is read from collect.
    c.status().unwrap();
}

/// A table's lines with the named columns left out (a CSV's by commas, a Markdown table's by
/// bars): what may differ between two sweeps of the same grid is how long they took.
fn without_columns(text: &str, sep: char, drop: &[usize]) -> String {
    text.lines()
        .map(|l| {
            if !l.contains(sep) {
                return l.to_string();
            }
            l.split(sep)
                .enumerate()
                .filter(|(k, _)| !drop.contains(k))
                .map(|(_, f)| f)
                .collect::<Vec<_>>()
                .join(&sep.to_string())
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The report of a sweep folder, less its wall times (the CSV's `wall_per_sim_second`, the
/// Markdown's wall column and the Pareto marks that follow from it).
fn report(dir: &Path) -> (String, String) {
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let wall = csv
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == "wall_per_sim_second")
        .unwrap();
    let md = std::fs::read_to_string(dir.join("sweep.md")).unwrap();
    // | solver | … | wall s per sim s | escaped | Pareto |: fields 9 and 11 after the first bar.
    (
        without_columns(&csv, ',', &[wall]),
        without_columns(&md, '|', &[9, 11]),
    )
}

#[test]
fn a_plan_run_by_a_local_runner_collects_to_the_in_process_report() {
    let case = common::Case::new("sweep-plan", &tank(0.08));
    let scene = case.scene.to_str().unwrap();
    let (here, plan) = (case.at("here"), case.at("plan"));
    let (ok, err) = sweep(&[scene, "--quick", "--out", here.to_str().unwrap()]);
    assert!(ok, "{err}");
    let (ok, err) = sweep(&[scene, "--quick", "--plan", plan.to_str().unwrap()]);
    assert!(ok, "{err}");
    // The plan: a header and 9 jobs, an array of 9 tasks, nothing run yet.
    let jobs = std::fs::read_to_string(plan.join("jobs.tsv")).unwrap();
    assert_eq!(jobs.lines().count(), 10, "{jobs}");
    assert!(jobs
        .lines()
        .skip(1)
        .all(|l| l.contains(" run ") && l.contains("--continue")));
    let sbatch = std::fs::read_to_string(plan.join("sweep.sbatch")).unwrap();
    assert!(sbatch.contains("#SBATCH --array=0-8\n"), "{sbatch}");
    assert!(std::fs::read_dir(plan.join("runs"))
        .unwrap()
        .next()
        .is_none());
    run_tasks(&plan, &(0..9).collect::<Vec<_>>());
    let (ok, err) = sweep(&["--collect", plan.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(err.contains("9 of 9 runs collected"), "{err}");
    // Deterministic runs: the same report, apart from how long each run took.
    let (csv_here, md_here) = report(&here);
    let (csv_plan, md_plan) = report(&plan);
    assert_eq!(csv_here.lines().count(), 10);
    assert_eq!(csv_plan, csv_here);
    assert_eq!(md_plan, md_here);
}

/// Sends `signal` to task `k` of the plan once its run has written its first checkpoint.
fn cut_after_first_checkpoint(dir: &Path, k: usize, id: &str, signal: &str) {
    let mut child = Command::new("sh")
        .arg(dir.join("task.sh"))
        .arg(k.to_string())
        .spawn()
        .unwrap();
    let ck = dir.join("runs").join(id).join("checkpoint.bin");
    let start = std::time::Instant::now();
    while !ck.is_file() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "task {k} ended before its first checkpoint"
        );
        assert!(
            start.elapsed().as_secs() < 120,
            "no checkpoint from task {k}"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    // task.sh execs the run, so the child is the run itself.
    Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    child.wait().unwrap();
}

#[test]
fn collect_names_a_killed_and_a_broken_run_and_a_rerun_redoes_only_them() {
    // 0.6 s: the finest WCSPH run takes thousands of steps, so it is still running when its
    // first checkpoint (at a tenth of the run) appears and it is killed.
    let case = common::Case::new("sweep-fail", &tank(0.6));
    let plan = case.at("plan");
    let (ok, err) = sweep(&[
        case.scene.to_str().unwrap(),
        "--quick",
        "--plan",
        plan.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let jobs_path = plan.join("jobs.tsv");
    let jobs = std::fs::read_to_string(&jobs_path).unwrap();
    let ids: Vec<String> = jobs
        .lines()
        .skip(1)
        .map(|l| l.split('\t').nth(1).unwrap().to_string())
        .collect();
    // Task 1's scene is broken: a copy of the scene whose domain is inside out.
    let broken = case.at("broken.toml");
    std::fs::write(
        &broken,
        tank(0.6).replace("max = [0.3, 0.12, 0.03]", "max = [-0.3, 0.12, 0.03]"),
    )
    .unwrap();
    let canonical = std::fs::canonicalize(&case.scene).unwrap();
    let scene = canonical.to_str().unwrap();
    assert!(jobs.contains(scene), "{jobs}");
    let edited: String = jobs
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k == 2 {
                l.replacen(scene, broken.to_str().unwrap(), 1) + "\n"
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    std::fs::write(&jobs_path, &edited).unwrap();
    // Task 8 (the finest WCSPH run) is killed after its first checkpoint; task 7 is asked to
    // stop (SIGTERM, as a scheduler's time limit does) and writes a checkpoint as it stops.
    cut_after_first_checkpoint(&plan, 8, &ids[8], "-KILL");
    cut_after_first_checkpoint(&plan, 7, &ids[7], "-TERM");
    run_tasks(&plan, &(0..7).collect::<Vec<_>>());
    let (ok, err) = sweep(&["--collect", plan.to_str().unwrap()]);
    assert!(!ok, "collect must fail while runs are missing: {err}");
    assert!(err.contains("6 of 9 runs collected"), "{err}");
    let md = std::fs::read_to_string(plan.join("sweep.md")).unwrap();
    let line = |id: &str| {
        md.lines()
            .find(|l| l.starts_with(&format!("- `{id}`")))
            .unwrap_or_else(|| panic!("{id} not named in:\n{md}"))
            .to_string()
    };
    let why_broken = line(&ids[1]);
    assert!(
        why_broken.contains("failed") && why_broken.contains("domain is -0.3000 m along axis x"),
        "{why_broken}"
    );
    let why_killed = line(&ids[8]);
    assert!(
        why_killed.contains("cut at t = ") && why_killed.contains("resumes"),
        "{why_killed}"
    );
    let why_stopped = line(&ids[7]);
    assert!(
        why_stopped.contains("stopped at t = ") && why_stopped.contains("resumes"),
        "{why_stopped}"
    );
    for id in [&ids[1], &ids[7], &ids[8]] {
        assert!(err.contains(id.as_str()), "{id} not in the error: {err}");
    }
    assert_eq!(
        std::fs::read_to_string(plan.join("sweep.csv"))
            .unwrap()
            .lines()
            .count(),
        7
    );
    // Mend the scene and run every task again: the six finished runs are left as they are.
    std::fs::write(&jobs_path, &jobs).unwrap();
    let summary = |id: &str| std::fs::read(plan.join("runs").join(id).join("summary.json")).ok();
    let before: Vec<_> = ids.iter().map(|id| summary(id)).collect();
    run_tasks(&plan, &(0..9).collect::<Vec<_>>());
    for (k, id) in ids.iter().enumerate() {
        let log = std::fs::read_to_string(plan.join("logs").join(format!("{id}.log"))).unwrap();
        let last = log.rsplit("== wgsph task ").next().unwrap();
        match k {
            1 => assert!(last.contains("running scene"), "task {k}: {last}"),
            7 | 8 => assert!(last.contains("resuming scene"), "task {k}: {last}"),
            _ => {
                assert!(last.contains("nothing to do"), "task {k}: {last}");
                assert_eq!(summary(id), before[k], "task {k} rewrote its summary");
            }
        }
    }
    let (ok, err) = sweep(&["--collect", plan.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(err.contains("9 of 9 runs collected"), "{err}");
    // The resumed runs end where an uncut run does: the same steps and final state as a
    // fresh plan's, run whole.
    let whole = case.at("whole");
    let (ok, err) = sweep(&[scene, "--quick", "--plan", whole.to_str().unwrap()]);
    assert!(ok, "{err}");
    run_tasks(&whole, &[7, 8]);
    for k in [7, 8] {
        let read = |dir: &Path| {
            let s: serde_json::Value = serde_json::from_slice(
                &std::fs::read(dir.join("runs").join(&ids[k]).join("summary.json")).unwrap(),
            )
            .unwrap();
            (s["steps"].clone(), s["compression_max"].clone())
        };
        assert_eq!(read(&plan), read(&whole), "task {k}");
        let ck = |dir: &Path| {
            wgsph::export::checkpoint::read(&dir.join("runs").join(&ids[k]))
                .unwrap()
                .solver
                .positions
        };
        assert_eq!(ck(&plan), ck(&whole), "task {k}: final positions");
    }
}

/// Whether a Slurm cluster answers here (`scripts/slurm-local.sh start` runs one on localhost);
/// with `WGSPH_REQUIRE_SLURM=1`, as `.ci/run` sets after starting it, one must.
fn slurm() -> bool {
    let up = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .is_ok_and(|o| o.status.success() && !o.stdout.is_empty());
    if !up {
        assert!(
            std::env::var("WGSPH_REQUIRE_SLURM").map_or(true, |v| v != "1"),
            "WGSPH_REQUIRE_SLURM=1 but no Slurm cluster answers (start one with scripts/slurm-local.sh start)"
        );
        eprintln!("no Slurm cluster answers here: the array-job test is skipped (scripts/slurm-local.sh start runs one)");
    }
    up
}

/// `sbatch --wait ARGS… sweep.sbatch` of the plan in `dir`.
fn submit(dir: &Path, args: &[&str]) {
    let o = Command::new("sbatch")
        .arg("--wait")
        .args(args)
        .arg(dir.join("sweep.sbatch"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "sbatch: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn a_slurm_array_runs_the_plan_and_a_resubmission_finishes_it() {
    if !slurm() {
        return;
    }
    let case = common::Case::new("sweep-slurm", &tank(0.08));
    let scene = case.scene.to_str().unwrap();
    let (here, plan) = (case.at("here"), case.at("plan"));
    let (ok, err) = sweep(&[scene, "--quick", "--out", here.to_str().unwrap()]);
    assert!(ok, "{err}");
    let (ok, err) = sweep(&[
        scene,
        "--quick",
        "--plan",
        plan.to_str().unwrap(),
        "--cpus-per-task",
        "1",
        "--time",
        "0:10:00",
    ]);
    assert!(ok, "{err}");
    // The first four tasks only: collect names the other five as never run.
    submit(&plan, &["--array=0-3"]);
    let (ok, err) = sweep(&["--collect", plan.to_str().unwrap()]);
    assert!(!ok && err.contains("4 of 9 runs collected"), "{err}");
    let md = std::fs::read_to_string(plan.join("sweep.md")).unwrap();
    assert_eq!(md.matches("not run yet").count(), 5, "{md}");
    // The whole array: the four finished tasks do nothing, the report is the in-process one.
    submit(&plan, &[]);
    let (ok, err) = sweep(&["--collect", plan.to_str().unwrap()]);
    assert!(ok && err.contains("9 of 9 runs collected"), "{err}");
    assert_eq!(report(&plan), report(&here));
    let log = std::fs::read_to_string(
        std::fs::read_dir(plan.join("logs"))
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .find(|p| p.to_string_lossy().contains("000-"))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(log.matches("== wgsph task 0").count(), 2, "{log}");
    assert!(log.contains("nothing to do"), "{log}");
}

/// `wgsph run --continue` finishes only its own run: the same settings do nothing, a later end
/// time resumes, other settings or a folder of other files are refused by name.
#[test]
fn run_continue_takes_up_only_its_own_run() {
    let case = common::Case::new("continue", &tank(0.04));
    let go = |args: &[&str]| {
        let mut c = case.command("out", "cpu", &["--continue", "--no-frames"]);
        c.args(args);
        common::outcome(c)
    };
    let (ok, err) = go(&["--eta", "0.01"]);
    assert!(ok && err.contains("running scene"), "{err}");
    let mut c = case.command(
        "out",
        "cpu",
        &["--continue", "--no-frames", "--eta", "0.01"],
    );
    let o = c.output().unwrap();
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && said.contains("nothing to do"),
        "{said}"
    );
    let (ok, err) = go(&["--eta", "0.001"]);
    assert!(
        !ok && err.contains("holds a run of other settings"),
        "{err}"
    );
    let (ok, err) = go(&["--eta", "0.01", "--end-time", "0.06"]);
    assert!(ok && err.contains("resuming scene"), "{err}");
    assert!((common::summary(&case.at("out")).sim_time - 0.06).abs() < 1e-9);
    std::fs::create_dir_all(case.at("other")).unwrap();
    std::fs::write(case.at("other").join("notes.txt"), "mine").unwrap();
    let mut c = case.command("other", "cpu", &["--continue"]);
    let (ok, err) = {
        c.arg("--no-frames");
        common::outcome(c)
    };
    assert!(
        !ok && err.contains("holds no run that --continue can finish"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(case.at("other").join("notes.txt")).unwrap(),
        "mine"
    );
}
