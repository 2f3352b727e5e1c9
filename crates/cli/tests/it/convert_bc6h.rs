//! `convert --compress bc6h|auto` on HDR colour (encode/bc/hdr.rs): the colour arrays
//! become BC6H (vkFormat 143), the coverage moves to one-arrays (BC4, vkFormat 139), and the
//! blocks, read back with the `ktx2` crate and decoded with bcdec_rs (neither written here),
//! hold the uncompressed conversion's texels within BC6H's usual error — values far above 1
//! included. HDR sources with alpha or one channel are usage errors before any work.

use std::path::{Path, PathBuf};

use ptex::format::{DataType, MeshType, Res};
use ptex::utils::half_to_f32;
use ptex::write::TextureSpec;
use ptexpack::settings::{Compression, Runtime, Settings};
use testkit::source::write_ptx;
use testkit::Scratch;

/// A 3 × 2 grid of faces at mixed resolutions, f32 texels of `channels` channels with values
/// from 1.5 to about 22 (HDR: beyond any unorm format), within ±25% of each face's level.
fn write_hdr(dir: &Path, channels: usize) -> PathBuf {
    let mesh = ptexpack::input::synth::grid_mesh(6).expect("3 x 2 grid");
    let res = [(5, 5), (4, 3), (5, 2), (3, 3), (2, 4), (4, 4)];
    let path = dir.join(format!("hdr{channels}.ptx"));
    let mut spec = TextureSpec::new(MeshType::Quad, DataType::F32, channels);
    if channels == 4 {
        spec.alpha_channel = Some(3);
    }
    write_ptx(
        &path,
        &mesh,
        &spec,
        &|f| Res::new(res[f].0, res[f].1),
        &|t, data| {
            let f = t.face;
            let [u, v] = t.uv();
            for c in 0..channels {
                let wave = ((f + c) as f64 + 2.0 * u + 1.3 * v).sin();
                let x = (2.0 + 3.0 * f as f64) * (1.0 + 0.25 * wave);
                data.extend_from_slice(&(x as f32).to_le_bytes());
            }
        },
    );
    path
}

fn settings(ptx: &Path, out: &Path, compress: Compression) -> Settings {
    let mut s = Settings::new(None, ptx.to_path_buf(), out.to_path_buf());
    s.runtimes = Runtime::per_face();
    s.compress = compress;
    s
}

/// Level 0 of a KTX2 file: (vkFormat, padded width, height, layers, bytes).
fn level0(path: &Path) -> (u32, usize, usize, usize, Vec<u8>) {
    let bytes = std::fs::read(path).expect("ktx2");
    let r = ktx2::Reader::new(&bytes[..]).expect("ktx2 parses");
    let h = r.header();
    let vk = h.format.map_or(0, |f| f.value());
    let data = r.levels().next().expect("level 0").data.to_vec();
    (
        vk,
        h.pixel_width as usize,
        h.pixel_height as usize,
        h.layer_count.max(1) as usize,
        data,
    )
}

#[test]
fn hdr_colour_compresses_to_bc6h_with_coverage_in_bc4_one_arrays() {
    let dir = Scratch::new("convert_bc6h");
    let ptx = write_hdr(&dir, 3);
    // The uncompressed conversion, in memory: the texels BC6H must reproduce.
    let plain = ptexpack::convert::prepare(&settings(&ptx, &dir.join("unused"), Compression::None))
        .expect("convert");
    for mode in [Compression::Bc6h, Compression::Auto] {
        let out = dir.join(format!("out-{}", mode.name()));
        ptexpack::convert(&settings(&ptx, &out, mode)).expect("convert");
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("manifest.json")).expect("manifest"))
                .expect("json");
        assert_eq!(m["coverage"], "one-arrays", "{mode:?}");
        let (mut bc6h, mut bc4, mut worst, mut sum, mut n) = (0, 0, 0f64, 0f64, 0u64);
        for a in m["arrays"].as_array().expect("arrays") {
            let name = a["name"].as_str().expect("name");
            let (vk, w, h, layers, data) = level0(&out.join(format!("{name}.ktx2")));
            let compressed = a["compressed"] == true;
            match vk {
                143 => bc6h += 1,
                139 => bc4 += 1,
                _ => {
                    assert!(!compressed, "{name}: vkFormat {vk}");
                    continue;
                }
            }
            assert!(compressed && w % 4 == 0 && h % 4 == 0, "{name} {w}x{h}");
            if vk != 143 {
                continue;
            }
            assert!(
                !name.contains("one"),
                "{name}: coverage is never BC6H (no alpha)"
            );
            let src = plain
                .encoded
                .arrays
                .iter()
                .find(|p| p.name == name)
                .expect("the uncompressed array");
            let (uw, uh) = (src.width as usize, src.height as usize);
            assert_eq!(
                (a["used_width"].as_u64(), a["used_height"].as_u64()),
                (Some(uw as u64), Some(uh as u64))
            );
            let bpt = src.format.bytes();
            for s in 0..layers {
                for y in 0..uh {
                    for x in 0..uw {
                        let (bx, by) = (x / 4, (s * h + y) / 4);
                        let k = by * (w / 4) + bx;
                        let mut d = [0f32; 48];
                        bcdec_rs::bc6h_float(&data[16 * k..16 * k + 16], &mut d, 12, false);
                        let t = 4 * ((s * h + y) % 4) + x % 4;
                        let o = ((s * uh + y) * uw + x) * bpt;
                        for c in 0..3 {
                            let v = match bpt {
                                8 => half_to_f32(u16::from_le_bytes([
                                    src.levels[0][o + 2 * c],
                                    src.levels[0][o + 2 * c + 1],
                                ])),
                                _ => f32::from_le_bytes(
                                    src.levels[0][o + 4 * c..o + 4 * c + 4]
                                        .try_into()
                                        .expect("4 bytes"),
                                ),
                            } as f64;
                            let e = (d[3 * t + c] as f64 - v).abs() / v.abs().max(1.0);
                            worst = worst.max(e);
                            sum += e;
                            n += 1;
                        }
                    }
                }
            }
        }
        let mean = sum / n.max(1) as f64;
        eprintln!(
            "{mode:?}: {bc6h} BC6H arrays, {bc4} BC4, relative error mean {mean:.5} worst {worst:.4} over {n} channels"
        );
        assert!(bc6h >= 3 && bc4 >= 3, "{bc6h} BC6H, {bc4} BC4 arrays");
        assert!(n > 1000, "{n}");
        // BC6H interpolates half-float bit patterns: within a face it keeps well under 1% of
        // the value on average; a block holding a border beside a face 5x brighter has palette
        // steps of a few tens of per cent (measured: mean 0.0035, worst 0.147).
        assert!(mean < 0.01 && worst < 0.25, "mean {mean} worst {worst}");
    }
}

#[test]
fn hdr_alpha_and_grey_sources_are_usage_errors_before_any_work() {
    let dir = Scratch::new("convert_bc6h_usage");
    for (channels, mode, why) in [
        (4, "bc6h", "alpha"),
        (4, "auto", "alpha"),
        (1, "bc6h", "one colour channel"),
        (3, "bc7", "bc6h"),
    ] {
        let ptx = write_hdr(&dir, channels);
        let out = dir.join("o");
        let o = crate::exe()
            .command()
            .arg("convert")
            .arg("--ptex")
            .arg(&ptx)
            .args(["--compress", mode, "-q", "-o"])
            .arg(&out)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{channels} {mode}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(err.contains(why), "{channels} {mode}: {err}");
        assert!(!out.exists(), "nothing written");
    }
}
