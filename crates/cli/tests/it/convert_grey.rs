//! One-channel (grey) sources are stored in two channels (`rg8unorm`, `rg16float`,
//! `rg32float`: the value in R, the alpha role in G) instead of four. The grey arrays must
//! hold exactly what the RGBA arrays of the same texels widened to three channels hold — R is
//! their R (= G = B), G their A — at half the bytes, for every runtime's arrays.

use ptex::format::{DataType, MeshType, Res};
use ptex::write::TextureSpec;
use ptexpack::encode::ArrayKind;
use ptexpack::plan::TexelFormat;
use ptexpack::settings::{FloatFormat, Runtime};
use testkit::source::write_ptx;
use testkit::Scratch;

use crate::common::{run, settings};

/// A 3 × 2 grid of faces at mixed resolutions, one grey value per texel (as `dt`), written
/// with `channels` identical channels.
fn write_grey(dir: &std::path::Path, dt: DataType, channels: usize) -> std::path::PathBuf {
    let mesh = ptexpack::input::synth::grid_mesh(6).expect("3 x 2 grid");
    let res = [(4, 4), (2, 3), (5, 1), (3, 3), (0, 2), (4, 2)];
    let path = dir.join(format!("grey{channels}.ptx"));
    let mut spec = TextureSpec::new(MeshType::Quad, dt, channels);
    spec.mipmaps = false;
    write_ptx(
        &path,
        &mesh,
        &spec,
        &|f| Res::new(res[f].0, res[f].1),
        &|t, data| {
            let (f, i, j) = (t.face, t.i, t.j);
            let x = 0.5 + 0.45 * ((f as f64 + 0.3 * i as f64) * 0.9).sin() * (0.2 * j as f64).cos();
            for _ in 0..channels {
                match dt {
                    DataType::U8 => data.push((x * 255.0).round() as u8),
                    DataType::U16 => {
                        data.extend_from_slice(&((x * 65535.0).round() as u16).to_le_bytes())
                    }
                    _ => data.extend_from_slice(&(x as f32).to_le_bytes()),
                }
            }
        },
    );
    path
}

#[test]
fn grey_arrays_hold_the_rgba_arrays_r_and_a_in_half_the_bytes() {
    for (dt, float, want) in [
        (DataType::U8, FloatFormat::F16, TexelFormat::Rg8Unorm),
        (DataType::U16, FloatFormat::F16, TexelFormat::Rg16Float),
        (DataType::F32, FloatFormat::F32, TexelFormat::Rg32Float),
    ] {
        let dir = Scratch::new(&format!("convert_grey_{}", want.name()));
        let (one, three) = (write_grey(&dir, dt, 1), write_grey(&dir, dt, 3));
        let convert = |p: &std::path::Path| {
            let mut s = settings(None, p.to_path_buf(), &Runtime::per_face());
            s.float_format = float;
            run(&s)
        };
        let (g, c) = (convert(&one), convert(&three));
        assert_eq!(g.plan.format, want);
        let mut texels = 0;
        assert_eq!(g.encoded.arrays.len(), c.encoded.arrays.len());
        for (a, b) in g.encoded.arrays.iter().zip(&c.encoded.arrays) {
            assert_eq!(
                (a.kind, a.width, a.height, a.layers),
                (b.kind, b.width, b.height, b.layers)
            );
            if matches!(a.kind, ArrayKind::CornerOne | ArrayKind::CellOne) {
                assert_eq!(a.levels, b.levels, "{}", a.name);
                continue;
            }
            assert_eq!(a.format, want, "{}", a.name);
            assert_eq!(2 * a.payload_bytes(), b.payload_bytes(), "{}", a.name);
            let (gb, cb) = (a.format.bytes(), b.format.bytes());
            let half = cb / 4;
            for (la, lb) in a.levels.iter().zip(&b.levels) {
                for (ta, tb) in la.chunks_exact(gb).zip(lb.chunks_exact(cb)) {
                    // R, and G against A.
                    assert_eq!(&ta[..half], &tb[..half], "{} R", a.name);
                    assert_eq!(&ta[half..], &tb[3 * half..], "{} G vs A", a.name);
                    // The RGBA source really is grey.
                    assert_eq!(&tb[..half], &tb[half..2 * half]);
                    texels += 1;
                }
            }
        }
        assert!(texels > 1000, "{texels}");
    }
}

