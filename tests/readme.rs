//! The README is a user's manual that stays true: every file it names exists, every command in
//! its code blocks parses, and it stays short and free of the work's history.

mod common;

use std::path::Path;

const README: &str = include_str!("../README.md");

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The backquoted spans and link targets of a Markdown text.
fn spans_and_links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (k, part) in text.split('`').enumerate() {
        if k % 2 == 1 && !part.contains('\n') {
            out.push(part.to_string());
        }
    }
    for part in text.split("](").skip(1) {
        if let Some(end) = part.find(')') {
            out.push(part[..end].to_string());
        }
    }
    out
}

/// The headings of a Markdown file as GitHub's anchors.
fn anchors(text: &str) -> Vec<String> {
    text.lines()
        .filter(|l| l.starts_with('#'))
        .map(|l| {
            l.trim_start_matches('#')
                .trim()
                .to_lowercase()
                .chars()
                .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
                .map(|c| if c == ' ' { '-' } else { c })
                .collect()
        })
        .collect()
}

/// Every file or folder of the repository the README names: paths under its folders, files
/// at its top, and WGSL files by name (in `shaders/` or `shaders/helpers/`); with a `#anchor`,
/// the heading too. Placeholders (`<stage>`) and a run's outputs are not paths here.
#[test]
fn every_path_the_readme_names_exists() {
    let folders = [
        "src/", "tests/", "docs/", "scripts/", "shaders/", "benches/", "scenes/", "assets/", ".ci/",
    ];
    let mut checked = 0;
    for span in spans_and_links(README) {
        let (path, anchor) = match span.split_once('#') {
            Some((p, a)) => (p.to_string(), Some(a.to_string())),
            None => (span.clone(), None),
        };
        if path.contains('<') || path.contains(' ') || path.contains('*') {
            continue;
        }
        let candidates: Vec<String> = if folders.iter().any(|f| path.starts_with(f))
            || ["BENCHMARKS.md", "Cargo.toml", "README.md"].contains(&path.as_str())
        {
            vec![path.clone()]
        } else if path.ends_with(".wgsl") && !path.contains('/') {
            vec![format!("shaders/{path}"), format!("shaders/helpers/{path}")]
        } else {
            continue;
        };
        let found = candidates.iter().find(|c| root().join(c).exists());
        let found = found.unwrap_or_else(|| panic!("README names {span}, which does not exist"));
        if let Some(anchor) = anchor {
            let text = std::fs::read_to_string(root().join(found)).unwrap();
            assert!(
                anchors(&text).contains(&anchor),
                "README links {span}: {found} has no heading #{anchor}"
            );
        }
        checked += 1;
    }
    assert!(
        checked > 40,
        "only {checked} paths found: the scan is broken"
    );
}

/// Every `wgsph` command in the README's shell blocks parses: the same arguments with
/// `--help` after them are accepted (clap reads every argument before it answers the help),
/// and the `cargo` commands are the two the README promises.
#[test]
fn every_command_in_the_readme_parses() {
    let mut in_block = false;
    let mut commands = 0;
    for line in README.lines() {
        if line.starts_with("```") {
            in_block = line == "```sh";
            continue;
        }
        if !in_block {
            continue;
        }
        let command = line.split(" #").next().unwrap().trim();
        let words: Vec<&str> = command.split_whitespace().collect();
        match words.first() {
            Some(&"wgsph") => {
                let o = common::wgsph()
                    .args(&words[1..])
                    .arg("--help")
                    .output()
                    .unwrap();
                assert!(
                    o.status.success(),
                    "README command `{command}` does not parse: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
                commands += 1;
            }
            Some(&"cargo") if words.get(3) == Some(&"--") => {
                // `cargo run --release -- ARGS`: the binary's arguments must parse.
                assert_eq!(
                    words[..3],
                    ["cargo", "run", "--release"],
                    "README command `{command}`"
                );
                let o = common::wgsph()
                    .args(&words[4..])
                    .arg("--help")
                    .output()
                    .unwrap();
                assert!(
                    o.status.success(),
                    "README command `{command}` does not parse: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
            }
            Some(&"cargo") => {
                assert!(
                    ["cargo run --release", "cargo test --release"].contains(&command),
                    "README command `{command}`"
                );
            }
            // Submitting a plan: the file must be the one `wgsph sweep --plan` writes.
            Some(&"sbatch") => {
                assert!(
                    words.len() == 2 && words[1].ends_with("/sweep.sbatch"),
                    "README command `{command}` submits no plan's sweep.sbatch"
                );
                let plan = std::fs::read_to_string(root().join("src/sweep/plan.rs")).unwrap();
                assert!(
                    plan.contains("\"sweep.sbatch\""),
                    "the plan writes no sweep.sbatch"
                );
            }
            _ => panic!("README shell line is no command: {line}"),
        }
    }
    assert!(commands >= 8, "{commands} wgsph commands found");
}

/// A manual, not a log: at most 350 lines, no issue numbers, no sessions or earlier binaries.
#[test]
fn the_readme_is_a_manual() {
    let lines = README.lines().count();
    assert!(lines <= 350, "README.md has {lines} lines");
    let lower = README.to_lowercase();
    for word in [
        "issue ",
        "(issue",
        "session",
        "last stop",
        "stop's",
        "binary of",
    ] {
        assert!(!lower.contains(word), "README mentions '{word}'");
    }
}

/// Every page-and-heading link into docs/ that the code makes (`method.md#walls`) resolves.
#[test]
fn every_docs_link_in_the_code_resolves() {
    let mut links = 0;
    for dir in ["src", "shaders", "tests"] {
        for path in common::walk(&root().join(dir)) {
            let text = std::fs::read_to_string(&path).unwrap_or_default();
            for part in text.split("docs/").skip(1) {
                let end = part
                    .find(|c: char| !(c.is_alphanumeric() || "-_.#/".contains(c)))
                    .unwrap_or(part.len());
                let Some((file, anchor)) = part[..end].split_once('#') else {
                    continue;
                };
                let page = std::fs::read_to_string(root().join("docs").join(file))
                    .unwrap_or_else(|_| panic!("{}: docs/{file} does not exist", path.display()));
                assert!(
                    anchors(&page).contains(&anchor.to_string()),
                    "{}: docs/{file} has no heading #{anchor}",
                    path.display()
                );
                links += 1;
            }
        }
    }
    assert!(links >= 5, "{links} links found");
}

/// `docs/outputs.md` lists every field `summary.json` has and every column of `stats.csv`.
#[test]
fn every_output_field_is_documented() {
    let doc = std::fs::read_to_string(root().join("docs/outputs.md")).unwrap();
    let summary = serde_json::to_value(wgsph::export::stats::Summary::default()).unwrap();
    let fields: Vec<&String> = summary.as_object().unwrap().keys().collect();
    let columns = wgsph::export::stats::CSV_HEADER.split(',');
    for name in fields.iter().map(|s| s.as_str()).chain(columns) {
        assert!(
            doc.contains(&format!("| `{name}` |")),
            "docs/outputs.md does not document `{name}`"
        );
    }
}
