//! `convert --compress` (encode/bc.rs): the compressed KTX2 files read back with the
//! `ktx2` crate and decode with bcdec_rs (neither written here) to texels near the
//! uncompressed conversion's; block-aligned padded sizes; usage errors before any work;
//! bytes independent of the thread count; the boundary agreement never worse than plain
//! per-face encoding.

use std::path::{Path, PathBuf};

use format::manifest::Manifest;
use testkit::cli::succeeded as ok;
use testkit::Scratch;

fn example() -> (PathBuf, PathBuf) {
    let root = testkit::fixtures::workspace_root().join("fixtures/example");
    (root.join("cube.obj"), root.join("cube.ptx"))
}

fn convert(out: &Path, extra: &[&str], threads: Option<&str>) -> std::process::Output {
    let (obj, ptx) = example();
    let mut c = crate::exe().command();
    c.arg("convert")
        .arg(obj)
        .arg("--ptex")
        .arg(ptx)
        .arg("-o")
        .arg(out)
        .args(["-q", "--force"])
        .args(extra);
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t);
    }
    c.output().expect("runs")
}

const RUNTIMES: &str = "discard,discard-plain,bordered,naive";

/// Level 0 of layer `s` of a KTX2 file, decoded to RGBA8 at the file's (padded) size.
fn decode_level0(bytes: &[u8], vk: u32, s: usize) -> (Vec<[u8; 4]>, usize, usize) {
    let r = ktx2::Reader::new(bytes).expect("ktx2 parses");
    let h = r.header();
    let (w, hh) = (h.pixel_width as usize, h.pixel_height as usize);
    let data = r.levels().next().expect("level 0").data;
    let bb = if vk == 139 { 8 } else { 16 };
    let (bw, bh) = (w / 4, hh / 4);
    let layer = &data[s * bw * bh * bb..(s + 1) * bw * bh * bb];
    let mut out = vec![[0u8; 4]; w * hh];
    for by in 0..bh {
        for bx in 0..bw {
            let blk = &layer[(by * bw + bx) * bb..(by * bw + bx + 1) * bb];
            let mut d = [0u8; 64];
            match vk {
                145 | 146 => bcdec_rs::bc7(blk, &mut d, 16),
                133 | 134 => bcdec_rs::bc1(blk, &mut d, 16),
                v => panic!("format {v} not decoded here"),
            }
            for i in 0..16 {
                out[(4 * by + i / 4) * w + 4 * bx + i % 4].copy_from_slice(&d[4 * i..4 * i + 4]);
            }
        }
    }
    (out, w, hh)
}