/// On the GPU (lavapipe in CI), every runtime renders a grey asset exactly as the RGB copy of
/// its texels: the shaders widen the two channels back to RGBA.
#[cfg(feature = "verify")]
#[test]
fn grey_assets_render_as_their_rgb_copies() {
    if let Err(e) = verify::Gpu::new() {
        assert!(
            !std::env::var("CI").is_ok_and(|v| v == "true"),
            "CI=true and no GPU adapter: {e}"
        );
        eprintln!("skipped: no GPU adapter ({e})");
        return;
    }
    let dir = Scratch::new("convert_grey_gpu");
    let mut means = Vec::new();
    for channels in [1, 3] {
        let ptx = write_grey(&dir, DataType::U16, channels);
        let out = dir.join(format!("out{channels}"));
        let mut s = ptexpack::Settings::new(None, ptx.clone(), out.clone());
        s.runtimes = Runtime::per_face();
        ptexpack::convert(&s).expect("convert");
        let report = dir.join(format!("report{channels}"));
        let st = crate::exe()
            .command()
            .args(["verify", "--asset"])
            .arg(&out)
            .arg("--ptex")
            .arg(&ptx)
            .args([
                "--views", "0", "--msaa", "1,4", "--size", "64x64", "--frames", "0", "--spp", "4",
                "-o",
            ])
            .arg(&report)
            .output()
            .expect("run verify");
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let r: serde_json::Value =
            serde_json::from_slice(&std::fs::read(report.join("report.json")).expect("report"))
                .expect("json");
        let runs: Vec<(String, u64, f64)> = r["runs"]
            .as_array()
            .expect("runs")
            .iter()
            .filter(|r| r["status"] == "ok")
            .map(|r| {
                (
                    format!("{} {}", r["runtime"], r["msaa"]),
                    r["pixels"].as_u64().unwrap_or(0),
                    r["mean"].as_f64().unwrap_or(f64::NAN),
                )
            })
            .collect();
        assert!(runs.len() >= 10, "{runs:?}");
        means.push(runs);
    }
    for (g, c) in means[0].iter().zip(&means[1]) {
        eprintln!("{}: grey mean {:.6}, rgb mean {:.6}", g.0, g.2, c.2);
        assert_eq!((&g.0, g.1), (&c.0, c.1));
        assert!(g.1 > 500, "{g:?}");
        assert!(
            (g.2 - c.2).abs() <= 1e-9 + 1e-6 * c.2,
            "{}: {} vs {}",
            g.0,
            g.2,
            c.2
        );
    }
}

/// `--compress auto` stores a grey 8-bit source's arrays as BC5 (the two channels: value and
/// coverage), which decode near the uncompressed rg8unorm texels; BC7 and BC1 are refused for
/// it, before any file is written.
#[test]
fn grey_arrays_compress_to_bc5() {
    use ptexpack::settings::Compression;
    let dir = Scratch::new("convert_grey_bc5");
    let ptx = write_grey(&dir, DataType::U8, 1);
    let out = |tag: &str| dir.join(format!("out-{tag}"));
    let mut s = ptexpack::Settings::new(None, ptx.clone(), out("raw"));
    s.runtimes = vec![Runtime::Discard, Runtime::Traverse];
    ptexpack::convert(&s).expect("uncompressed");
    s.out_dir = out("bc5");
    s.compress = Compression::Auto;
    ptexpack::convert(&s).expect("auto");
    let read = |d: &std::path::Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(d.join("manifest.json")).expect("manifest"))
            .expect("json")
    };
    let (raw, bc) = (read(&out("raw")), read(&out("bc5")));
    let mut compressed = 0;
    let (mut sum, mut n, mut worst) = (0f64, 0usize, 0u8);
    for a in bc["arrays"].as_array().expect("arrays") {
        let name = a["name"].as_str().expect("name");
        if a["compressed"] != true {
            continue;
        }
        compressed += 1;
        assert_eq!(a["format"], "bc5unorm", "{name}");
        let u = raw["arrays"]
            .as_array()
            .expect("arrays")
            .iter()
            .find(|x| x["name"] == name)
            .expect("same array");
        assert_eq!(u["format"], "rg8unorm");
        let file = |m: &serde_json::Value, d: &std::path::Path| {
            std::fs::read(d.join(m["files"][0]["file"].as_str().expect("file"))).expect("ktx2")
        };
        let (bb, ub) = (file(a, &out("bc5")), file(u, &out("raw")));
        let (br, ur) = (
            ktx2::Reader::new(&bb[..]).expect("parses"),
            ktx2::Reader::new(&ub[..]).expect("parses"),
        );
        assert_eq!(
            br.header().format.map(|f| f.value()),
            Some(141),
            "{name}: BC5_UNORM"
        );
        let (pw, ph) = (
            br.header().pixel_width as usize,
            br.header().pixel_height as usize,
        );
        let (uw, uh) = (
            ur.header().pixel_width as usize,
            ur.header().pixel_height as usize,
        );
        let (blocks, texels) = (
            br.levels().next().expect("level 0").data,
            ur.levels().next().expect("level 0").data,
        );
        let layers = br.header().layer_count.max(1) as usize;
        let per_layer = (pw / 4) * (ph / 4) * 16;
        for s in 0..layers {
            for by in 0..ph / 4 {
                for bx in 0..pw / 4 {
                    let o = s * per_layer + (by * (pw / 4) + bx) * 16;
                    let mut rg = [0u8; 32];
                    bcdec_rs::bc5(&blocks[o..o + 16], &mut rg, 8, false);
                    for i in 0..16 {
                        let (x, y) = (4 * bx + i % 4, 4 * by + i / 4);
                        if x >= uw || y >= uh {
                            continue; // block padding
                        }
                        let t = ((s * uh + y) * uw + x) * 2;
                        for c in 0..2 {
                            let e = rg[2 * i + c].abs_diff(texels[t + c]);
                            sum += e as f64;
                            n += 1;
                            worst = worst.max(e);
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "{compressed} BC5 arrays; decoded vs rg8unorm: mean {:.3} steps, worst {worst}",
        sum / n as f64
    );
    assert!(compressed >= 2, "{compressed}");
    assert!(
        sum / n as f64 <= 2.0 && worst <= 16,
        "mean {} worst {worst}",
        sum / n as f64
    );
    // BC7 and BC1 would widen the grey arrays: refused, nothing written.
    for c in [Compression::Bc7, Compression::Bc1] {
        s.compress = c;
        s.out_dir = out(c.name());
        let e = ptexpack::convert(&s).expect_err("refused");
        assert!(e.is_usage() && e.to_string().contains("bc5"), "{e}");
        assert!(!s.out_dir.exists());
    }
}
