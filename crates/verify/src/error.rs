//! The verifier's error type: every variant names the file (or the adapter) and what is wrong.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    /// A file of the output directory is missing, unreadable or not what the manifest says.
    #[error("{path}: {msg}")]
    File { path: PathBuf, msg: String },
    #[error(transparent)]
    Manifest(#[from] format::manifest::ManifestError),
    #[error(transparent)]
    Reference(#[from] reference::ReferenceError),
    /// The adapter cannot do what was asked, or wgpu reported a validation error.
    #[error("GPU: {0}")]
    Gpu(String),
    /// Bad flags or a request the asset cannot satisfy (e.g. a runtime it was not converted for).
    #[error("{0}")]
    Usage(String),
}

impl VerifyError {
    pub fn file(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        VerifyError::File {
            path: path.into(),
            msg: msg.into(),
        }
    }

    pub fn is_usage(&self) -> bool {
        matches!(self, VerifyError::Usage(_))
    }
}

pub type Result<T> = std::result::Result<T, VerifyError>;
