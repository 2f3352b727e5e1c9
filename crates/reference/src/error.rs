//! The reference layer's one error type: one line that names the file (or the preset) and
//! what is wrong with it.

use std::io;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// The file could not be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    /// A scene (JSON file or preset) is malformed; `msg` names the field.
    #[error("{}: {msg}", path.display())]
    Scene { path: PathBuf, msg: String },
    /// An image could not be decoded or encoded, or does not fit the comparison.
    #[error("{}: {msg}", path.display())]
    Image { path: PathBuf, msg: String },
    /// A request that no file is to blame for (unknown preset, bad render settings).
    #[error("{0}")]
    Usage(String),
    /// An asset's .ptx could not be read (the message names the file and the face).
    #[error(transparent)]
    Ptex(#[from] ptex::PtexError),
    /// An asset's mesh could not be read or has no Ptex topology (the message names the file).
    #[error(transparent)]
    Mesh(#[from] mesh::MeshError),
    /// An asset's mesh and .ptx do not load together or disagree ([`mesh::asset`]; the message
    /// names both).
    #[error(transparent)]
    Asset(#[from] mesh::AssetError),
}

impl ReferenceError {
    /// A request no file is to blame for (exit code 2).
    pub fn is_usage(&self) -> bool {
        matches!(self, ReferenceError::Usage(_))
    }
    pub fn io(path: impl Into<PathBuf>, source: io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
    pub fn scene(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Self::Scene {
            path: path.into(),
            msg: msg.into(),
        }
    }
    pub fn image(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Self::Image {
            path: path.into(),
            msg: msg.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, ReferenceError>;
