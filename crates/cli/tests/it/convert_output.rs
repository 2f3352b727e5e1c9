//! The written output as a whole, through the `ptexpack convert` binary: KTX2 headers and the
//! manifest agree with each other and with the file payloads; `--max-res` caps every face and
//! the byte figures are the real ones; the same input gives the same bytes at any thread
//! count; bad input fails with one clear line, the right exit code, and no OUTDIR left.

use std::path::Path;
use std::process::Command;

use format::manifest::{FaceRecord, Manifest};
use testkit::cli::succeeded as ok;
use testkit::fixtures::example;
use testkit::Scratch;

use crate::common::*;

fn bin() -> Command {
    crate::exe().command()
}

fn convert(args: &[&str], threads: Option<&str>) -> std::process::Output {
    let mut c = bin();
    c.arg("convert").args(args).arg("-q");
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t);
    }
    c.output().unwrap()
}

fn manifest(dir: &Path) -> Manifest {
    Manifest::read(dir).unwrap_or_else(|e| panic!("{e}"))
}

/// Every array file parses with the ktx2 crate as the manifest declares it, and its level data
/// adds up to the manifest's payload figure; tables are record_size × records bytes.
fn check_files(dir: &Path, m: &Manifest) -> u64 {
    let mut total = 0;
    for a in &m.arrays {
        let f = &a.files[0].file;
        let bytes = std::fs::read(dir.join(f)).unwrap();
        let r = ktx2::Reader::new(&bytes[..]).expect("ktx2 parses");
        let h = r.header();
        assert_eq!(h.pixel_width, a.width, "{f}");
        assert_eq!(h.pixel_height, a.height, "{f}");
        assert_eq!(h.layer_count.max(1), a.layers, "{f}");
        assert_eq!(h.level_count, a.levels, "{f}");
        let fmt = match a.format.name() {
            "rgba8unorm" => 37,
            "rgba16float" => 97,
            "rgba32float" => 109,
            "r8unorm" => 9,
            x => panic!("format {x}"),
        };
        assert_eq!(h.format, ktx2::Format::new(fmt), "{f}");
        let payload: u64 = r.levels().map(|l| l.uncompressed_byte_length).sum();
        assert_eq!(payload, a.payload_bytes, "{f}");
        assert_eq!(Some(bytes.len() as u64), a.files[0].file_bytes, "{f}");
        total += payload;
    }
    for t in &m.tables {
        let len = std::fs::metadata(dir.join(&t.file)).unwrap().len();
        assert_eq!(len, t.record_size as u64 * t.records as u64, "{}", t.file);
    }
    // Per runtime: texel bytes = the payloads of the arrays it lists.
    for r in &m.memory {
        let rt = m.runtime(r.runtime).unwrap();
        let sum: u64 = rt
            .arrays
            .iter()
            .map(|n| m.array(n).unwrap().payload_bytes)
            .sum();
        assert_eq!(sum, r.texel_bytes, "{}", r.runtime);
    }
    total
}

#[test]
fn example_asset_manifest_and_files_agree() {
    let out = Scratch::new("convert_output_example");
    let o = convert(
        &[
            example("cube.obj").to_str().unwrap(),
            "--ptex",
            example("cube.ptx").to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        None,
    );
    ok(&o);
    let m = manifest(&out);
    assert_eq!(m.version, 1);
    assert_eq!(m.faces, 6);
    let total = check_files(&out, &m);
    eprintln!("example: {} arrays, {total} texel bytes", m.arrays.len());
    // Default runtimes only.
    let rts: Vec<&str> = m.runtimes.iter().map(|r| r.runtime.name()).collect();
    assert_eq!(rts, ["banded"]);
    // The mesh may come from the .ptx meta keys alone: same output but the manifest's inputs.
    let out2 = Scratch::new("convert_output_example_meta");
    ok(&convert(
        &[
            "--ptex",
            example("cube.ptx").to_str().unwrap(),
            "-o",
            out2.to_str().unwrap(),
        ],
        None,
    ));
    for f in ["cell_c5_64x32.ktx2", "band.ktx2", "bands.bin", "mesh.glb"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(out2.join(f)).unwrap(),
            "{f}"
        );
    }
}

