//! Stage **input** (DESIGN §2): what the converter reads and makes inputs from. The face set
//! ([`faceset`]) joins a mesh with its texels (a .ptx or per-face images) into what the later
//! stages use; [`bake`] makes a .ptx from a UV-mapped model's texture, [`faces_export`] writes
//! per-face images of a .ptx and packs them back, and [`synth`] makes inputs by code.

pub mod bake;
pub mod faces_export;
pub mod faceset;
pub mod synth;
