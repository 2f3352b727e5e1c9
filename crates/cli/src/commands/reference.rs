//! `ptexpack reference`: a scene rendered by the supersampled CPU reference to an EXR.

use std::path::PathBuf;

use clap::Args;

use super::{classified, output_file, parse_size, print, Outcome};

#[derive(Args)]
pub struct ReferenceArgs {
    /// A preset (plane, magnify, minify, grazing, cube, sphere, torus, stretched), an orbit view
    /// of an asset (asset:PATH.ptx[:VIEW], VIEW 0-3, mesh from the file's meta keys) or a scene
    /// JSON file.
    #[arg(long)]
    scene: String,
    /// Output EXR (channels R, G, B, A = coverage, face = dominant face id, edge = edge mask).
    #[arg(short, long)]
    out: PathBuf,
    /// Stratified samples per pixel axis (n of n x n, 1-64; default 16).
    #[arg(long, value_parser = clap::value_parser!(u32)
        .range(1..=i64::from(reference::conventions::MAX_SAMPLES_PER_AXIS)))]
    spp: Option<u32>,
    /// Jitter seed (default: a regular n x n grid).
    #[arg(long)]
    seed: Option<u64>,
    /// Image size override, WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Also write the projected face-edge mask as a PNG.
    #[arg(long)]
    edges_png: Option<PathBuf>,
    /// Also write the (procedural) scene as a real asset: DIR/NAME.obj and DIR/NAME.ptx.
    #[arg(long, value_name = "DIR")]
    write_asset: Option<PathBuf>,
}

pub fn run(a: ReferenceArgs) -> Outcome {
    output_file(&a.out, "-o", Some("exr"))?;
    if let Some(p) = &a.edges_png {
        output_file(p, "--edges-png", Some("png"))?;
    }
    let mut paths = mesh::paths::Paths::new();
    let scene_file = a
        .scene
        .strip_prefix("asset:")
        .map_or(a.scene.as_str(), |s| {
            // asset:FILE.ptx[:VIEW]
            s.rsplit_once(':')
                .filter(|(_, v)| v.parse::<usize>().is_ok())
                .map_or(s, |(f, _)| f)
        });
    if std::path::Path::new(scene_file).is_file() {
        paths.input("--scene", std::path::Path::new(scene_file));
    }
    paths.output("-o", &a.out);
    if let Some(p) = &a.edges_png {
        paths.output("--edges-png", p);
    }
    if let Some(d) = &a.write_asset {
        paths.output("--write-asset", d);
    }
    paths.check().map_err(|e| super::Failure::Usage(e.into()))?;
    // An unknown preset or view is refused before the asset is written or anything rendered.
    reference::Scene::load(&a.scene).map_err(classified)?;
    let opts = reference::ReferenceOptions {
        samples_per_axis: a.spp,
        seed: a.seed,
        size: a.size,
        edges_png: a.edges_png,
    };
    // The asset first: a scene that cannot be written as one (an asset scene) fails before
    // anything is rendered.
    if let Some(dir) = &a.write_asset {
        let w = reference::asset::write_named_scene_asset(&a.scene, dir).map_err(classified)?;
        print(&format!("{w}\n"))?;
    }
    let rep = reference::render_scene_to_exr(&a.scene, &a.out, &opts).map_err(classified)?;
    print(&format!("{rep}\n"))
}
