//! The Ptex (.ptx) format: on-disk structs (`format`), texel arithmetic shared by the reader
//! and the writer (`utils`), the reader (`read`) and the writer (`write`).

pub mod error;
pub mod format;
pub mod read;
pub mod utils;
pub mod write;

pub use error::{ErrorKind, PtexError};
pub use read::{FaceData, FaceStorage, PtexReader, ReadOptions, StorageKind, TextureInfo};
