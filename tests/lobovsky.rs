//! Lobovsky et al. 2014 (H = 0.3 m) in the full tank: `wgsph validate lobovsky` runs the
//! `lobovsky` preset and compares its probes with the experiment (tests/data/, provenance in
//! the headers; `wgsph::validate`). Asserted at r = 10 mm, the coarsest of 10 / 7.5 / 5 mm that
//! agrees with the finer two (README): the water levels at H1–H3 within 0.05 H (mean absolute
//! difference over T ≤ 7) and the first impact at the 3 mm sensor within 5 % in T. The mean
//! pressure after the impact is reported; it is not yet within the 20 % (README, Known
//! problems).

mod common;
use common::temp_dir;

#[test]
fn lobovsky_water_levels_and_impact_time() {
    let out = temp_dir("lobovsky").join("out");
    let o = common::wgsph()
        .args(["validate", "lobovsky", "--particle-radius", "0.01", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout).to_string(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    );
    eprint!("{stdout}");
    // Exits non-zero exactly when a row says FAIL, and names the failed rows (today the mean
    // wall pressure after the impact, docs/known-problems.md).
    let fails: Vec<&str> = stdout.lines().filter(|l| l.ends_with("FAIL")).collect();
    assert_eq!(o.status.success(), fails.is_empty(), "{stderr}");
    for line in &fails {
        let probe = line.split_whitespace().next().unwrap();
        assert!(
            stderr.contains("validation failed") && stderr.contains(probe),
            "{stderr}"
        );
    }
    let rows = report_rows(&out);
    let find = |probe: &str, metric: &str| {
        rows.iter()
            .find(|r| r[0] == probe && r[1].starts_with(metric))
            .unwrap_or_else(|| panic!("no row {probe} {metric}"))
    };
    for g in ["H1", "H2", "H3"] {
        let r = find(g, "mean h/H");
        let d: f64 = r[4].parse().unwrap();
        assert!(d < 0.05, "{g}: mean |Δh| = {d} H");
        assert_eq!(r[6], "pass");
    }
    let r = find("P1", "first impact");
    let d: f64 = r[4].parse().unwrap();
    assert!(d.abs() < 0.05, "P1 impact {} against {}", r[2], r[3]);
    for f in [
        "validation.md",
        "validation.png",
        "run/probes.csv",
        "run/probes.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // The report names the settings its wall pressure depends on.
    let report = std::fs::read_to_string(out.join("validation.md")).unwrap();
    assert!(
        report.contains("(the cubic lattice, ν = 0 m²/s, shifting 0, the adaptive Δt at CFL 0.4)"),
        "{report}"
    );
    // Bad input is refused before the run, naming what is wrong: an unknown case (and the ones
    // there are), a negative viscosity, a negative Smagorinsky constant, a CFL number outside
    // (0, 1].
    assert!(refusal(&["koshizuka"]).contains("lobovsky"));
    let err = refusal(&["lobovsky", "--viscosity", "-1e-4"]);
    assert!(err.contains("viscosity"), "{err}");
    let err = refusal(&["lobovsky", "--smagorinsky", "-0.1"]);
    assert!(
        err.contains("physics.smagorinsky = -0.1") && err.contains("[0, 1]"),
        "{err}"
    );
    let err = refusal(&["lobovsky", "--cfl", "1.5"]);
    assert!(
        err.contains("time.cfl = 1.5") && err.contains("(0, 1]"),
        "{err}"
    );
}

/// On the BCC crystal with particle shifting (`--lattice bcc --shifting 6`), at the preset's
/// r = 5 mm, the two sensors meet the wall-pressure bar of `docs/wall-pressure.md`: window
/// means at most 1.05 ρ0 g H and noise at most 0.15 ρ0 g H, with the levels and the impact
/// still passing (measured 1.017 / 0.123 at P1, 0.903 / 0.083 at P2; the default lattice
/// reads 1.14 / 0.53). That is at the default CFL 0.4: the mean rises as the step shrinks, to
/// 1.065 at CFL 0.1 and 1.086 at a fixed 0.2 ms
/// (`docs/wall-pressure.md#the-adaptive-step-is-what-parts-from-the-fixed-ones`). About 45 s
/// on two cores.
#[test]
fn on_the_bcc_crystal_with_shifting_the_sensors_meet_the_pressure_bar() {
    let out = temp_dir("lobovsky-bcc").join("out");
    let o = common::wgsph()
        .args([
            "validate",
            "lobovsky",
            "--lattice",
            "bcc",
            "--shifting",
            "6",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    eprint!("{stdout}");
    let rows = report_rows(&out);
    let value = |probe: &str, metric: &str| -> f64 {
        rows.iter()
            .find(|r| r[0] == probe && r[1].starts_with(metric))
            .unwrap_or_else(|| panic!("no row {probe} {metric}"))[2]
            .parse()
            .unwrap()
    };
    for p in ["P1", "P2"] {
        let (mean, noise) = (value(p, "mean p"), value(p, "noise"));
        assert!(mean <= 1.05, "{p}: window mean {mean} ρ0 g H");
        assert!(noise <= 0.15, "{p}: noise {noise} ρ0 g H");
    }
    for line in stdout
        .lines()
        .filter(|l| l.starts_with('H') || l.contains("first impact"))
    {
        if line.starts_with("H4") {
            continue;
        }
        assert!(line.ends_with("pass"), "{line}");
    }
}

/// `validation.csv`'s rows under `out`: probe, metric (unquoted), then its values.
fn report_rows(out: &std::path::Path) -> Vec<Vec<String>> {
    let csv = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    csv.lines()
        .skip(1)
        .map(|l| {
            // The metric is quoted and may hold commas.
            let (probe, rest) = l.split_once(",\"").unwrap();
            let (metric, values) = rest.split_once("\",").unwrap();
            let mut v = vec![probe.to_string(), metric.to_string()];
            v.extend(values.split(',').map(String::from));
            v
        })
        .collect()
}

/// `wgsph validate ARGS` into a fresh folder, which must fail: its stderr.
fn refusal(args: &[&str]) -> String {
    let o = common::wgsph()
        .arg("validate")
        .args(args)
        .arg("--out")
        .arg(temp_dir("validate-refused"))
        .output()
        .unwrap();
    assert!(!o.status.success(), "validate {args:?} ran");
    String::from_utf8_lossy(&o.stderr).to_string()
}
