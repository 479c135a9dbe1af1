//! The CPU path: the reference the GPU path is tested against and the fallback where no GPU
//! exists. Parallel over particles with rayon; structure-of-arrays; f32 like the GPU.

pub mod boundary;
pub mod grid;
pub mod iisph;
pub mod neighbours;

pub use iisph::CpuIisph;
