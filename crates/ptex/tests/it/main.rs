//! The ptex crate's tests: the reader against the reference library's dumps, the writer, the
//! round trip, robustness against corrupt files, and the reader's and utils' internals.

mod read;
mod read_internals;
mod robust;
mod roundtrip;
mod utils;
mod write;