#[test]
fn compressed_files_parse_are_block_aligned_and_decode_near_the_source() {
    let tmp = Scratch::new("bc-parse");
    let (raw, bc) = (tmp.0.join("raw"), tmp.0.join("bc"));
    ok(&convert(&raw, &["--runtime", RUNTIMES], None));
    ok(&convert(
        &bc,
        &["--runtime", RUNTIMES, "--compress", "bc7"],
        None,
    ));
    let (mr, mb) = (Manifest::read(&raw).unwrap(), Manifest::read(&bc).unwrap());
    let mut compressed = 0;
    for a in &mb.arrays {
        let u = mr.array(&a.name).expect("same arrays");
        assert_eq!(a.used_size(), (u.width, u.height), "{}", a.name);
        let bytes = std::fs::read(bc.join(&a.files[0].file)).unwrap();
        let r = ktx2::Reader::new(&bytes[..]).expect("ktx2 parses");
        let h = r.header();
        assert_eq!((h.pixel_width, h.pixel_height), (a.width, a.height));
        assert_eq!(h.level_count, a.levels);
        assert_eq!(a.levels, u.levels, "{}: the same chain", a.name);
        if !a.compressed {
            assert_eq!(a.format, u.format);
            continue;
        }
        compressed += 1;
        assert_eq!(
            h.format.map(|f| f.value()),
            Some(145),
            "{}: BC7_UNORM",
            a.name
        );
        assert_eq!(a.format.name(), "bc7unorm");
        // Level 0 padded to whole blocks, by less than a block.
        assert!(a.width % 4 == 0 && a.height % 4 == 0, "{}", a.name);
        assert!(
            a.width - u.width < 4 && a.height - u.height < 4,
            "{}",
            a.name
        );
        // Every level holds whole 4x4 blocks of its (padded) mip size, 16 bytes each.
        for (l, lv) in r.levels().enumerate() {
            let (w, hh) = ((a.width >> l).max(1), (a.height >> l).max(1));
            let want = w.div_ceil(4) as usize * hh.div_ceil(4) as usize * 16 * a.layers as usize;
            assert_eq!(lv.data.len(), want, "{} level {l}", a.name);
        }
        assert_eq!(
            a.payload_bytes,
            r.levels().map(|l| l.data.len() as u64).sum::<u64>()
        );
        // Decoded level 0 against the uncompressed conversion's texels: BC7's usual error
        // on this texture (a few steps mean, a bounded worst case); padding replicates.
        let ub = std::fs::read(raw.join(&u.files[0].file)).unwrap();
        let ur = ktx2::Reader::new(&ub[..]).unwrap();
        let src = ur.levels().next().unwrap().data;
        let (uw, uh) = (u.width as usize, u.height as usize);
        let (mut sum, mut n, mut worst) = (0f64, 0usize, 0u8);
        for s in 0..a.layers as usize {
            let (dec, w, hh) = decode_level0(&bytes, 145, s);
            for y in 0..hh {
                for x in 0..w {
                    let (sx, sy) = (x.min(uw - 1), y.min(uh - 1));
                    let o = ((s * uh + sy) * uw + sx) * 4;
                    for k in 0..4 {
                        let d = (dec[y * w + x][k] as i32 - src[o + k] as i32).unsigned_abs() as u8;
                        worst = worst.max(d);
                        if x < uw && y < uh {
                            sum += d as f64;
                            n += 1;
                        }
                    }
                }
            }
        }
        let mean = sum / n as f64;
        assert!(mean < 4.0, "{}: mean error {mean:.2} steps", a.name);
        assert!(worst < 80, "{}: worst error {worst} steps", a.name);
    }
    assert!(compressed >= 18, "{compressed} arrays compressed");
    let c = mb.compression.as_ref().expect("compression recorded");
    assert_eq!(c.compressed_arrays, compressed);
    assert_eq!(mr.compression, None);
    // GPU bytes: BC7 is 1 byte a texel against RGBA8's 4; padding and the uncompressed small
    // classes keep it above a quarter.
    for (m, u) in mb.memory.iter().zip(&mr.memory) {
        let ratio = u.texel_bytes as f64 / m.texel_bytes as f64;
        assert!((2.5..=4.0).contains(&ratio), "{}: {ratio:.2}x", m.runtime);
    }
}

#[test]
fn unsupported_combinations_are_usage_errors_before_any_work() {
    let tmp = Scratch::new("bc-usage");
    for args in [
        &["--compress", "bc6h"][..],
        &["--compress", "bc4"],
        &["--compress", "bc5"],
        &["--compress", "bc7", "--format", "png"],
        &["--compress", "bc9"],
        &["--bc-quality", "fastest"],
    ] {
        let out = tmp.0.join("o");
        let o = convert(&out, args, None);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
        assert!(!out.exists(), "{args:?}: nothing written");
    }
}

/// Converts `obj` with its texels from `source` (`--ptex FILE` or `--faces DIR`) and `extra`,
/// expecting a refusal: checks that nothing was written; the exit code and stderr.
fn refused(
    tmp: &Scratch,
    obj: &Path,
    source: (&str, &Path),
    extra: &[&str],
) -> (Option<i32>, String) {
    let out = tmp.0.join("o");
    let o = crate::exe()
        .command()
        .arg("convert")
        .arg(obj)
        .arg(source.0)
        .arg(source.1)
        .arg("-o")
        .arg(&out)
        .args(["-q", "--force"])
        .args(extra)
        .output()
        .expect("runs");
    assert!(!out.exists(), "{extra:?}: nothing written");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).trim().to_string(),
    )
}

