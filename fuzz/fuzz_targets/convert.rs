//! The converter end to end (`ptexpack convert`) on small inputs: a bundle (fuzz/src/lib.rs) of
//! a .ptx (the first at the top), optionally its mesh (`.obj`, `.gltf`, `.glb`), `VIEWS.json`
//! and a `faces/` folder, with every option of [`Settings`] drawn from the bundle's head: any
//! set of runtimes, caps, mips, float format, colour space, KTX2 or PNG, zstd, block
//! compression and its quality and agreement passes, reconstruction, the view budget, the
//! streaming path (a `--memory` of 0 to 254 KiB), a report, atlas padding, the page layout, and a
//! second, incremental run.
//!
//! The output directory must be complete or absent: after an error it does not exist and
//! nothing is left beside it; after success every file the manifest lists is there with its
//! size, `ptexpack info OUTDIR` describes it, a KTX2 output loads in the verifier's loader, and
//! converting again incrementally finds it up to date.
//!
//! Inputs whose cost is plain up front are capped as a careful caller would: faces above
//! 64×64 get a `max_res`, files of more than 256 faces and views of more than 2^16 pixels in
//! all are skipped.
//!
//! -max_len=65536 (fuzz/run.sh).
#![no_main]

use std::path::Path;

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use ptexpack::settings::{
    BcQuality, ColorSpace, Compression, FloatFormat, OutputFormat, Reconstruction, Runtime,
    Settings, ViewBudgetSettings,
};

#[derive(Debug, Default, Arbitrary)]
struct Opts {
    /// Bit i: `Runtime::ALL[i]` (none: the defaults).
    runtimes: u8,
    /// 0: no cap; else 2^(n % 7).
    max_res: u8,
    /// 0: none; else n / 8 texels per world unit.
    density: u8,
    /// 0: full chains; else n % 8.
    mip_levels: u8,
    float32: bool,
    srgb: bool,
    png: bool,
    /// 0: none; else zstd level n % 4.
    zstd: u8,
    compress: u8,
    bc_quality: u8,
    bc_agree_passes: u8,
    reconstruction: u8,
    mesh: bool,
    faces: bool,
    views: bool,
    texels_per_pixel: u8,
    anisotropy: u8,
    report: bool,
    /// Odd: stream the faces from the file, with a budget of n / 2 × 2 KiB (1: every face
    /// streamed, through the smallest cache).
    stream: u8,
    atlas_padding: u8,
    again: bool,
    /// The page layout (`--layout pages`) instead of the class layout.
    pages: bool,
}

const MAX_FACES: usize = 256;
const MAX_SIDE: usize = 64;
const MAX_VIEW_PIXELS: u64 = 1 << 16;

fn settings(o: &Opts, dir: &Path, ptx: &Path, mesh: Option<&str>) -> Option<Settings> {
    let mut s = Settings::new(
        mesh.filter(|_| o.mesh).map(|m| dir.join(m)),
        ptx.to_path_buf(),
        dir.join("out"),
    );
    let r: Vec<Runtime> = Runtime::ALL
        .into_iter()
        .enumerate()
        .filter(|(i, _)| o.runtimes & (1 << i) != 0)
        .map(|(_, r)| r)
        .collect();
    if !r.is_empty() {
        s.runtimes = r;
    }
    s.max_res = (o.max_res != 0).then(|| 1 << (o.max_res % 7));
    s.texel_density = (o.density != 0).then(|| o.density as f64 / 8.0);
    s.mip_levels = (o.mip_levels != 0).then_some((o.mip_levels % 8) as u32);
    s.float_format = if o.float32 {
        FloatFormat::F32
    } else {
        FloatFormat::F16
    };
    s.color_space = if o.srgb {
        ColorSpace::Srgb
    } else {
        ColorSpace::Linear
    };
    s.format = if o.png {
        OutputFormat::Png
    } else {
        OutputFormat::Ktx2
    };
    s.zstd = (o.zstd != 0).then_some((o.zstd % 4) as i32);
    s.compress = Compression::ALL[o.compress as usize % Compression::ALL.len()];
    s.bc_quality = BcQuality::ALL[o.bc_quality as usize % BcQuality::ALL.len()];
    s.bc_agree_passes = (o.bc_agree_passes % 3) as u32;
    s.reconstruction = match o.reconstruction % 3 {
        0 => Reconstruction::default(),
        1 => Reconstruction::Box2,
        _ => Reconstruction::CatmullRom,
    };
    if o.faces && mesh.is_some() && dir.join("faces").is_dir() {
        s.faces = Some(dir.join("faces"));
        s.mesh = mesh.map(|m| dir.join(m));
    }
    if o.views {
        let file = dir.join("VIEWS.json");
        if let Ok(v) = reference::views::Views::read(&file) {
            let pixels: u64 = v
                .views
                .iter()
                .map(|v| v.width as u64 * v.height as u64)
                .sum();
            if pixels > MAX_VIEW_PIXELS {
                return None;
            }
        }
        let mut vb = ViewBudgetSettings::new(file);
        vb.texels_per_pixel = 0.25 * (1 + o.texels_per_pixel % 8) as f64;
        vb.anisotropy = 1 + (o.anisotropy % 16) as u32;
        s.views = Some(vb);
    }
    if o.report {
        s.report = Some(dir.join("report.json"));
    }
    if o.stream & 1 == 1 {
        s.memory = u64::from(o.stream >> 1) << 11;
    }
    s.atlas_padding = (o.atlas_padding % 9) as u32;
    if o.pages {
        s.layout = format::Layout::Pages;
    }
    Some(s)
}

