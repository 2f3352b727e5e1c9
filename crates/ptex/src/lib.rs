//! ptex-rs: the Ptex (.ptx) format in pure Rust, the first stage of ptexpack's data flow
//! (DESIGN.md §2: the per-face texels every later stage reads). It depends on no other crate of
//! the workspace and is usable (and publishable) on its own.
//!
//! On-disk structs (`format`), texel arithmetic shared by the reader and the writer (`utils`),
//! the reader (`read`), the writer (`write`, atomic through [`atomic`]), the reference filter
//! (`filter`) with the continuous signal built on it (`signal`), and the readable summary and
//! reference-schema JSON dump of a file (`dump`).

pub mod atomic;
pub mod dump;
pub mod error;
pub mod filter;
pub mod format;
pub mod read;
pub mod signal;
pub mod utils;
pub mod write;

pub use atomic::write_atomic;
pub use error::{ErrorKind, PtexError};
pub use read::{FaceData, FaceStorage, PtexReader, ReadOptions, StorageKind, TextureInfo};