/// A per-face image folder without a faces.json gets the `--compress` check from its first
/// image, before the others are read: with face 1's image corrupt, `--compress bc4` (a grey
/// format, the images are RGB) is the usage error (exit 2), where without `--compress` the
/// load fails on that image (exit 1, naming it).
#[test]
fn a_face_folder_without_faces_json_is_checked_before_its_images_load() {
    let tmp = Scratch::new("bc-faces-order");
    let (obj, ptx) = example();
    let dir = tmp.0.join("faces");
    let o = crate::exe()
        .command()
        .args(["export", "--faces"])
        .arg(&dir)
        .arg(&ptx)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_file(dir.join("faces.json")).expect("faces.json written");
    let mut images: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("folder")
        .map(|e| e.expect("entry").path())
        .collect();
    images.sort();
    assert!(images.len() > 2, "{images:?}");
    std::fs::write(&images[1], b"not a png").expect("overwrite");
    let run = |extra: &[&str]| refused(&tmp, &obj, ("--faces", &dir), extra);
    let name = images[1]
        .file_name()
        .expect("name")
        .to_string_lossy()
        .to_string();
    let (code, err) = run(&[]);
    assert_eq!(code, Some(1), "the image is corrupt: {err}");
    assert!(err.contains(&name), "names the image: {err}");
    let (code, err) = run(&["--compress", "bc4"]);
    assert_eq!(code, Some(2), "--compress bc4: {err}");
    assert!(err.contains("--compress") && !err.contains(&name), "{err}");
}

/// The `--compress` check reads the source's header only: a file whose face data is corrupt
/// after a valid header still gets the usage error (exit 2), not the data error (exit 1)
/// that decoding its faces gives without `--compress`.
#[test]
fn the_compress_check_runs_before_any_face_is_decoded() {
    let tmp = Scratch::new("bc-order");
    let (obj, ptx) = example();
    let mut bytes = std::fs::read(&ptx).unwrap();
    // The middle of the file is face data (header, face infos and level table before it,
    // the meta data after).
    let at = bytes.len() * 45 / 100;
    for b in &mut bytes[at..at + 64] {
        *b ^= 0x5a;
    }
    let bad = tmp.0.join("corrupt.ptx");
    std::fs::write(&bad, &bytes).unwrap();
    let run = |extra: &[&str]| refused(&tmp, &obj, ("--ptex", &bad), extra);
    let (code, err) = run(&[]);
    assert_eq!(code, Some(1), "the face data is corrupt: {err}");
    assert!(err.contains("face "), "a data error naming the face: {err}");
    for c in ["bc6h", "bc4", "bc5"] {
        let (code, err) = run(&["--compress", c]);
        assert_eq!(code, Some(2), "--compress {c}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.contains("--compress") && !err.contains("face "),
            "{err}"
        );
    }
}

#[test]
fn compressed_output_does_not_depend_on_the_thread_count() {
    let tmp = Scratch::new("bc-threads");
    let (a, b) = (tmp.0.join("a"), tmp.0.join("b"));
    let args = [
        "--runtime",
        "discard,traverse",
        "--compress",
        "bc7",
        "--bc-quality",
        "very-fast",
    ];
    ok(&convert(&a, &args, Some("1")));
    ok(&convert(&b, &args, Some("3")));
    let mut names: Vec<_> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert!(names.len() > 5);
    for n in names {
        assert_eq!(
            std::fs::read(a.join(&n)).unwrap(),
            std::fs::read(b.join(&n)).unwrap(),
            "{n:?}"
        );
    }
}

#[test]
fn agreement_passes_lower_the_boundary_mismatch_and_zero_passes_is_plain() {
    let tmp = Scratch::new("bc-agree");
    let (p0, p4) = (tmp.0.join("p0"), tmp.0.join("p4"));
    ok(&convert(
        &p0,
        &[
            "--runtime",
            "discard",
            "--compress",
            "bc7",
            "--bc-agree-passes",
            "0",
        ],
        None,
    ));
    ok(&convert(
        &p4,
        &["--runtime", "discard", "--compress", "bc7"],
        None,
    ));
    let b0 = Manifest::read(&p0)
        .unwrap()
        .compression
        .unwrap()
        .boundary
        .unwrap();
    let b4 = Manifest::read(&p4)
        .unwrap()
        .compression
        .unwrap()
        .boundary
        .unwrap();
    // No passes: what was measured is the plain encoding, and it is a real mismatch.
    assert_eq!(b0.edges, b0.plain_edges);
    assert!(b0.plain_edges.mean > 0.5, "{b0:?}");
    // The same plain encoding before the passes; after them, lower on average.
    assert_eq!(b4.plain_edges, b0.plain_edges);
    assert!(b4.edges.mean < 0.9 * b4.plain_edges.mean, "{b4:?}");
    assert!(b4.vertices.mean <= b4.plain_vertices.mean, "{b4:?}");
    assert!(b4.edges.count > 100 && b4.vertices.count == 8, "{b4:?}");
}