fn dir_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().to_string(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn same_bytes_at_any_thread_count() {
    let mut cases = vec![(example("cube.obj"), example("cube.ptx"))];
    if shared_fixtures("the reference f16 cube and subface house cases").is_some() {
        cases.push((generated("cube.obj"), generated("cube_rgba_f16.ptx")));
        cases.push((generated("house.obj"), generated("house_subfaces_rgb8.ptx")));
    }
    for (i, (mesh, ptx)) in cases.iter().enumerate() {
        let runs: Vec<Vec<(String, Vec<u8>)>> = ["1", "2"]
            .iter()
            .map(|t| {
                let out = Scratch::new(&format!("convert_output_threads_{i}_{t}"));
                ok(&convert(
                    &[
                        mesh.to_str().unwrap(),
                        "--ptex",
                        ptx.to_str().unwrap(),
                        "-o",
                        out.to_str().unwrap(),
                        "--runtime",
                        "discard,discard-plain,traverse,traverse-corners,bordered,naive",
                    ],
                    Some(t),
                ));
                dir_bytes(&out)
            })
            .collect();
        assert!(runs[0].len() > 5);
        assert_eq!(
            runs[0],
            runs[1],
            "{}: 1 and 2 threads differ",
            ptx.display()
        );
        eprintln!(
            "{}: {} files identical at 1 and 2 threads",
            ptx.display(),
            runs[0].len()
        );
    }
}

#[test]
fn max_res_caps_every_face_and_reports_real_bytes() {
    if shared_fixtures("converts the reference grid").is_none() {
        return;
    }
    let out = Scratch::new("convert_output_maxres");
    ok(&convert(
        &[
            generated("grid5.obj").to_str().unwrap(),
            "--ptex",
            generated("grid5_const_tiled_rgb8.ptx").to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--max-res",
            "16",
            "--runtime",
            "discard,traverse,bordered,naive",
        ],
        None,
    ));
    let m = manifest(&out);
    for c in &m.classes {
        assert!(c.ulog2 <= 4 && c.vlog2 <= 4, "{c:?}");
    }
    let faces: Vec<FaceRecord> = m.read_table(&out).unwrap();
    assert_eq!(faces.len(), m.faces as usize);
    for rec in &faces {
        assert!(rec.ulog2 <= 4 && rec.vlog2 <= 4, "{rec:?}");
    }
    let total = check_files(&out, &m);
    let s = m.savings.iter().find(|s| s.what == "--max-res 16").unwrap();
    assert!(s.bytes_after < s.bytes_before);
    eprintln!("--max-res 16: {total} texel bytes in all arrays; saving {s:?}");
}

fn fails(args: &[&str], code: i32, needles: &[&str], out: &Path) {
    let o = convert(args, None);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    for n in needles {
        assert!(err.contains(n), "{err:?} lacks {n:?}");
    }
    assert!(
        !out.exists() || std::fs::read_dir(out).unwrap().next().is_none(),
        "{} left behind",
        out.display()
    );
}

#[test]
fn bad_input_fails_cleanly() {
    let base = Scratch::new("convert_output_bad");
    let out = base.join("out");
    let outs = out.to_str().unwrap();
    let ptx = example("cube.ptx");
    let ptxs = ptx.to_str().unwrap();
    // Adjacency disagreement: one polygon's vertex order rotated.
    let obj = std::fs::read_to_string(example("cube.obj")).unwrap();
    let bad = obj.replacen("f 1/1 4/2 3/3 2/4", "f 4/1 3/2 2/3 1/4", 1);
    assert_ne!(bad, obj);
    let bad_obj = base.join("rotated.obj");
    std::fs::write(&bad_obj, bad).unwrap();
    fails(
        &[bad_obj.to_str().unwrap(), "--ptex", ptxs, "-o", outs],
        1,
        &["rotated.obj", "cube.ptx", "face 0 edge"],
        &out,
    );
    // Face count mismatch.
    if shared_fixtures("the mismatched reference mesh/texture case").is_some() {
        fails(
            &[
                generated("grid5.obj").to_str().unwrap(),
                "--ptex",
                ptxs,
                "-o",
                outs,
            ],
            1,
            &["grid5.obj", "face count"],
            &out,
        );
    }
    // Unwritable OUTDIR: its parent is a regular file.
    let file = base.join("plain-file");
    std::fs::write(&file, b"x").unwrap();
    let under = file.join("out");
    fails(
        &["--ptex", ptxs, "-o", under.to_str().unwrap()],
        2,
        &["plain-file"],
        &under,
    );
    // A failure while writing (zstd level out of range) leaves no OUTDIR behind.
    fails(
        &["--ptex", ptxs, "-o", outs, "--zstd", "99"],
        2,
        &["zstd"],
        &out,
    );
    assert!(!out.exists());
    // Usage: missing file, bad flag values.
    fails(
        &["--ptex", "/nonexistent.ptx", "-o", outs],
        2,
        &["/nonexistent.ptx"],
        &out,
    );
    fails(
        &["--ptex", ptxs, "-o", outs, "--max-res", "0"],
        2,
        &["--max-res"],
        &out,
    );
}
