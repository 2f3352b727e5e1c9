//! The tests that run the `ptexpack` binary (and the GPU verifier end to end): one binary for
//! every command's behaviour, exit codes and one-line errors.

use testkit::Cli;

/// Where Cargo built the binary under test (only this crate's tests have its path).
pub const BIN: &str = env!("CARGO_BIN_EXE_ptexpack");

/// The binary under test.
pub fn exe() -> Cli {
    Cli::new(BIN)
}

/// The converter tests' helpers (converting in memory, reading face images back): the same
/// file the converter's own test binary uses.
#[path = "../../../ptexpack/tests/it/common.rs"]
mod common;
mod support {
    pub mod views;
}

mod atlas;
mod bake;
mod batch;
mod build_systems;
mod cli;
mod cli_errors;
mod convert_bc;
mod convert_bc6h;
mod convert_grey;
mod convert_output;
mod convert_views;
mod docs;
mod docs_cli;
mod faces_io;
mod first_use;
mod layering;
mod manifest;
mod output_atomic;
mod pages_gpu;
mod quad_recovery;
mod reference_asset;
mod report_html;
mod verify_bc;
mod verify_gpu;
mod verify_views;
