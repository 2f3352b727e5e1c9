//! Regenerates the project's own fixtures (`fixtures/example/` at the workspace root) from
//! code. `crates/ptexpack/tests/it/fixtures.rs` checks that this reproduces the shipped bytes.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // This crate is crates/ptexpack in the workspace.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/example");
    std::fs::create_dir_all(&dir)?;
    ptexpack::input::synth::write_example(&dir)?;
    let dir = dir.canonicalize().unwrap_or(dir);
    println!("wrote {}", dir.display());
    Ok(())
}
