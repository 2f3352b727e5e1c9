//! ptexpack-format: what an engine links to read ptexpack's output — the end of the data flow
//! (DESIGN.md §2, §5), where the converter writes and the verifier reads. It depends on no
//! other crate of the workspace (only serde and a hash), so an engine's loader can use it
//! without the converter.
//!
//! - [`vocab`]: the closed vocabularies, each declared once (runtimes, array kinds, texel
//!   formats with their VkFormat, coverage, colour space, storage, container, reconstruction,
//!   block compression and its effort, and the manifest's small ones), re-exported here;
//! - [`manifest`]: `manifest.json` and the binary table records, the on-disk contract;
//! - [`srgb`]: the sRGB transfer functions both sides encode and decode 8-bit colour with.
//!
//! The `clap` feature is for the command-line tools (typed flags on the vocabulary); an
//! engine leaves it off.

pub mod manifest;
pub mod srgb;
pub mod vocab;
pub mod wgsl;

pub use vocab::{
    ArrayKind, BcQuality, ColorSpace, Compression, Coverage, DataType, Endianness, FieldType,
    FloatFormat, InputRole, Layout, MeshOrigin, OutputFormat, Reconstruction, Runtime, TexelFormat,
};
