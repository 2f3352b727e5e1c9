//! ptexpack-testkit: what the workspace's tests share (a dev-dependency of every member, never
//! a dependency). It sits beside the data flow, not in it: it may use `ptex` and `mesh` (to
//! write test inputs), never the reference, the converter or the verifier.
//!
//! - [`scratch`]: a per-test scratch directory, removed when dropped;
//! - [`fixtures`]: the workspace's paths (the shipped example asset) and the locator of the
//!   shared reference fixtures (`../shared/fixtures`), with its skip-or-fail rule;
//! - [`cli`]: runs the `ptexpack` binary (its path comes from the cli crate's tests);
//! - [`source`]: .ptx test assets on a mesh's quad faces, texel by texel;
//! - [`model`]: UV-mapped GLB and OBJ models; [`pattern`]: deterministic test bytes;
//! - [`gltf_validator`]: the Khronos glTF validator under node;
//! - [`bundle`]: the fuzz targets' multi-file inputs (the same file as `fuzz/src/bundle.rs`), and
//!   [`fuzz_regressions`] the inputs kept from their findings, for the regression tests.

// The fuzz workspace's own file, so a kept input is split exactly as the target split it.
#[path = "../../../fuzz/src/bundle.rs"]
pub mod bundle;
pub mod cli;
pub mod fixtures;
pub mod gltf_validator;
pub mod model;
pub mod pattern;
pub mod scratch;
pub mod source;

pub use cli::Cli;
pub use fixtures::fuzz_regressions;
pub use scratch::Scratch;
