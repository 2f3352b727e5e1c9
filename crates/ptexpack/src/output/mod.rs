//! Pipeline stage **output** (DESIGN.md §5): the container writers that the converter calls
//! last. Each writer is a pure function from plain data (defined here, so that the encode
//! stages only have to fill them) to the bytes of one file; [`OutputDir`] puts those files into
//! the output directory as one transaction.
//!
//! * [`ktx2`]: one KTX 2.0 file per texture array (2D array, all mip levels, optional zstd).
//! * [`glb`]: the mesh as binary glTF 2.0, 4 (or 3) unshared vertices per Ptex face with the
//!   face-frame uv and the Ptex face id.
//! * [`images`]: PNG/EXR debug images of a texture array, one per level, slices stacked.
//! * [`dir`]: the output directory transaction (staging, commit, clean-up on error).
//!
//! The on-disk contract itself — `manifest.json` and the table records as typed structs,
//! written here and read by the verifier and the tests — is the format crate's
//! [`format::manifest`].
//!
//! None of these files holds a timestamp or anything else that depends on the machine, the
//! time or the thread count: same input, same bytes (DESIGN.md §5).

pub mod dir;
pub mod glb;
pub mod images;
pub mod ktx2;

use std::fmt;
use std::path::PathBuf;

pub use dir::OutputDir;
pub use glb::{faces_from_topology, write_glb, write_glb_with, GlbFace, GlbOptions};
pub use images::{debug_images, DebugImage};
pub use ktx2::{
    ktx2_layout, write_ktx2, write_ktx2_to, write_ktx2_zstd_from, Ktx2Layout, Ktx2Options,
    Supercompression, TexelFormat, TextureArray,
};

/// The generator string written into every container that has a field for it (KTX2
/// `KTXwriter`, glTF `asset.generator`).
pub const WRITER: &str = concat!("ptexpack ", env!("CARGO_PKG_VERSION"));

/// An error of the output stage. `file` names the output file (or directory) it concerns, where
/// known: the pure writers leave it `None` and [`OutputDir`] or the caller fills it with
/// [`OutputError::in_file`]. Displays as `file: what`; its [`source`](std::error::Error::source)
/// is the system's or codec's error, so the CLI's joined chain reads
/// `file: what: cause` with nothing said twice.
#[derive(Debug)]
pub struct OutputError {
    pub file: Option<PathBuf>,
    pub kind: OutputErrorKind,
}

impl std::error::Error for OutputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        std::error::Error::source(&self.kind)
    }
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.file {
            Some(file) => write!(f, "{}: {}", file.display(), self.kind),
            None => write!(f, "{}", self.kind),
        }
    }
}

impl OutputError {
    /// Names the file this error concerns (keeps a name already set: the innermost is the
    /// most precise).
    pub fn in_file(mut self, file: impl Into<PathBuf>) -> Self {
        if self.file.is_none() {
            self.file = Some(file.into());
        }
        self
    }
}

impl From<OutputErrorKind> for OutputError {
    fn from(kind: OutputErrorKind) -> Self {
        Self { file: None, kind }
    }
}

/// What went wrong. The `Invalid*` kinds are caller bugs (the input does not describe a valid
/// texture, mesh or file name); the others come from the system or a codec.
#[derive(Debug, thiserror::Error)]
pub enum OutputErrorKind {
    #[error("invalid texture array: {0}")]
    InvalidTexture(String),
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    #[error("invalid output file name: {0}")]
    InvalidName(String),
    #[error("{0}")]
    Io(String, #[source] std::io::Error),
    /// A non-empty output directory without a ptexpack manifest: replacing it whole would
    /// delete files that ptexpack did not write.
    #[error(
        "is not empty and was not written by ptexpack (no manifest.json of format \"{}\"); \
         give --force to replace it whole",
        format::manifest::MANIFEST_FORMAT
    )]
    NotOurs,
    #[error("zstd compression failed")]
    Zstd(#[source] std::io::Error),
    #[error("image encoding failed")]
    Image(#[source] Box<dyn std::error::Error + Send + Sync>),
}

impl OutputErrorKind {
    pub(crate) fn io(what: impl Into<String>, e: std::io::Error) -> Self {
        Self::Io(what.into(), e)
    }
}
