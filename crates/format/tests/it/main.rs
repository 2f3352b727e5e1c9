//! The format crate's tests: the table records against their listed layouts, and the sRGB
//! transfer functions.

mod records;
mod srgb;
mod wgsl;
