//! The bake stage's input (`ptexpack bake`): a UV-mapped model with a colour texture, as a
//! bundle (fuzz/src/lib.rs) — the model (the first `.obj`, `.gltf` or `.glb` at the top) with
//! whatever it refers to (`mtllib` files, `map_Kd` images, glTF buffers and images), and the
//! bake options in the bundle's head. A bake that succeeds must have written a .ptx that opens
//! with the faces it reports, every face readable.
//!
//! -max_len=16384 (fuzz/run.sh).
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use ptex::PtexReader;
use ptexpack::input::bake::{bake, BakeOptions, Resolution, Storage};

/// The options, from the head.
#[derive(Debug, Default, Arbitrary)]
struct Opts {
    /// 0: density; else a fixed resolution 2^(n % 4).
    fixed: u8,
    /// Density 2^-(n % 8) texels per source pixel.
    density: u8,
    samples: u8,
    float: bool,
}

/// Most texels a bake may make here (the library's guard is for real models).
const MAX_TEXELS: u64 = 1 << 18;

fuzz_target!(|data: &[u8]| {
    let bundle = ptexpack_fuzz::split(data);
    let o: Opts = ptexpack_fuzz::options(bundle.head);
    let Some(model) = bundle.files.iter().map(|(n, _)| n).find(|n| {
        !n.contains('/') && (n.ends_with(".obj") || n.ends_with(".gltf") || n.ends_with(".glb"))
    }) else {
        return;
    };
    let dir = ptexpack_fuzz::scratch("bake_model");
    bundle.write_to(&dir);
    let options = BakeOptions {
        resolution: if o.fixed == 0 {
            Resolution::Density(1.0 / (1u32 << (o.density % 8)) as f64)
        } else {
            Resolution::Fixed {
                log2: (o.fixed % 4) as i8,
            }
        },
        samples: 1 + (o.samples % 4) as u32,
        storage: if o.float {
            Storage::Linear32
        } else {
            Storage::Srgb8
        },
        max_texels: MAX_TEXELS,
    };
    let out = dir.join("baked.ptx");
    let Ok(report) = bake(&dir.join(model), &out, &options) else {
        assert!(!out.exists(), "a failed bake left its output");
        return;
    };
    let r = PtexReader::open(&out).expect("baked .ptx opens");
    assert_eq!(r.nfaces(), report.faces);
    for f in 0..r.nfaces() {
        r.face_data(f).expect("baked face reads");
    }
});