/// The faces' sides, read as the converter will (None: the .ptx does not open).
fn largest_side(ptx: &Path) -> Option<(usize, usize)> {
    let r = ptex::PtexReader::open(ptx).ok()?;
    let side = r
        .face_infos()
        .iter()
        .map(|f| f.res.u().max(f.res.v()))
        .max()
        .unwrap_or(1);
    Some((r.nfaces(), side))
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fuzz_target!(|data: &[u8]| {
    let bundle = ptexpack_fuzz::split(data);
    let o: Opts = ptexpack_fuzz::options(bundle.head);
    let top = |ext: &[&str]| {
        bundle
            .files
            .iter()
            .map(|(n, _)| n.as_str())
            .find(|n| !n.contains('/') && ext.iter().any(|e| n.ends_with(e)))
    };
    let Some(ptx_name) = top(&[".ptx"]) else {
        return;
    };
    let mesh_name = top(&[".obj", ".gltf", ".glb"]);
    let dir = ptexpack_fuzz::scratch("convert");
    bundle.write_to(&dir);
    let ptx = dir.join(ptx_name);
    let Some(mut s) = settings(&o, &dir, &ptx, mesh_name) else {
        return;
    };
    if s.faces.is_none() {
        if let Some((n, side)) = largest_side(&ptx) {
            if n > MAX_FACES {
                return;
            }
            if side > MAX_SIDE && s.max_res.is_none_or(|m| m as usize > MAX_SIDE) {
                s.max_res = Some(MAX_SIDE as u32);
            }
        }
    } else {
        // Per-face images: the cap is what keeps the arrays small.
        s.max_res = Some(s.max_res.unwrap_or(MAX_SIDE as u32).min(MAX_SIDE as u32));
    }
    let before = entries(&dir);
    // The bundle may hold a file where the report goes: a failed conversion leaves it as it was.
    let report_before = s.report.as_ref().and_then(|p| std::fs::read(p).ok());
    let out = s.out_dir.clone();
    match ptexpack::convert(&s) {
        Err(e) => {
            assert!(
                !out.exists(),
                "a failed conversion ({e}) left {}",
                out.display()
            );
            assert_eq!(
                entries(&dir),
                before,
                "a failed conversion ({e}) left files beside its output"
            );
            assert_eq!(
                s.report.as_ref().and_then(|p| std::fs::read(p).ok()),
                report_before,
                "a failed conversion ({e}) changed the file at the report's path"
            );
        }
        Ok(report) => {
            assert!(!report.up_to_date);
            let manifest = format::manifest::Manifest::read(&out).expect("written manifest reads");
            for (file, size) in manifest.listed_files() {
                let meta = std::fs::metadata(out.join(file))
                    .unwrap_or_else(|e| panic!("listed file {file}: {e}"));
                if let Some(size) = size {
                    assert_eq!(meta.len(), size, "{file}");
                }
            }
            let _ = ptexpack::convert::describe::manifest_summary(&manifest, &out);
            if s.format == OutputFormat::Ktx2 {
                if let Err(e) = verify::load::Asset::load(&out) {
                    panic!("the verifier's loader refuses the output: {e}");
                }
            }
            if o.again {
                s.incremental = true;
                let again = ptexpack::convert(&s).expect("the same conversion again");
                assert!(
                    again.up_to_date,
                    "an unchanged conversion is not up to date"
                );
            }
        }
    }
});
