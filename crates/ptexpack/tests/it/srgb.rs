//! `--color-space srgb` (DESIGN §5: 8-bit sources stay RGBA8, linear or sRGB as declared):
//! constants survive every level, filtering happens in linear light, the Purnomo boundary
//! agreement stays byte-exact, and the files and manifest declare R8G8B8A8_SRGB.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use mesh::{self, Topology};
use ptex::format::{DataType, MeshType, Res};
use ptex::write::TextureSpec;
use ptexpack::encode::ArrayKind;
use ptexpack::plan::TexelFormat;
use ptexpack::settings::{ColorSpace, Runtime};
use testkit::source::write_ptx;
use testkit::Scratch;

use crate::common::*;

fn example_mesh() -> PathBuf {
    testkit::fixtures::workspace_root().join("fixtures/example/cube.obj")
}

/// Writes an 8-bit .ptx on the example cube (mesh in the meta keys), every face at `res`,
/// texel (i, j) of face f being `texel(f, i, j)` (`nch` channels, alpha last when `alpha`).
fn write_cube(
    dir: &Path,
    name: &str,
    res: Res,
    nch: usize,
    alpha: bool,
    texel: &dyn Fn(usize, usize, usize) -> Vec<u8>,
) -> PathBuf {
    let m = mesh::load(&example_mesh()).unwrap();
    let path = dir.join(name);
    let mut spec = TextureSpec::new(MeshType::Quad, DataType::U8, nch);
    spec.alpha_channel = alpha.then_some(nch - 1);
    write_ptx(&path, &m, &spec, &|_| res, &|t, data| {
        data.extend(texel(t.face, t.i, t.j))
    });
    path
}

fn srgb_settings(ptx: PathBuf, runtimes: &[Runtime]) -> ptexpack::Settings {
    let mut s = settings(None, ptx, runtimes);
    s.color_space = ColorSpace::Srgb;
    s
}

/// `round(OETF(x) · 255)`, written out here from IEC 61966-2-1 (independent of the crate).
fn oetf8(x: f64) -> u8 {
    let e = if x <= 0.0031308 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    (e * 255.0).round() as u8
}

