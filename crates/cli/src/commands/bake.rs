//! `ptexpack bake`: a UV-mapped model's colour texture baked into a .ptx.

use std::path::PathBuf;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::Args;

use format::DataType;
use ptexpack::input::bake::{self, BakeOptions};

use super::{input_file, output_file, print, Failure, Outcome};

#[derive(Args)]
pub struct BakeArgs {
    /// The model: .obj (with mtllib / usemtl / map_Kd and vt), .gltf or .glb (TEXCOORD_0,
    /// baseColorTexture).
    model: PathBuf,
    /// The .ptx to write (atomically).
    #[arg(short, long, value_name = "OUT.ptx")]
    out: PathBuf,
    /// Texels per source-texture pixel along a face's edges: each face side is the next power
    /// of two of D × its length in texture pixels. Default 1. (convert's --texel-density is
    /// per world unit instead.)
    #[arg(long, value_name = "D", conflicts_with = "res")]
    texel_density: Option<f64>,
    /// Every face N×N texels (a power of two, 1 to 4096).
    #[arg(long, value_name = "N")]
    res: Option<u32>,
    /// K×K sample points per texel (1 to 16).
    #[arg(long, value_name = "K", default_value_t = 4)]
    samples: u32,
    /// uint8: colour sRGB-encoded as the source (convert with --color-space srgb);
    /// float32: linear.
    #[arg(long, value_name = "TYPE", default_value = "uint8",
          value_parser = PossibleValuesParser::new(["uint8", "float32"])
              .try_map(|s| s.parse::<DataType>()))]
    data_type: DataType,
}

pub fn run(a: BakeArgs) -> Outcome {
    input_file(&a.model)?;
    output_file(&a.out, "-o", Some("ptx"))?;
    let options = BakeOptions::from_flags(a.res, a.texel_density, a.samples, a.data_type)
        .map_err(Failure::usage)?;
    let started = std::time::Instant::now();
    let r = bake::bake(&a.model, &a.out, &options).map_err(|e| Failure::Input(e.into()))?;
    let secs = started.elapsed().as_secs_f64();
    print(&format!(
        "{}: {} faces ({} quads recovered from triangle pairs, {} polygons as subfaces), {} texels, {} x{}, {} bytes, {:.0} texels/s\n",
        a.out.display(),
        r.faces,
        r.recovered_quads,
        r.subface_polygons,
        r.texels,
        r.spec.data_type.name(),
        r.spec.nchannels,
        r.bytes,
        r.texels as f64 / secs.max(1e-9)
    ))
}
