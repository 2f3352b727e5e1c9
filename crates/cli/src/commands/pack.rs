//! `ptexpack pack`: a .ptx from a mesh and per-face images (the layout `export` writes).

use std::path::PathBuf;

use clap::Args;

use super::{input_dir, input_file, output_file, print, Failure, Outcome};

#[derive(Args)]
pub struct PackArgs {
    /// The mesh (.obj, .gltf, .glb): face count and adjacency (N-gons become subfaces).
    mesh: PathBuf,
    /// The per-face images (ID.png or ID.exr, bottom row v = 0; faces.json optional).
    #[arg(long, value_name = "DIR")]
    faces: PathBuf,
    /// The .ptx to write (atomically).
    #[arg(short, long, value_name = "OUT.ptx")]
    out: PathBuf,
}

pub fn run(a: PackArgs) -> Outcome {
    input_file(&a.mesh)?;
    input_dir(&a.faces)?;
    output_file(&a.out, "-o", Some("ptx"))?;
    mesh::paths::Paths::new()
        .input("MESH", &a.mesh)
        .input("--faces", &a.faces)
        .output("-o", &a.out)
        .check()
        .map_err(|e| Failure::Usage(e.into()))?;
    let r = ptexpack::input::faces_export::pack(&a.mesh, &a.faces, &a.out)
        .map_err(|e| Failure::Input(e.into()))?;
    print(&format!(
        "{}: {} faces, {} x{}, {} bytes\n",
        a.out.display(),
        r.faces,
        r.spec.data_type.name(),
        r.spec.nchannels,
        r.bytes
    ))
}
