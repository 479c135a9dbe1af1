//! `wgsph preview`: a scene set up without simulating, its frame 0 with the probes drawn.

mod common;
use common::{temp_dir, wgsph};

/// Every preset previews: an image of the render size and the estimate printed; the
/// `lobovsky` preset's probes are drawn in their colour, the dam break (no probes) has none of
/// it.
#[test]
fn every_preset_previews_with_its_probes() {
    let dir = temp_dir("preview");
    let magenta = |rgb: &[u8]| {
        rgb.chunks(3)
            .filter(|p| p[0] > 140 && p[1] < 40 && p[2] > 90 && p[2] < 150)
            .count()
    };
    for preset in wgsph::scene::PRESETS {
        let out = dir.join(format!("{}.png", preset.name));
        let o = wgsph()
            .args(["preview", preset.name, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let (stdout, stderr) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert!(o.status.success(), "{}: {stderr}", preset.name);
        assert!(
            stderr.contains("of wall time") && stdout.contains("fluid + "),
            "{stderr}{stdout}"
        );
        let (rgb, w, h) = wgsph::export::png::read(&out).unwrap();
        assert_eq!((w, h), (960, 540), "{}", preset.name);
        let marks = magenta(&rgb);
        match preset.name {
            "lobovsky" => assert!(marks > 500, "lobovsky: {marks} probe pixels"),
            "dam-break" => assert_eq!(marks, 0, "dam-break has no probes"),
            _ => {}
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A probe that would read nothing is shown, with a warning, not refused.
#[test]
fn a_misplaced_probe_is_previewed_with_a_warning() {
    let text = common::TINY.replace(
        "[physics]",
        "[[obstacle]]\nmin = [0.08, 0.0, 0.0]\nmax = [0.12, 0.05, 0.03]\n[[probe]]\nname = \"P\"\nkind = \"pressure\"\nat = [0.1, 0.01, 0.015]\n[physics]",
    );
    let case = common::Case::new("preview-misplaced", &text);
    let out = case.at("p.png");
    let o = wgsph()
        .args(["preview", case.scene.to_str().unwrap(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: probe \"P\"") && stderr.contains("inside obstacle[0]"),
        "{stderr}"
    );
    assert!(out.is_file());
}
