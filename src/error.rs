//! One error type for the library. Every message names what was wrong and, where it can, what
//! would work; the CLI prints it as one line and exits non-zero.

use std::path::PathBuf;

/// Errors a user can act on.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scene (file or preset) is malformed or physically invalid.
    #[error("scene '{origin}': {message}")]
    Scene { origin: String, message: String },

    /// A file or folder could not be read or written.
    #[error("{action} '{path}': {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The output folder cannot be used as asked.
    #[error("output folder '{path}': {message}")]
    Output { path: PathBuf, message: String },

    /// The simulation produced a non-finite value or an impossible step.
    #[error("simulation stopped at step {step} (t = {time:.6} s): {message}")]
    Numerical {
        step: u64,
        time: f64,
        message: String,
    },

    /// A requested backend or option is not available here.
    #[error("{0}")]
    Unsupported(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn io(action: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            action,
            path: path.into(),
            source,
        }
    }
}
