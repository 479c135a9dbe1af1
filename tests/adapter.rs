//! `--adapter N|NAME` and the scheduler's variables: a bad value is an error that lists the
//! adapters there are, the flag wins over the environment, and `CUDA_VISIBLE_DEVICES` wins over
//! Slurm's variables (docs/method.md#choosing-the-adapter).

mod common;

/// The variables that choose an adapter, cleared so that the caller's environment does not.
const CHOOSERS: [&str; 7] = [
    "WGSPH_ADAPTER",
    "WGPU_ADAPTER_NAME",
    "CUDA_VISIBLE_DEVICES",
    "SLURM_STEP_GPUS",
    "SLURM_JOB_GPUS",
    "ROCR_VISIBLE_DEVICES",
    "GPU_DEVICE_ORDINAL",
];

/// A one-step GPU run of a small tank with `args` and the variables `env`: success, stderr
/// and the summary's adapter name.
fn run(case: &common::Case, args: &[&str], env: &[(&str, &str)]) -> (bool, String, String) {
    let mut c = case.command("out", "gpu", &["--overwrite", "--end-time", "0.005"]);
    c.args(args);
    for v in CHOOSERS {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    let (ok, err) = common::outcome(c);
    let name = if ok {
        common::summary(&case.at("out"))
            .adapter
            .map(|a| a.name)
            .unwrap_or_default()
    } else {
        String::new()
    };
    (ok, err, name)
}

fn tank(name: &str) -> common::Case {
    common::Case::new(
        name,
        &common::tank([0.1, 0.1, 0.04], [[0.0, 0.0, 0.0], [0.04, 0.04, 0.04]], ""),
    )
}

#[test]
fn bad_adapters_are_errors_that_list_the_adapters() {
    let case = tank("adapter-bad");
    let (ok, err, _) = run(&case, &["--adapter", "99"], &[]);
    assert!(!ok && err.contains("--adapter 99: wgsph sees"), "{err}");
    assert!(err.contains("numbered from 0"), "{err}");
    let (ok, err, _) = run(&case, &["--adapter", "no-such-gpu"], &[]);
    assert!(
        !ok && err.contains("--adapter no-such-gpu matches no adapter's name; the adapters are:"),
        "{err}"
    );
    let mut c = case.command("cpu", "cpu", &["--adapter", "0"]);
    c.env_remove("WGSPH_ADAPTER");
    let (ok, err) = common::outcome(c);
    assert!(!ok && err.contains("--backend cpu runs no GPU"), "{err}");
    // A scheduler's index beyond the adapters there are names the variable and the way out.
    for var in ["CUDA_VISIBLE_DEVICES", "SLURM_JOB_GPUS", "SLURM_STEP_GPUS"] {
        let (ok, err, _) = run(&case, &[], &[(var, "7,8")]);
        assert!(
            !ok && err.contains(&format!("{var}=7,8 names GPU 7")) && err.contains("--adapter"),
            "{var}: {err}"
        );
    }
}

#[test]
fn the_flag_then_cuda_visible_devices_then_slurm_choose_the_adapter() {
    if common::gpu().is_none() {
        return;
    }
    let case = tank("adapter-env");
    let (ok, err, default) = run(&case, &[], &[]);
    assert!(ok, "{err}");
    assert!(!err.contains("chosen by"), "{err}");
    // Adapter 0 is the one a single-adapter machine has, and the one task 0 of a node gets.
    let (ok, err, by_index) = run(&case, &["--adapter", "0"], &[]);
    assert!(ok && err.contains("chosen by --adapter 0"), "{err}");
    let (ok, err, by_cuda) = run(&case, &[], &[("CUDA_VISIBLE_DEVICES", "0")]);
    assert!(
        ok && err.contains("chosen by CUDA_VISIBLE_DEVICES=0"),
        "{err}"
    );
    let (ok, err, by_slurm) = run(&case, &[], &[("SLURM_STEP_GPUS", "0")]);
    assert!(ok && err.contains("chosen by SLURM_STEP_GPUS=0"), "{err}");
    assert_eq!(by_cuda, by_index);
    assert_eq!(by_slurm, by_index);
    // The flag wins over the scheduler, the CUDA variable over Slurm's, and a GPU's UUID
    // (no index) is passed over for the next rule.
    let (ok, err, _) = run(&case, &["--adapter", "0"], &[("CUDA_VISIBLE_DEVICES", "7")]);
    assert!(ok && err.contains("chosen by --adapter 0"), "{err}");
    let (ok, err, _) = run(
        &case,
        &[],
        &[("CUDA_VISIBLE_DEVICES", "0"), ("SLURM_JOB_GPUS", "7")],
    );
    assert!(
        ok && err.contains("chosen by CUDA_VISIBLE_DEVICES=0"),
        "{err}"
    );
    let (ok, err, _) = run(
        &case,
        &[],
        &[
            ("CUDA_VISIBLE_DEVICES", "GPU-8f7e"),
            ("SLURM_JOB_GPUS", "0"),
        ],
    );
    assert!(ok && err.contains("chosen by SLURM_JOB_GPUS=0"), "{err}");
    // By a part of its name, in any case.
    let part = by_index.split_whitespace().next().unwrap().to_uppercase();
    let (ok, err, by_name) = run(&case, &["--adapter", &part], &[]);
    assert!(
        ok && err.contains(&format!("chosen by --adapter {part}")),
        "{err}"
    );
    assert_eq!(by_name, by_index);
    eprintln!("default adapter {default}; adapter 0 {by_index}");
}
