//! ptexpack-cli: the `ptexpack` binary (src/main.rs) and the drivers it runs that sit above
//! both the converter and the verifier, at the top of the data flow (DESIGN.md §2): it may
//! depend on every crate of the workspace, and nothing depends on it. A library so that the
//! tests can call the drivers; the binary parses the flags, calls the crates and prints.
//!
//! - [`bench`]: timings of the stages (`ptexpack bench`) and their inputs;
//! - [`suite`] (feature `verify`): scenes written as assets, converted and verified
//!   (`ptexpack verify`); [`sweep`] adds the budget sweep.

pub mod bench;
#[cfg(feature = "verify")]
pub mod suite;
#[cfg(feature = "verify")]
pub mod sweep;
