//! Property tests: the scene loader and validator never panic, whatever the text or the
//! numbers, and a scene they accept samples without panicking. More cases for a longer hunt:
//! `PROPTEST_CASES=100000 cargo test --release --test fuzz_scene`.

use proptest::prelude::*;
use wgsph::scene::{Scene, PRESETS};

/// Loads, validates and (when small) samples: anything but a panic is fine.
fn exercise(text: &str) {
    let Ok(scene) = Scene::from_toml(text, "fuzz") else {
        return;
    };
    if scene.validate("fuzz").is_err() {
        return;
    }
    // Sampling cost grows with the particle count; the validator bounds it, and the fuzzer
    // keeps to small scenes so each case stays fast.
    let r = scene.physics.particle_radius;
    let volume: f64 = scene
        .fluid
        .iter()
        .map(|b| {
            (0..3)
                .map(|a| (b.max[a] - b.min[a]).max(0.0))
                .product::<f64>()
        })
        .sum();
    let domain: f64 = (0..3)
        .map(|a| scene.domain.max[a] - scene.domain.min[a])
        .product();
    let d3 = (2.0 * r).powi(3);
    if volume / d3 < 20_000.0 && domain / d3 < 400_000.0 {
        let s = wgsph::sampling::sample(&scene);
        let _ = wgsph::Params::new(&scene, s.fluid_positions.len(), s.boundary_positions.len());
    }
}

fn numbers() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:?}")),
        (-1e3f64..1e3).prop_map(|v| format!("{v}")),
        (0.0f64..0.1).prop_map(|v| format!("{v}")),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("-0.0".to_string()),
        Just("1e308".to_string()),
        Just("\"text\"".to_string()),
        Just("[]".to_string()),
        Just("[1.0, 2.0]".to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    /// Random edits of the preset texts: characters replaced, cut or inserted.
    #[test]
    fn mutated_presets_never_panic(
        preset in 0..PRESETS.len(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), 0usize..8, "[ -~\n]{0,8}"), 1..6),
    ) {
        let mut text = PRESETS[preset].toml.to_string();
        for (at, cut, insert) in edits {
            let chars: Vec<char> = text.chars().collect();
            let i = at.index(chars.len().max(1)).min(chars.len());
            let j = (i + cut).min(chars.len());
            text = chars[..i].iter().collect::<String>() + &insert + &chars[j..].iter().collect::<String>();
        }
        exercise(&text);
    }

    /// Every number of a scene replaced by an arbitrary value (NaN, infinities, huge, negative,
    /// zero, wrong types).
    #[test]
    fn arbitrary_numbers_never_panic(values in prop::collection::vec(numbers(), 24)) {
        let template = r#"
name = "fuzz"
[domain]
min = [{0}, {1}, {2}]
max = [{3}, {4}, {5}]
[[fluid]]
min = [{6}, {7}, {8}]
max = [{9}, {10}, {11}]
velocity = [{12}, 0.0, 0.0]
[[obstacle]]
min = [{13}, 0.0, 0.0]
max = [{14}, 0.05, 0.05]
[physics]
particle_radius = {15}
rest_density = {16}
viscosity = {17}
[solver]
max_density_error = {18}
omega = {19}
[time]
end = {20}
cfl = {21}
dt_max = {22}
[output]
fps = {23}
"#;
        let mut text = template.to_string();
        for (k, v) in values.iter().enumerate().rev() {
            text = text.replace(&format!("{{{k}}}"), v);
        }
        exercise(&text);
    }
}