fn eotf(b: u8) -> f64 {
    let c = b as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// (1) Constant sRGB bytes in R and G (B varies, so that faces keep their resolution and full
/// chains) come back as the same bytes at every level of every runtime's arrays.
#[test]
fn constant_bytes_survive_every_level() {
    let dir = Scratch::new("srgb-constant");
    for (r, g) in [(0u8, 255u8), (1, 254), (10, 11), (54, 128), (187, 188)] {
        let ptx = write_cube(&dir, "c.ptx", Res::new(3, 3), 3, false, &|f, i, j| {
            vec![r, g, ((f * 37 + i * 29 + j * 53) % 256) as u8]
        });
        let c = run(&srgb_settings(
            ptx,
            &[Runtime::Discard, Runtime::DiscardPlain, Runtime::Bordered],
        ));
        let mut levels = 0;
        for a in &c.encoded.arrays {
            assert_eq!(a.format, TexelFormat::Rgba8Srgb, "{}", a.name);
            assert!(a.levels.len() >= 4, "{}: full chains", a.name);
            for (l, data) in a.levels.iter().enumerate() {
                for (k, t) in data.chunks_exact(4).enumerate() {
                    assert_eq!(
                        (t[0], t[1], t[3]),
                        (r, g, 255),
                        "{} level {l} texel {k}",
                        a.name
                    );
                }
                levels += 1;
            }
        }
        assert!(levels >= 12);
    }
}

/// (2) A checker of sRGB 0 and 255 (2 × 2 texels per face: one texel per square) averages in
/// linear light: its first mip level stores OETF(0.5) · 255 ≈ 188, not the 128 of averaging
/// the encoded bytes.
#[test]
fn mips_average_in_linear_light() {
    let dir = Scratch::new("srgb-checker");
    let want = oetf8(0.5);
    assert_eq!(want, 188);
    for res in [Res::new(1, 1), Res::new(3, 3)] {
        let ptx = write_cube(&dir, "k.ptx", res, 3, false, &|_, i, j| {
            let v = if (i + j) % 2 == 0 { 0 } else { 255 };
            vec![v; 3]
        });
        let c = run(&srgb_settings(ptx, &[Runtime::DiscardPlain]));
        for a in c.encoded.arrays_of(ArrayKind::Cell) {
            let l0: Vec<u8> = a.levels[0].chunks_exact(4).map(|t| t[0]).collect();
            assert!(l0.iter().all(|&b| b == 0 || b == 255), "{}", a.name);
            for l in 1..a.levels.len() {
                for t in a.levels[l].chunks_exact(4) {
                    assert_eq!(t, &[want, want, want, 255], "{} level {l}", a.name);
                }
            }
        }
        // The same input declared linear averages the bytes.
        let mut s = srgb_settings(c.set.source.path().to_path_buf(), &[Runtime::DiscardPlain]);
        s.color_space = ColorSpace::Linear;
        let lin = run(&s);
        for a in lin.encoded.arrays_of(ArrayKind::Cell) {
            assert_eq!(a.format, TexelFormat::Rgba8Unorm);
            assert!(a.levels[1].chunks_exact(4).all(|t| t[0] == 128));
        }
    }
}

/// (3) Continuity of the corner-sampled level 0 in sRGB storage: across every shared edge of
/// the fixture cube the two faces' samples at the coarser side's positions are the same bytes,
/// and all corner samples at a vertex are the same bytes.
#[test]
fn corner_samples_agree_byte_exactly() {
    if shared_fixtures("converts the reference 8-bit cube").is_none() {
        return;
    }
    let (mesh_path, ptx) = (generated("cube.obj"), generated("cube_rgb8.ptx"));
    let mut s = settings(Some(mesh_path.clone()), ptx, &[Runtime::Discard]);
    s.color_space = ColorSpace::Srgb;
    let c = run(&s);
    assert_eq!(c.plan.format, TexelFormat::Rgba8Srgb);
    let m = mesh::load(&mesh_path).unwrap();
    let topo = Topology::quad(&m).unwrap();
    let n = c.set.faces.len();
    let imgs: Vec<_> = (0..n)
        .map(|f| face_image(&c, ArrayKind::Corner, f, 0))
        .collect();
    // Texel of sample i along edge e of a (w+1) × (h+1) corner grid.
    let edge_xy = |w: usize, h: usize, e: usize, i: usize| match e {
        0 => (i, 0),
        1 => (w, i),
        2 => (w - i, h),
        _ => (0, h - i),
    };
    let (mut coarse, mut distinct) = (0, 0);
    for f in 0..n {
        let fi = &c.set.faces[f].info;
        assert!(!fi.is_subface());
        for e in 0..4 {
            let Ok(g) = usize::try_from(fi.adjfaces[e]) else {
                continue;
            };
            let e2 = fi.adjedge(e);
            let (a, b) = (&imgs[f], &imgs[g]);
            let (wa, ha, wb, hb) = (a.w - 1, a.h - 1, b.w - 1, b.h - 1);
            let na = if e % 2 == 0 { wa } else { ha };
            let nb = if e2.is_multiple_of(2) { wb } else { hb };
            let k = na.min(nb);
            for q in 0..=k {
                // Dyadic sizes: the coarser positions are exact on both sides; g runs the
                // edge in the opposite direction.
                let (xa, ya) = edge_xy(wa, ha, e, q * na / k);
                let (xb, yb) = edge_xy(wb, hb, e2, (k - q) * nb / k);
                assert_eq!(
                    a.raw_at(xa, ya),
                    b.raw_at(xb, yb),
                    "face {f} edge {e} vs face {g} edge {e2}, position {q}/{k}"
                );
                coarse += 1;
            }
            distinct += usize::from(a.raw_at(wa / 2, ha / 2) != b.raw_at(wb / 2, hb / 2));
        }
    }
    let mut at: HashMap<u32, Vec<u8>> = HashMap::new();
    for (f, im) in imgs.iter().enumerate() {
        let p = m.polygon(topo.faces[f].polygon as usize);
        let (w, h) = (im.w - 1, im.h - 1);
        for (k, &(x, y)) in [(0, 0), (w, 0), (w, h), (0, h)].iter().enumerate() {
            let raw = im.raw_at(x, y).to_vec();
            let prev = at.entry(p[k]).or_insert_with(|| raw.clone());
            assert_eq!(prev, &raw, "face {f} corner {k} at vertex {}", p[k]);
        }
    }
    assert!(coarse >= 24 * 3 && at.len() == 8, "{coarse} {}", at.len());
    assert!(
        distinct > 0,
        "the faces differ inside: the test sees real data"
    );
}

/// (4) The KTX2 files declare VK_FORMAT_R8G8B8A8_SRGB (43) with an sRGB DFD, the coverage
/// one-arrays stay R8_UNORM, colour is premultiplied in linear light, the manifest records the
/// colour space and formats, and PNG debug images hold the stored bytes as they are.
#[test]
fn files_and_manifest_declare_srgb() {
    let dir = Scratch::new("srgb-files");
    // RGBA8 with a real alpha: colour premultiplied, coverage in one-arrays.
    let ptx = write_cube(&dir, "a.ptx", Res::new(2, 2), 4, true, &|f, i, _| {
        vec![200, 100 + f as u8, 30, [255, 128, 64, 0][i]]
    });
    let all = [
        Runtime::Discard,
        Runtime::DiscardPlain,
        Runtime::Traverse,
        Runtime::Bordered,
        Runtime::Naive,
    ];
    let mut s = srgb_settings(ptx, &all);
    s.out_dir = dir.join("out");
    let rep = ptexpack::convert(&s).unwrap();
    let c = run(&s); // checks every header's VK format against the array's
    let mut seen = (0, 0);
    for a in &c.encoded.arrays {
        let bytes = std::fs::read(s.out_dir.join(format!("{}.ktx2", a.name))).unwrap();
        let r = ktx2::Reader::new(&bytes[..]).expect("parses");
        let one = matches!(a.kind, ArrayKind::CornerOne | ArrayKind::CellOne);
        let (vk, tf) = if one {
            seen.1 += 1;
            (9, ktx2::TransferFunction::Linear)
        } else {
            seen.0 += 1;
            (43, ktx2::TransferFunction::SRGB)
        };
        assert_eq!(r.header().format, ktx2::Format::new(vk), "{}", a.name);
        assert_eq!(r.basic_dfd().unwrap().transfer_function, Some(tf));
        assert_eq!(r.is_alpha_premultiplied(), Some(!one), "{}", a.name);
    }
    assert!(seen.0 > 0 && seen.1 > 0);
    // Premultiplied in linear light: the stored colour byte is OETF(EOTF(s) · alpha).
    let a = c.encoded.arrays_of(ArrayKind::Cell).next().unwrap();
    let face = c.plan.classes[a.class.unwrap() as usize].faces[0] as usize;
    let im = face_image(&c, ArrayKind::Cell, face, 0);
    for (i, alpha) in [255u8, 128, 64, 0].into_iter().enumerate() {
        let t = im.raw_at(i, 0);
        let k = alpha as f64 / 255.0;
        let want = [oetf8(eotf(200) * k), oetf8(eotf(100 + face as u8) * k)];
        assert_eq!((t[0], t[1], t[3]), (want[0], want[1], alpha), "texel {i}");
    }

    let m = format::manifest::Manifest::read(&s.out_dir).unwrap();
    use format::{ColorSpace, TexelFormat};
    assert_eq!(m.color_space, ColorSpace::Srgb);
    assert_eq!(m.settings.color_space, ColorSpace::Srgb);
    assert_eq!(m.texel_format, TexelFormat::Rgba8Srgb);
    for a in &m.arrays {
        let one = a.kind.is_one();
        let want = if one {
            TexelFormat::R8Unorm
        } else {
            TexelFormat::Rgba8Srgb
        };
        assert_eq!(a.format, want);
    }
    assert!(rep.files.iter().any(|f| f.file.ends_with(".ktx2")));

    // PNG debug images: the stored sRGB bytes, not converted.
    let mut p = srgb_settings(c.set.source.path().to_path_buf(), &[Runtime::DiscardPlain]);
    p.format = ptexpack::settings::OutputFormat::Png;
    p.out_dir = dir.join("png");
    ptexpack::convert(&p).unwrap();
    let img = image::open(p.out_dir.join(format!("{}.level0.png", a.name)))
        .unwrap()
        .to_rgba8();
    let mut stored: Vec<[u8; 4]> = a.levels[0]
        .chunks_exact(4)
        .map(|t| [t[0], t[1], t[2], t[3]])
        .collect();
    let mut png: Vec<[u8; 4]> = img.pixels().map(|p| p.0).collect();
    stored.sort();
    png.sort();
    assert_eq!(png, stored);
}

/// 16-bit and float sources refuse `srgb` with a usage error; `linear` is the default.
#[test]
fn srgb_is_refused_for_non_8_bit_sources() {
    assert_eq!(
        ptexpack::Settings::new(None, "x".into(), "y".into()).color_space,
        ColorSpace::Linear
    );
    if shared_fixtures("the non-8-bit source is the reference f16 cube").is_none() {
        return;
    }
    let mut s = srgb_settings(generated("cube_rgba_f16.ptx"), &[Runtime::Discard]);
    s.mesh = Some(generated("cube.obj"));
    let e = ptexpack::convert::prepare(&s).err().expect("refused");
    assert!(e.is_usage(), "{e}");
    assert!(e.to_string().contains("8-bit"), "{e}");
}
