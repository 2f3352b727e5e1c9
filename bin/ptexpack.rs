//! The `ptexpack` command line: flags and calls into the library; nothing else.

use clap::Parser;

#[derive(Parser)]
#[command(
    name = "ptexpack",
    version,
    about = "Seam-free real-time Ptex toolchain"
)]
struct Cli {}

fn main() {
    let _cli = Cli::parse();
}
