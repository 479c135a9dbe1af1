//! `wgsph sweep --quick` writes the CSV, the Markdown table and the plot, and its numbers obey
//! the physics: a tighter η or a faster speed of sound gives less compression.

mod common;

/// The sweep's tank: 192 particles, 0.08 s.
fn tiny() -> String {
    common::tank(
        [0.3, 0.12, 0.03],
        [[0.0, 0.0, 0.0], [0.08, 0.08, 0.03]],
        "[time]\nend = 0.08",
    )
}

#[test]
fn quick_sweep_writes_its_report_and_errors_fall_with_eta_and_c() {
    let case = common::Case::new("sweep", &tiny());
    let out = case.at("out");
    let sweep = || {
        let mut c = common::wgsph();
        c.args(["sweep", case.scene.to_str().unwrap(), "--quick", "--out"])
            .arg(&out);
        common::outcome(c)
    };
    let (ok, stderr) = sweep();
    assert!(ok, "{stderr}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "solver",
        "setting",
        "cfl",
        "steps",
        "dt_mean",
        "iterations_mean",
        "iterations_max",
        "density_error_mean",
        "density_error_max",
        "deviation",
        "wall_per_sim_second",
    ] {
        assert!(header.contains(&col), "column {col} missing");
    }
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 9, "3 η × 2 CFL + 3 speeds of sound");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let num = |r: &Vec<String>, name: &str| r[col(name)].parse::<f64>().unwrap();
    let pick = |solver: &str, cfl: f64| -> Vec<&Vec<String>> {
        rows.iter()
            .filter(|r| r[0] == solver && num(r, "cfl") == cfl)
            .collect()
    };
    // IISPH at λ = 0.4, η = 1 %, 0.1 %, 0.01 %: mean compression falls, iterations rise.
    let iisph = pick("iisph", 0.4);
    for w in iisph.windows(2) {
        assert!(
            num(w[1], "density_error_mean") < num(w[0], "density_error_mean"),
            "{w:?}"
        );
        assert!(
            num(w[1], "iterations_mean") > num(w[0], "iterations_mean"),
            "{w:?}"
        );
    }
    // WCSPH, c = 5, 10, 20 √(2gH): compression falls, steps rise (Δt ∝ 1/c), no iterations.
    let wcsph = pick("wcsph", 0.4);
    for w in wcsph.windows(2) {
        assert!(
            num(w[1], "density_error_mean") < num(w[0], "density_error_mean"),
            "{w:?}"
        );
        assert!(num(w[1], "steps") > 1.5 * num(w[0], "steps"), "{w:?}");
    }
    assert!(wcsph.iter().all(|r| num(r, "iterations_max") == 0.0));
    // The reference (finest IISPH) has zero deviation.
    assert_eq!(num(iisph[2], "deviation"), 0.0);
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(md.contains("| iisph | eta=0.001 |") && md.contains("●"));
    let (_, w, h) = wgsph::export::png::read(&out.join("speed_vs_error.png")).unwrap();
    assert_eq!((w, h), (1400, 650));
    // A second sweep into the same folder is refused without --overwrite.
    let (ok, stderr) = sweep();
    assert!(!ok && stderr.contains("--overwrite"), "{stderr}");
}

/// A CFL number that `time.dt_max` caps does not change the run: the sweep names such a row
/// as the same run as the earlier one, and counts it once (not on the Pareto front).
#[test]
fn runs_that_dt_max_makes_identical_are_counted_once() {
    let scene = tiny().replace("end = 0.08", "end = 0.08\ndt_max = 0.001");
    let case = common::Case::new("sweep-capped", &scene);
    let out = case.at("out");
    let mut c = common::wgsph();
    c.args(["sweep", case.scene.to_str().unwrap(), "--quick", "--out"])
        .arg(&out);
    let (ok, stderr) = common::outcome(c);
    assert!(ok, "{stderr}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let same = header.iter().position(|h| *h == "same_as").unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // Rows 0–2: IISPH at CFL 0.4; 3–5 the same η at CFL 0.8, every step capped at 1 ms.
    for k in 0..3 {
        assert_eq!(rows[k][same], "", "row {k}");
        assert_eq!(
            rows[3 + k][same],
            k.to_string(),
            "row {}: {:?}",
            3 + k,
            rows[3 + k]
        );
    }
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert_eq!(md.matches("the run of CFL 0.4").count(), 3, "{md}");
}
