//! The library's error type: every message names the file or the value and says what is wrong.

use crate::config::ConfigError;
use crate::filter::FilterError;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input (video, folder, ground truth, measurements) that cannot be used.
    #[error("{path}: {message}")]
    Input { path: String, message: String },
    /// An output that cannot be written.
    #[error("{path}: {message}")]
    Output { path: String, message: String },
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("filter: {0}")]
    Filter(#[from] FilterError),
    #[error("{context}: OpenCV: {}", .source.message)]
    OpenCv { context: String, source: opencv::Error },
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A wrong combination of arguments.
    #[error("{0}")]
    Usage(String),
    /// A failure of ellitrack itself (a thread that panicked, a buffer of the wrong size).
    #[error("internal error: {0}")]
    Internal(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn input(path: impl std::fmt::Display, message: impl Into<String>) -> Self {
        Error::Input { path: path.to_string(), message: message.into() }
    }
    pub fn output(path: impl std::fmt::Display, message: impl Into<String>) -> Self {
        Error::Output { path: path.to_string(), message: message.into() }
    }
}

/// Adds a context to OpenCV results: `mat_op().cv("resizing the template")?`.
pub trait CvContext<T> {
    fn cv(self, context: &str) -> Result<T>;
}

impl<T> CvContext<T> for opencv::Result<T> {
    fn cv(self, context: &str) -> Result<T> {
        self.map_err(|source| Error::OpenCv { context: context.to_string(), source })
    }
}
