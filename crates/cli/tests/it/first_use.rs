//! First use without surprises (issue 23), through the binary: no output may be an input or
//! another output (exit 2, every input byte-identical, nothing written), a .ptx alone converts
//! from its mesh meta keys, flags that can do nothing are refused, `-q` prints nothing, and
//! the error texts a new user meets say what the file is. Needs nothing outside the repository.

use std::path::{Path, PathBuf};
use std::process::Output;

use testkit::fixtures::example;
use testkit::Scratch;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The example asset copied into `dir` (so a failing test cannot damage the shipped one).
fn cube(dir: &Path) -> (PathBuf, PathBuf) {
    let (obj, ptx) = (dir.join("cube.obj"), dir.join("cube.ptx"));
    std::fs::copy(example("cube.obj"), &obj).unwrap();
    std::fs::copy(example("cube.ptx"), &ptx).unwrap();
    (obj, ptx)
}

/// Runs `args` in `dir` (relative paths as a user types them); it must exit 2 with one line
/// naming every needle.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) {
    let o = crate::exe()
        .command()
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} not in {err:?}");
    }
}

/// Every file under `dir` with its bytes, sorted by path.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                v.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    v.sort();
    v
}

#[test]
fn side_outputs_never_overwrite_an_input_or_the_outdir() {
    let dir = Scratch::new("first-use-paths");
    cube(&dir);
    let ok = crate::exe()
        .command()
        .current_dir(&dir.0)
        .args(["convert", "cube.obj", "--ptex", "cube.ptx", "-o", "o", "-q"])
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", stderr(&ok));
    let before = tree(&dir);
    let base = ["convert", "cube.obj", "--ptex", "cube.ptx", "-o", "o"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        base.iter().chain(extra).copied().collect()
    };
    for (extra, needles) in [
        (
            &["--report", "cube.ptx"][..],
            &["--report", "cube.ptx", "overwrite"][..],
        ),
        (
            &["--report", "./cube.obj"],
            &["--report", "cube.obj", "the input MESH"],
        ),
        (&["--depfile", "cube.obj"], &["--depfile", "cube.obj"]),
        (
            &["--depfile", "o/manifest.json"],
            &["--depfile", "manifest.json"],
        ),
        (&["--report", "o/mesh.glb"], &["--report", "mesh.glb"]),
        (&["--report", "o/x/r.json"], &["--report", "inside"]),
        (
            &["--report", "r.json", "--depfile", "r.json"],
            &["--report", "--depfile"],
        ),
        (
            &["--force", "--report", "o/../cube.ptx"],
            &["--report", "cube.ptx"],
        ),
    ] {
        refused(&dir, &with(extra), needles);
        assert_eq!(tree(&dir), before, "{extra:?} changed a file");
    }
    // An OUTDIR that holds an input is refused too, even with --force.
    refused(
        &dir,
        &[
            "convert",
            "o/../cube.obj",
            "--ptex",
            "cube.ptx",
            "-o",
            ".",
            "--force",
        ],
        &["-o", "holds"],
    );
    assert_eq!(tree(&dir), before);
    // A depfile beside the manifest (ninja's $out.d) is still fine.
    let ok = crate::exe()
        .command()
        .current_dir(&dir.0)
        .args(with(&["--depfile", "o/manifest.json.d", "-q"]))
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", stderr(&ok));
    assert!(dir.join("o/manifest.json.d").is_file());
}

#[test]
fn batch_side_outputs_never_overwrite_an_input() {
    let dir = Scratch::new("first-use-batch");
    let assets = dir.join("assets");
    std::fs::create_dir(&assets).unwrap();
    cube(&assets);
    let before = tree(&dir);
    refused(
        &dir,
        &[
            "batch",
            "assets",
            "-o",
            "out",
            "--report",
            "assets/cube.ptx",
        ],
        &["--report", "cube.ptx", "overwrite"],
    );
    refused(
        &dir,
        &[
            "batch",
            "assets",
            "-o",
            "out",
            "--emit-ninja",
            "assets/cube.obj",
        ],
        &["--emit-ninja", "cube.obj"],
    );
    refused(
        &dir,
        &[
            "batch",
            "assets",
            "-o",
            "out",
            "--report",
            "out/cube/r.json",
        ],
        &["--report", "holds"],
    );
    // A mesh named as an asset is a usage error, not a failed asset.
    refused(
        &dir,
        &["batch", "assets/cube.obj", "-o", "out"],
        &["cube.obj", "not a .ptx file"],
    );
    assert_eq!(tree(&dir), before);
}

