//! The command line as a user meets it: `info` (text and the reference dump schema), `check`
//! on every shipped mesh/texture pair, and the error lines and exit codes of bad invocations.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use testkit::fixtures;
use testkit::Scratch;

fn exe() -> Command {
    crate::exe().command()
}

fn run(args: &[&str]) -> Output {
    exe().args(args).output().expect("run ptexpack")
}

fn stderr_line(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Numbers compare as f32 (the dumps print 9 significant digits, which round-trips f32);
/// objects compare on the keys both sides have, except that every key of the reference
/// must be present in ours (`file`, `library`, `note` describe the producer and are skipped).
fn json_diff(path: &str, ours: &Value, reference: &Value, out: &mut Vec<String>) {
    if out.len() > 20 {
        return;
    }
    match (ours, reference) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, vb) in b {
                if matches!(
                    k.as_str(),
                    "file" | "library" | "note" | "premultiplied_note"
                ) {
                    continue;
                }
                match a.get(k) {
                    Some(va) => json_diff(&format!("{path}.{k}"), va, vb, out),
                    None => out.push(format!("{path}.{k}: missing")),
                }
            }
        }
        (Value::Array(a), Value::Array(b)) => {
            if a.len() != b.len() {
                out.push(format!("{path}: length {} vs {}", a.len(), b.len()));
                return;
            }
            for (i, (va, vb)) in a.iter().zip(b).enumerate() {
                json_diff(&format!("{path}[{i}]"), va, vb, out);
            }
        }
        (Value::Number(a), Value::Number(b)) => {
            let same = match (a.as_i64(), b.as_i64()) {
                (Some(x), Some(y)) => x == y,
                _ => {
                    let (x, y) = (
                        a.as_f64().unwrap_or(f64::NAN),
                        b.as_f64().unwrap_or(f64::NAN),
                    );
                    // Doubles (meta data) compare as doubles, everything else as f32.
                    x == y || (x as f32) == (y as f32)
                }
            };
            if !same {
                out.push(format!("{path}: {a} vs {b}"));
            }
        }
        (a, b) => {
            if a != b {
                out.push(format!("{path}: {a} vs {b}"));
            }
        }
    }
}

#[test]
fn info_json_matches_every_reference_dump() {
    if fixtures::shared_fixtures("compares with the reference library's dumps").is_none() {
        return;
    }
    let dumps = fixtures::ptex_files(&[".dump.json"]);
    assert!(
        dumps.len() >= 20,
        "expected the shared fixtures beside the checkout"
    );
    let mut failures = Vec::new();
    for dump in &dumps {
        let ptx = PathBuf::from(dump.to_string_lossy().replace(".dump.json", ".ptx"));
        let o = exe()
            .arg("info")
            .arg(&ptx)
            .args(["--json", "--texels"])
            .output()
            .unwrap();
        if !o.status.success() {
            failures.push(format!(
                "{}: exit {:?}: {}",
                ptx.display(),
                o.status.code(),
                stderr_line(&o)
            ));
            continue;
        }
        let ours: Value = serde_json::from_slice(&o.stdout).expect("info --json prints JSON");
        let reference: Value = serde_json::from_slice(&std::fs::read(dump).unwrap()).unwrap();
        let mut diffs = Vec::new();
        json_diff("", &ours, &reference, &mut diffs);
        if !diffs.is_empty() {
            failures.push(format!("{}:\n    {}", ptx.display(), diffs.join("\n    ")));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} dumps differ:\n{}",
        failures.len(),
        dumps.len(),
        failures.join("\n")
    );
}

#[test]
fn info_json_omits_texels_unless_asked() {
    if fixtures::shared_fixtures("reads a reference-library cube").is_none() {
        return;
    }
    let o = run(&[
        "info",
        fixtures::ptex_dir()
            .join("generated/cube_rgb8.ptx")
            .to_str()
            .unwrap(),
        "--json",
    ]);
    assert!(o.status.success());
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let faces = v["faces"].as_array().unwrap();
    assert_eq!(faces.len(), 6);
    assert!(faces
        .iter()
        .all(|f| f.get("texels").is_none() && f["crc32"].is_u64()));
}

