//! The Ptex (.ptx) format: on-disk structs (`format`), texel arithmetic shared by the reader
//! and the writer (`utils`), the reader (`read`), the writer (`write`), and the reference
//! filter (`filter`) with the continuous signal built on it (`signal`).

pub mod error;
pub mod filter;
pub mod format;
pub mod read;
pub mod signal;
pub mod utils;
pub mod write;

pub use error::{ErrorKind, PtexError};
pub use read::{FaceData, FaceStorage, PtexReader, ReadOptions, StorageKind, TextureInfo};
