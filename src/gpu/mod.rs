//! The GPU path: the whole IISPH step as WGSL compute passes on wgpu, the same algorithm and
//! the same sorted order as the CPU path (`crate::cpu`), which tests hold it to.

pub mod context;
mod data;
mod flows;
pub mod iisph;
pub mod info;
mod motion;
mod readback;
mod rows;
pub mod shaders;
mod step;

// The stages, each with its WGSL family (`shaders/<stage>.wgsl`), in the order of a step.
pub mod bodies;
pub mod boundary;
pub mod density;
pub mod integrate;
pub mod jacobi;
pub mod neighbours;
pub mod predict;
pub mod probes;
pub mod reduce;
pub mod source;

pub use context::{AdapterInfo, GpuContext};
pub use iisph::GpuIisph;