#[test]
fn a_ptx_alone_converts_from_its_mesh_meta_keys() {
    let dir = Scratch::new("first-use-ptx-alone");
    // bake writes the mesh meta keys; the example .ptx (made by code) has none.
    let (obj, ptx) = cube(&dir);
    let alone = crate::exe()
        .command()
        .arg("convert")
        .arg(&ptx)
        .arg("-o")
        .arg(dir.join("alone"))
        .output()
        .unwrap();
    let info = crate::exe()
        .command()
        .arg("info")
        .arg(&ptx)
        .output()
        .unwrap();
    let has_meta = String::from_utf8_lossy(&info.stdout).contains("PtexFaceVertCounts");
    if has_meta {
        assert!(alone.status.success(), "{}", stderr(&alone));
    } else {
        // Without the keys: a usage error with a hint, not "unknown mesh format".
        let err = stderr(&alone);
        assert_ne!(alone.status.code(), Some(0), "{err}");
        assert!(!err.contains("unknown mesh format"), "{err}");
        assert!(err.contains("mesh"), "{err}");
    }
    // The .ptx given twice (in the mesh's place and as --ptex) is the same as alone.
    let twice = crate::exe()
        .command()
        .arg("convert")
        .arg(&ptx)
        .arg("--ptex")
        .arg(&ptx)
        .arg("-o")
        .arg(dir.join("twice"))
        .output()
        .unwrap();
    assert_eq!(
        twice.status.code(),
        alone.status.code(),
        "{}",
        stderr(&twice)
    );
    // A .ptx in the mesh's place beside another --ptex is refused, naming both.
    let other = dir.join("other.ptx");
    std::fs::copy(&ptx, &other).unwrap();
    let o = crate::exe()
        .command()
        .arg("convert")
        .arg(&ptx)
        .arg("--ptex")
        .arg(&other)
        .arg("-o")
        .arg(dir.join("x"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("is a Ptex file, not a mesh"),
        "{}",
        stderr(&o)
    );
    // A mesh where the .ptx goes says what the file is.
    let o = crate::exe()
        .command()
        .arg("convert")
        .arg(&obj)
        .arg("--ptex")
        .arg(&obj)
        .arg("-o")
        .arg(dir.join("y"))
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_ne!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("not a Ptex file") && err.contains("OBJ"),
        "{err}"
    );
    assert!(!err.contains("magic number"), "{err}");
}

#[test]
fn a_baked_ptx_converts_alone() {
    let dir = Scratch::new("first-use-baked");
    let ptx = dir.join("plane.ptx");
    let o = crate::exe()
        .command()
        .args([
            "reference",
            "--scene",
            "plane",
            "--spp",
            "1",
            "--size",
            "8x8",
            "-o",
        ])
        .arg(dir.join("plane.exr"))
        .arg("--write-asset")
        .arg(&dir.0)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = crate::exe()
        .command()
        .arg("convert")
        .arg(&ptx)
        .arg("-o")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("out/manifest.json").is_file());
}

#[test]
fn flags_that_do_nothing_are_refused_and_quiet_is_quiet() {
    let dir = Scratch::new("first-use-flags");
    cube(&dir);
    let base = ["convert", "cube.obj", "--ptex", "cube.ptx", "-o", "o"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        base.iter().chain(extra).copied().collect()
    };
    refused(
        &dir,
        &with(&["--bc-quality", "slow"]),
        &["--bc-quality", "--compress"],
    );
    refused(
        &dir,
        &with(&["--bc-agree-passes", "2"]),
        &["--bc-agree-passes"],
    );
    refused(
        &dir,
        &with(&["--atlas-padding", "2"]),
        &["--atlas-padding", "atlas"],
    );
    refused(
        &dir,
        &["convert", "cube.obj", "--ptex", "cube.ptx", "-o", "c.ktx2"],
        &["c.ktx2"],
    );
    assert!(!dir.join("o").exists() && !dir.join("c.ktx2").exists());
    let o = crate::exe()
        .command()
        .current_dir(&dir.0)
        .args(with(&["-q"]))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
}

