//! ptexpack: offline toolchain for seam-free real-time Ptex.
//!
//! Data flows one way through the stages (DESIGN.md §2): `mesh` (OBJ/glTF → topology, quad
//! recovery) and `ptex` (.ptx read/write) are the inputs (`bake` and `faces_io` make .ptx
//! inputs from UV-mapped models and per-face images); `inspect` describes and cross-checks them;
//! `settings` carries every conversion option (`srgb`: the sRGB transfer functions);
//! `faceset` joins mesh and texels, `budget` measures what the views need of each face,
//! `plan` budgets them, `atlas` unwraps the faces for the conventional-atlas baseline,
//! `encode` makes each runtime's data (`encode::atlas` bakes that atlas),
//! `output` writes the containers (KTX2, glb, debug images) into the output directory and
//! `convert` runs those stages in order; `batch` runs `convert` over many assets, each failing
//! alone; `reference` is the verifier's CPU ground truth
//! (scenes, procedural textures, the supersampled renderer, image metrics); `synth` makes
//! inputs by code and `bench` measures the stages; `verify` (feature `verify`, on by default)
//! renders an output directory's runtimes with wgpu and measures them against `reference`,
//! reading only the files (never `encode`, `plan`, `faceset` or `convert`), and `suite` runs
//! scenes through `convert` and `verify`. A stage imports only stages before it in
//! this list, with three exceptions: `encode` streams its levels through a sink that reports
//! `output`'s error type, and builds its tables from `output::manifest`'s record types (the
//! on-disk contract is written down once, with the manifest that lists it); and `budget`
//! rasterises the views with `reference`'s cameras and rasteriser (the conventions the
//! verifier renders by; `reference` imports nothing of the pipeline).

pub mod atlas;
pub mod bake;
pub mod batch;
pub mod bench;
pub mod budget;
pub mod buildsys;
pub mod convert;
pub mod encode;
pub mod faces_io;
pub mod faceset;
pub mod inspect;
pub mod mesh;
pub mod output;
pub mod plan;
pub mod ptex;
pub mod reference;
pub mod settings;
pub mod srgb;
#[cfg(feature = "verify")]
pub mod suite;
#[cfg(feature = "verify")]
pub mod sweep;
pub mod synth;
#[cfg(feature = "verify")]
pub mod verify;

pub use atomic::write_atomic;
pub use convert::{convert, ConvertError, Report};
pub use settings::{Runtime, Settings};

mod atomic;
