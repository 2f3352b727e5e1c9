//! ptexpack: the converter, offline toolchain for seam-free real-time Ptex — the middle of the
//! data flow (DESIGN.md §2), from the inputs that `ptex` (.ptx) and `mesh` (OBJ/glTF,
//! topology, per-face images) read to the files that `format` describes. It depends on those
//! three and on `reference` (the view budget rasterises the views by the verifier's
//! conventions); nothing in the workspace below it depends on it, and the verifier never does
//! (Cargo enforces both: these are separate crates).
//!
//! The stages, in data-flow order: `settings` carries every conversion option (the closed
//! vocabularies are `format`'s, re-exported there; `Settings::validate` refuses bad options
//! before any input is read); `input` joins mesh and texels, loaded and checked by the mesh
//! crate's one loader (`mesh::asset`), into the face set (`input::faceset`) and makes inputs
//! (`bake` from UV-mapped models, `faces_export` to and from per-face images, `synth` by
//! code); `plan` budgets the faces (`plan::budget`:
//! what the views need of each face); `atlas` unwraps the faces for the conventional-atlas
//! baseline; `encode` makes each runtime's data (`encode::atlas` bakes that atlas);
//! `output` writes the containers (KTX2, glb, debug images) into the output directory as one
//! transaction; `convert` runs those stages in order (`convert::describe` summarises an
//! output); `batch` runs `convert` over many assets, each failing alone; `buildsys` emits
//! build-system rules. A stage imports only stages before it in this list, with one
//! exception: `encode` streams its levels through a sink that reports `output`'s error type.

pub mod atlas;
pub mod batch;
pub mod buildsys;
pub mod convert;
pub mod encode;
pub mod input;
pub mod output;
pub mod plan;
pub mod settings;

pub use convert::{convert, ConvertError, Report};
pub use settings::{Runtime, Settings};
