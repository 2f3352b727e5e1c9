//! What the fuzz targets share: the bundle (multi-file inputs, [`bundle`]) and the options a
//! target reads from a bundle's head.

pub mod bundle;

pub use bundle::{pack, sanitize, scratch, split, Bundle, MARK};

/// Reads options from the head of a bundle: `arbitrary` over its bytes (missing bytes read as
/// zeros, so an empty head is the default of every option).
pub fn options<'a, T: arbitrary::Arbitrary<'a> + Default>(head: &'a [u8]) -> T {
    let mut u = arbitrary::Unstructured::new(head);
    T::arbitrary(&mut u).unwrap_or_default()
}
