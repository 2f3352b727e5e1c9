//! Running the `ptexpack` binary from a test. Only the cli crate's tests know where Cargo put
//! it (`env!("CARGO_BIN_EXE_ptexpack")`), so they hand the path in.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test.
#[derive(Debug, Clone)]
pub struct Cli {
    bin: PathBuf,
}

impl Cli {
    pub fn new(bin: impl AsRef<Path>) -> Cli {
        Cli {
            bin: bin.as_ref().to_path_buf(),
        }
    }

    /// Where the binary is.
    pub fn path(&self) -> &Path {
        &self.bin
    }

    /// A command for the binary, for a test to add arguments, environment or a working
    /// directory to.
    pub fn command(&self) -> Command {
        Command::new(&self.bin)
    }

    /// Runs the binary with `args`, capturing its exit status, stdout and stderr; panics when it
    /// cannot be started at all.
    pub fn run<I, S>(&self, args: I) -> Output
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        self.command().args(args).output().expect("run ptexpack")
    }
}

/// Panics, with the exit status and what the run wrote to stderr, unless `o` succeeded.
pub fn succeeded(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}
