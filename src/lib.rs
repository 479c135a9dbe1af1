//! wgsph: incompressible SPH with the IISPH pressure solver, on the CPU (the reference and
//! fallback) and on any GPU through wgpu (WGSL compute shaders).
//!
//! ```no_run
//! use wgsph::{Backend, Scene, Simulation};
//! let scene = Scene::load("dam-break").unwrap();
//! let mut sim = Simulation::new(scene, Backend::Cpu).unwrap();
//! let summary = sim.run(None, &mut |_| {}).unwrap();
//! println!("{} steps, {:.2} iterations per step", summary.steps, summary.iterations_mean);
//! ```

pub mod bench;
pub mod bodies;
pub mod cpu;
pub mod error;
pub mod export;
pub mod flows;
pub use scene::footprint;
pub mod geometry;
pub mod gpu;
pub mod grid;
pub mod kernel;
pub mod lattice;
pub mod mesh;
pub mod motion;
pub mod movers;
pub mod params;
pub mod probes;
pub mod reduction;
pub mod sampling;
pub mod scene;
pub mod simulation;
pub mod solver;
pub mod state;
pub mod step_rules;
pub mod sweep;
pub mod validate;

pub use error::{Error, Result};
pub use params::Params;
pub use scene::Scene;
pub use simulation::{Backend, Progress, Simulation};
pub use solver::{Snapshot, Solver, StageData, StepStats};