#[test]
fn error_texts_say_what_the_file_is_and_where() {
    let dir = Scratch::new("first-use-errors");
    let (obj, _) = cube(&dir);
    // A views file that is not JSON says so.
    std::fs::write(dir.join("notes.txt"), "hello\n").unwrap();
    refused(
        &dir,
        &[
            "convert",
            "cube.obj",
            "--ptex",
            "cube.ptx",
            "-o",
            "o",
            "--views",
            "notes.txt",
        ],
        &["notes.txt", "not a JSON views file"],
    );
    // One face reversed: the error names the polygons with their OBJ lines.
    let text = std::fs::read_to_string(&obj).unwrap();
    let flipped = text.replace("f 3/1 7/2 6/3 2/4", "f 3/1 2/4 6/3 7/2");
    assert_ne!(flipped, text);
    std::fs::write(&obj, flipped).unwrap();
    let o = crate::exe()
        .command()
        .current_dir(&dir.0)
        .args(["convert", "cube.obj", "--ptex", "cube.ptx", "-o", "o"])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    // Polygon 5 is the file's sixth `f` line, line 19.
    assert!(err.contains("5 (line 19)"), "{err}");
}

#[test]
fn an_up_to_date_batch_totals_what_a_converting_one_does() {
    let dir = Scratch::new("first-use-totals");
    cube(&dir);
    let total = |o: &Output| -> String {
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        let line = out
            .lines()
            .find(|l| l.starts_with("batch:"))
            .unwrap_or_default();
        // "batch: converted N, failed M, up to date U, B bytes (MB), T s": the bytes.
        line.split(", ")
            .find(|p| p.contains(" bytes"))
            .unwrap_or_default()
            .to_string()
    };
    let run = || {
        let o = crate::exe()
            .command()
            .current_dir(&dir.0)
            .args(["batch", "cube.ptx", "-o", "out"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        o
    };
    let (first, again) = (run(), run());
    assert!(String::from_utf8_lossy(&again.stdout).contains("up to date"));
    assert!(
        !total(&first).is_empty(),
        "{}",
        String::from_utf8_lossy(&first.stdout)
    );
    assert_eq!(total(&first), total(&again));
}

#[test]
fn image_outputs_never_overwrite_an_input() {
    let dir = Scratch::new("first-use-images");
    let o = crate::exe()
        .command()
        .current_dir(&dir.0)
        .args([
            "reference",
            "--scene",
            "plane",
            "--spp",
            "1",
            "--size",
            "8x8",
        ])
        .args(["-o", "r.exr", "--edges-png", "m.png"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let before = tree(&dir);
    // The heatmap aimed at the edge mask it reads.
    refused(
        &dir,
        &[
            "compare",
            "r.exr",
            "r.exr",
            "--edges",
            "m.png",
            "--heatmap",
            "m.png",
        ],
        &["--heatmap", "m.png", "overwrite"],
    );
    // Two outputs of one file.
    refused(
        &dir,
        &[
            "reference",
            "--scene",
            "plane",
            "-o",
            "x.exr",
            "--edges-png",
            "./x.exr",
        ],
        &[],
    );
    assert_eq!(tree(&dir), before);
}

#[test]
fn a_float_flag_on_an_8_bit_source_warns() {
    let dir = Scratch::new("first-use-float");
    cube(&dir);
    let o = crate::exe()
        .command()
        .current_dir(&dir.0)
        .args([
            "convert", "cube.obj", "--ptex", "cube.ptx", "-o", "o", "--float", "f32", "-q",
        ])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning: --float f32 does nothing here"),
        "{err}"
    );
    assert!(o.stdout.is_empty());
}
