//! Regenerates the project's own fixtures (`fixtures/example/`) from code.
//! `tests/fixtures.rs` checks that this reproduces the shipped bytes.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/example");
    std::fs::create_dir_all(&dir)?;
    ptexpack::synth::write_example(&dir)?;
    println!("wrote {}", dir.display());
    Ok(())
}
