//! The GPU path: the whole IISPH step as WGSL compute passes on wgpu, the same algorithm and
//! the same sorted order as the CPU path (`crate::cpu`), which tests hold it to.

pub mod context;
mod data;
pub mod iisph;
mod readback;
pub mod shaders;
mod step;

pub use context::{AdapterInfo, GpuContext};
pub use iisph::GpuIisph;
