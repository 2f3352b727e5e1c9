//! ptexpack: offline toolchain for seam-free real-time Ptex.
//!
//! Data flows one way through the stages (DESIGN.md §2): `mesh` (OBJ/glTF → topology) and
//! `ptex` (.ptx read/write) are the inputs; `inspect` describes and cross-checks them;
//! `reference` is the verifier's CPU ground truth (scenes, procedural textures, the
//! supersampled renderer, image metrics); `output` writes the converter's containers (KTX2,
//! glb, debug images) into the output directory; `synth` makes inputs by code and `bench`
//! measures the stages. Nothing lower in this list imports anything higher.

pub mod bench;
pub mod inspect;
pub mod mesh;
pub mod output;
pub mod ptex;
pub mod reference;
pub mod synth;

pub use atomic::write_atomic;

mod atomic;
