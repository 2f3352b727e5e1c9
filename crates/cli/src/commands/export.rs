//! `ptexpack export`: one image per face of a .ptx into a new directory.

use std::path::PathBuf;

use clap::Args;

use mesh::faces;
use ptexpack::input::faces_export;

use super::{classified, input_file, print, Failure, Outcome};

#[derive(Args)]
pub struct ExportArgs {
    /// The texture.
    file: PathBuf,
    /// The directory to write (an output: it must not exist, or be empty); convert --faces
    /// and pack --faces read it back. `--faces DIR` is an older name of it.
    #[arg(short, long = "out", alias = "faces", value_name = "DIR")]
    faces: PathBuf,
}

pub fn run(a: ExportArgs) -> Outcome {
    input_file(&a.file)?;
    faces::check_out_dir(&a.faces).map_err(|e| Failure::Usage(e.into()))?;
    let r = faces_export::export(&a.file, &a.faces).map_err(classified)?;
    print(&format!(
        "{}: {} faces as .{} ({:.2} MB)\n",
        a.faces.display(),
        r.faces,
        r.extension,
        r.bytes as f64 / 1e6
    ))
}
