//! `ptexpack check`: a mesh's Ptex faces against a .ptx file's, face by face
//! ([`mesh::asset::compare`], the comparison `convert` and `verify` load through).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use ptex::read::PtexReader;

use super::{input_file, print, Outcome};

#[derive(Args)]
pub struct CheckArgs {
    /// The mesh (.obj, .gltf, .glb).
    mesh: PathBuf,
    /// The .ptx file whose face info is checked against the mesh.
    #[arg(long)]
    ptex: PathBuf,
}

/// Prints the comparison; exit 1 where they differ.
pub fn run(a: CheckArgs) -> Outcome {
    input_file(&a.mesh)?;
    input_file(&a.ptex)?;
    let r = PtexReader::open(&a.ptex)?;
    let c = mesh::asset::compare(Some(&a.mesh), &r)?;
    print(&c.report(&r))?;
    Ok(ExitCode::from(if c.diffs.is_empty() { 0 } else { 1 }))
}
