//! Helpers shared by the integration tests.
#![allow(dead_code)]

use wgsph::cpu::CpuIisph;
use wgsph::sampling::sample;
use wgsph::{Params, Scene};

/// Parses a scene from TOML text (panics on invalid test input).
pub fn scene(text: &str) -> Scene {
    Scene::from_toml(text, "test scene").expect("test scene is valid")
}

/// The CPU solver for a scene, together with its params.
pub fn cpu_solver(scene: &Scene) -> (CpuIisph, Params) {
    let sampled = sample(scene);
    let params = Params::new(
        scene,
        sampled.fluid_positions.len(),
        sampled.boundary_positions.len(),
    );
    (CpuIisph::new(params, scene.time.clone(), &sampled), params)
}
