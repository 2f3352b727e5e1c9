//! `ptexpack info`: a summary of a .ptx file, a mesh, or a converted output directory.

use std::path::PathBuf;

use clap::Args;

use ptex::dump;
use ptex::read::{PtexReader, ReadOptions};
use ptexpack::convert::describe;

use super::{input_file, print, Failure, Outcome};

#[derive(Args)]
pub struct InfoArgs {
    /// A .ptx file, a mesh (.obj, .gltf, .glb), or a converted output directory (or its
    /// manifest.json).
    file: PathBuf,
    /// Print the reference dump schema (fields of the fixtures' *.dump.json) instead.
    #[arg(long)]
    json: bool,
    /// With --json: include texel arrays (for face data of at most --texel-limit texels).
    #[arg(long, requires = "json")]
    texels: bool,
    /// Largest face (or reduction), in texels, whose texels --texels prints.
    #[arg(long, default_value_t = 256, requires = "texels")]
    texel_limit: usize,
}

pub fn run(a: InfoArgs) -> Outcome {
    use format::manifest::{Manifest, MANIFEST_FILE};
    let manifest_dir = if a.file.is_dir() {
        if !a.file.join(MANIFEST_FILE).is_file() {
            return Err(Failure::usage(format!(
                "{}: is a directory, not a converted output (no manifest.json)",
                a.file.display()
            )));
        }
        Some(a.file.clone())
    } else if a.file.file_name().and_then(|n| n.to_str()) == Some(MANIFEST_FILE) {
        Some(match a.file.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        })
    } else {
        None
    };
    if let Some(dir) = manifest_dir {
        if a.json {
            return Err(Failure::usage(format!(
                "{}: --json dumps a .ptx file; the manifest is JSON already",
                a.file.display()
            )));
        }
        let m = Manifest::read(&dir)?;
        return print(&describe::manifest_summary(&m, &dir));
    }
    input_file(&a.file)?;
    if mesh::is_mesh(&a.file) {
        let m = mesh::load(&a.file)?;
        // A mesh Ptex cannot use still gets its statistics, then the reason.
        return match mesh::Topology::quad(&m) {
            Ok(topo) => print(&format!("{topo}\n")),
            Err(e) => {
                print(&mesh::MeshAnalysis::new(&m).to_string())?;
                Err(e.into())
            }
        };
    }
    let r = PtexReader::open(&a.file)?;
    if a.json {
        let premult = match r.info().alpha_channel {
            Some(_) => Some(PtexReader::open_with(
                &a.file,
                ReadOptions { premultiply: true },
            )?),
            None => None,
        };
        let opts = dump::DumpOptions {
            texel_limit: a.texels.then_some(a.texel_limit),
        };
        let v = dump::dump_json(&r, premult.as_ref(), opts)?;
        let mut s = serde_json::to_string_pretty(&v)?;
        s.push('\n');
        return print(&s);
    }
    let size = std::fs::metadata(&a.file).map(|m| m.len()).unwrap_or(0);
    print(&dump::summary(&r, size))
}
