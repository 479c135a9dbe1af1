//! The CPU path: the reference the GPU path is tested against and the fallback where no GPU
//! exists. Parallel over particles with rayon; structure-of-arrays; f32 like the GPU.

pub mod boundary;
mod density;
mod flows;
pub mod iisph;
mod integrate;
mod jacobi;
mod motion;
pub mod neighbours;
mod predict;
mod reduce;
mod source;
mod step;

pub use iisph::CpuIisph;