#[test]
fn info_text_summary_of_the_example_asset() {
    let ex = testkit::fixtures::workspace_root().join("fixtures/example/cube.ptx");
    let o = run(&["info", ex.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr_line(&o));
    let s = String::from_utf8(o.stdout).unwrap();
    for needle in [
        "quad mesh",
        "6 faces",
        "uint8 x 3 channels",
        "resolutions:",
        "64 x 32",
        "PtexFaceVertCounts",
    ] {
        assert!(s.contains(needle), "summary lacks {needle:?}:\n{s}");
    }
}

#[test]
fn info_on_a_mesh_prints_its_statistics() {
    if fixtures::shared_fixtures("reads the reference house mesh").is_none() {
        return;
    }
    let m = fixtures::ptex_dir().join("generated/house.obj");
    let o = run(&["info", m.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr_line(&o));
    let s = String::from_utf8(o.stdout).unwrap();
    // 5 quads + 2 pentagons → 15 Ptex faces (fixtures README).
    assert!(s.contains("15"), "{s}");
}

/// The mesh shipped for each .ptx: `MESH.obj` in generated/ (by name prefix), and beside the
/// real files their `.obj` and `.from_metadata.obj`.
fn mesh_pairs() -> Vec<(PathBuf, PathBuf)> {
    let mut pairs = Vec::new();
    let gen = fixtures::ptex_dir().join("generated");
    for ptx in fixtures::ptex_files(&[".ptx"]) {
        let s = ptx.to_string_lossy().into_owned();
        if s.contains("/malformed/") || s.contains("force_tris") {
            continue;
        }
        let stem = s.trim_end_matches(".ptx").to_string();
        if s.contains("/generated/") {
            let name = ptx.file_name().unwrap().to_string_lossy().into_owned();
            let mesh = name.split('_').next().unwrap().to_string();
            let obj = gen.join(format!("{mesh}.obj"));
            if obj.exists() {
                pairs.push((obj, ptx.clone()));
            }
        } else {
            for obj in [format!("{stem}.obj"), format!("{stem}.from_metadata.obj")] {
                let obj = PathBuf::from(obj);
                if obj.exists() {
                    pairs.push((obj, ptx.clone()));
                }
            }
        }
    }
    pairs
}

#[test]
fn check_agrees_for_every_shipped_mesh_and_texture() {
    if fixtures::shared_fixtures("checks every reference mesh/texture pair").is_none() {
        return;
    }
    let pairs = mesh_pairs();
    assert!(pairs.len() >= 20, "found only {} pairs", pairs.len());
    let mut failures = Vec::new();
    for (obj, ptx) in &pairs {
        let o = exe()
            .arg("check")
            .arg(obj)
            .arg("--ptex")
            .arg(ptx)
            .output()
            .unwrap();
        if o.status.code() != Some(0) {
            failures.push(format!(
                "{} vs {}: exit {:?}\n{}{}",
                obj.display(),
                ptx.display(),
                o.status.code(),
                String::from_utf8_lossy(&o.stdout),
                stderr_line(&o)
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn check_reports_differences_with_exit_1() {
    if fixtures::shared_fixtures("mismatches reference meshes and textures").is_none() {
        return;
    }
    // The cube mesh against the grid texture: a face-count mismatch.
    let gen = fixtures::ptex_dir().join("generated");
    let o = exe()
        .arg("check")
        .arg(gen.join("cube.obj"))
        .arg("--ptex")
        .arg(gen.join("grid5_const_tiled_rgb8.ptx"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("face count"), "{s}");
    // Same face count, different adjacency: the example cube's rotated face frames against
    // the reference cube's texture.
    let ex = testkit::fixtures::workspace_root().join("fixtures/example/cube.obj");
    let o = exe()
        .arg("check")
        .arg(&ex)
        .arg("--ptex")
        .arg(gen.join("cube_rgb8.ptx"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("face ") && s.contains("adj"), "{s}");
}

#[test]
fn bad_invocations_get_one_line_and_the_right_exit_code() {
    // Asked before the scratch dir exists: under CI a missing fixture set panics here, and
    // there is nothing to leave behind yet.
    let malformed = match fixtures::shared_fixtures("the malformed files are reference fixtures") {
        Some(_) => fixtures::ptex_files(&[".ptx"]),
        None => Vec::new(),
    };
    let tmp = Scratch::new("cli-info");
    let not_ptex = tmp.join("notes.ptx");
    std::fs::write(&not_ptex, b"these are not the texels you are looking for\n").unwrap();
    let cases: [(&Path, i32, &str); 3] = [
        (&tmp.join("missing.ptx"), 2, "missing.ptx"),
        (&tmp, 2, "is a directory"),
        (&not_ptex, 1, "notes.ptx"),
    ];
    for (path, code, needle) in cases {
        let o = exe().arg("info").arg(path).output().unwrap();
        let err = stderr_line(&o);
        assert_eq!(o.status.code(), Some(code), "{}: {err}", path.display());
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err:?}");
        assert!(err.contains(needle), "{err}");
        assert!(o.stdout.is_empty());
    }
    // Every malformed fixture: exit 1, one line naming the file.
    for p in malformed
        .into_iter()
        .filter(|p| p.to_string_lossy().contains("/malformed/"))
    {
        if p.file_name().unwrap() == "triangle.ptx" {
            continue; // a valid file kept beside the malformed ones
        }
        let o = exe().arg("info").arg(&p).arg("--json").output().unwrap();
        let err = stderr_line(&o);
        assert_eq!(o.status.code(), Some(1), "{}: {err}", p.display());
        assert_eq!(err.trim_end().lines().count(), 1, "{err:?}");
        assert!(
            err.contains(p.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
    }
    // A flag error is a usage error.
    assert_eq!(run(&["info"]).status.code(), Some(2));
    assert_eq!(
        run(&[
            "bench",
            "make-input",
            tmp.join("x.ptx").to_str().unwrap(),
            "--res",
            "100"
        ])
        .status
        .code(),
        Some(2)
    );
}

#[test]
fn bench_input_reads_back() {
    let dir = Scratch::new("cli-bench");
    let tmp = dir.join("bench.ptx");
    let o = run(&[
        "bench",
        "make-input",
        tmp.to_str().unwrap(),
        "--faces",
        "37",
        "--res",
        "16",
    ]);
    assert!(o.status.success(), "{}", stderr_line(&o));
    let o = run(&["bench", "read", tmp.to_str().unwrap(), "--runs", "3"]);
    assert!(o.status.success(), "{}", stderr_line(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    // 37 faces × 16² texels × 3 bytes.
    assert!(
        s.contains("37 faces") && s.contains("MB/s") && s.contains("3 runs"),
        "{s}"
    );
    let o = run(&[
        "check",
        "--ptex",
        tmp.to_str().unwrap(),
        tmp.to_str().unwrap(),
    ]);
    assert_ne!(o.status.code(), Some(0), "a .ptx is not a mesh");
}

#[test]
fn reference_and_compare_from_the_command_line() {
    let tmp = Scratch::new("cli-ref");
    let a = tmp.join("a.exr");
    let b = tmp.join("b.exr");
    for (out, seed) in [(&a, "1"), (&b, "2")] {
        let o = exe()
            .args([
                "reference",
                "--scene",
                "plane",
                "--spp",
                "4",
                "--size",
                "48x32",
                "--seed",
                seed,
                "-o",
            ])
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr_line(&o));
    }
    // An image against itself: no error at all.
    let o = exe()
        .arg("compare")
        .arg(&a)
        .arg(&a)
        .arg("--json")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr_line(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["max"].as_f64(), Some(0.0), "{v}");
    assert_eq!(v["flip_mean"].as_f64(), Some(0.0), "{v}");
    let covered = v["pixels"].as_u64().unwrap();
    assert!(covered > 0 && covered <= 48 * 32, "{v}");
    // Two jitter seeds: a small, non-zero sampling difference.
    let o = exe()
        .arg("compare")
        .arg(&a)
        .arg(&b)
        .arg("--json")
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let mean = v["mean"].as_f64().unwrap();
    assert!(mean > 0.0 && mean < 0.05, "{v}");
    let flip = v["flip_mean"].as_f64().unwrap();
    assert!(flip > 0.0 && flip < 0.2, "{v}");
    // A scene file that is not JSON: exit 1, one line naming it.
    let bad = tmp.join("bad.json");
    std::fs::write(&bad, "{ camera: ").unwrap();
    let o = exe()
        .args(["reference", "--scene"])
        .arg(&bad)
        .arg("-o")
        .arg(tmp.join("c.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = stderr_line(&o);
    assert!(
        err.contains("bad.json") && err.trim_end().lines().count() == 1,
        "{err}"
    );
    assert!(!tmp.join("c.exr").exists());
}

#[test]
fn filter_fills_in_reference_results() {
    if fixtures::shared_fixtures("compares with the reference library's filter results").is_none() {
        return;
    }
    let gen = fixtures::ptex_dir().join("generated");
    for (ptx, samples, premult) in [
        ("cube_rgb8.ptx", "cube_rgb8.filter.json", false),
        (
            "cube_rgba_f32.ptx",
            "cube_rgba_f32.filter_premult.json",
            true,
        ),
    ] {
        let mut cmd = exe();
        cmd.arg("filter")
            .arg(gen.join(ptx))
            .arg("--samples")
            .arg(gen.join(samples));
        if premult {
            cmd.arg("--premultiply");
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", stderr_line(&o));
        let ours: Value = serde_json::from_slice(&o.stdout).unwrap();
        let reference: Value =
            serde_json::from_slice(&std::fs::read(gen.join(samples)).unwrap()).unwrap();
        let (a, b) = (
            ours["samples"].as_array().unwrap(),
            reference["samples"].as_array().unwrap(),
        );
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            let (rx, ry) = (
                x["result"].as_array().unwrap(),
                y["result"].as_array().unwrap(),
            );
            assert_eq!(rx.len(), ry.len(), "{samples} sample {i}");
            for (p, q) in rx.iter().zip(ry) {
                let (p, q) = (
                    p.as_f64().unwrap_or(f64::NAN),
                    q.as_f64().unwrap_or(f64::NAN),
                );
                assert!(
                    (p.is_nan() && q.is_nan()) || (p - q).abs() <= 1e-5 * q.abs().max(1.0),
                    "{samples} sample {i}: {p} vs {q}"
                );
            }
        }
    }
    // A query file that is not JSON is named in the one-line error.
    let o = exe()
        .arg("filter")
        .arg(gen.join("cube_rgb8.ptx"))
        .arg("--samples")
        .arg(gen.join("cube.obj"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr_line(&o).contains("cube.obj"), "{}", stderr_line(&o));
}
