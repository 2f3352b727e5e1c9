//! One error convention for every subcommand (issue 9, item 6), through the binary: usage
//! errors (bad values, unknown names, unwritable outputs, wrong extensions) exit 2 before any
//! work and leave nothing behind; input errors exit 1; every error is one line naming what is
//! wrong; lists of differences are capped, with a hint at reversed winding; OBJ errors name
//! the line. Needs nothing outside the repository.

use std::path::PathBuf;
use std::process::{Command, Output};

use testkit::fixtures::example;
use testkit::Scratch;

fn exe() -> Command {
    crate::exe().command()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The command fails with `code`, and its error (one line on stderr, flag errors included)
/// contains every needle.
fn fails(o: &Output, code: i32, needles: &[&str]) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{err}");
    let first = err.lines().next().unwrap_or("").to_string();
    for n in needles {
        assert!(first.contains(n), "{n:?} not in {first:?}");
    }
    first
}

/// Our own errors (not clap's) are exactly one line.
fn one_line(o: &Output) {
    let err = stderr(o);
    assert_eq!(err.trim_end().lines().count(), 1, "{err:?}");
    assert!(err.starts_with("ptexpack: "), "{err:?}");
}

/// The plane preset as an asset (64 quads on an 8 × 8 grid): plane.obj and plane.ptx, and its
/// 8 × 8 reference render plane.exr.
fn plane_asset(dir: &Scratch) -> (PathBuf, PathBuf) {
    let o = exe()
        .args([
            "reference",
            "--scene",
            "plane",
            "--spp",
            "1",
            "--size",
            "8x8",
        ])
        .arg("-o")
        .arg(dir.join("plane.exr"))
        .arg("--write-asset")
        .arg(&dir.0)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    (dir.join("plane.obj"), dir.join("plane.ptx"))
}

/// The OBJ with every `f` line's vertex order reversed, keeping the first vertex.
fn reversed_obj(text: &str) -> String {
    text.lines()
        .map(|l| match l.strip_prefix("f ") {
            Some(rest) => {
                let mut refs: Vec<&str> = rest.split_whitespace().collect();
                refs[1..].reverse();
                format!("f {}\n", refs.join(" "))
            }
            None => format!("{l}\n"),
        })
        .collect()
}

#[test]
fn reversed_winding_lists_twenty_differences_and_a_hint() {
    let dir = Scratch::new("errors-winding");
    let (obj, ptx) = plane_asset(&dir);
    let rev = dir.join("reversed.obj");
    std::fs::write(&rev, reversed_obj(&std::fs::read_to_string(&obj).unwrap())).unwrap();

    // check: a header, 20 differences, "… and N more", the hint; exit 1.
    let o = exe()
        .arg("check")
        .arg(&rev)
        .arg("--ptex")
        .arg(&ptx)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    let total: usize = lines[0]
        .rsplit(": ")
        .next()
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {:?}", lines[0]));
    assert!(total > 20, "{out}");
    assert!(lines[0].contains("reversed.obj") && lines[0].contains("plane.ptx"));
    assert_eq!(lines.len(), 1 + 20 + 2, "{out}");
    assert!(lines[1..21]
        .iter()
        .all(|l| l.trim_start().starts_with("face ")));
    assert_eq!(lines[21].trim(), format!("… and {} more", total - 20));
    assert!(
        lines[22].starts_with("hint:") && lines[22].contains("reversed"),
        "{out}"
    );

    // convert: the same as one capped line with the hint; nothing written.
    let outdir = dir.join("out");
    let o = exe()
        .arg("convert")
        .arg(&rev)
        .arg("--ptex")
        .arg(&ptx)
        .arg("-o")
        .arg(&outdir)
        .arg("-q")
        .output()
        .unwrap();
    let err = fails(
        &o,
        1,
        &["reversed.obj", "plane.ptx", "more", "hint:", "reversed"],
    );
    one_line(&o);
    assert!(err.len() < 4000, "{} characters", err.len());
    assert_eq!(err.matches("; face ").count(), 19, "{err}");
    assert!(!outdir.exists());

    // A mesh that disagrees otherwise (one polygon rotated) gets no hint.
    let text = std::fs::read_to_string(example("cube.obj")).unwrap();
    let rotated = dir.join("rotated.obj");
    std::fs::write(
        &rotated,
        text.replacen("f 1/1 4/2 3/3 2/4", "f 4/1 3/2 2/3 1/4", 1),
    )
    .unwrap();
    let o = exe()
        .arg("check")
        .arg(&rotated)
        .arg("--ptex")
        .arg(example("cube.ptx"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("difference") && !out.contains("hint"), "{out}");
}

#[test]
fn obj_errors_name_the_file_and_the_line() {
    let dir = Scratch::new("errors-obj");
    let ptx = example("cube.ptx");
    let cube = std::fs::read_to_string(example("cube.obj")).unwrap();
    let write = |name: &str, text: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let garbage: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .filter(|&b| b != b'\n')
        .collect();
    let cases: Vec<(PathBuf, Vec<&str>)> = vec![
        // Not a mesh at all: the file has no polygons (not "0 Ptex faces").
        (
            write(
                "notes.obj",
                b"these are not the polygons\nyou are looking for\n",
            ),
            vec!["notes.obj", "no polygons"],
        ),
        (
            write("noise.obj", &garbage),
            vec!["noise.obj", "no polygons"],
        ),
        // Vertex 9 of 8, on line 15 (polygon 1).
        (
            write(
                "range.obj",
                cube.replacen("f 6/1 7/2 8/3 5/4", "f 6/1 7/2 9/3 5/4", 1)
                    .as_bytes(),
            ),
            vec![
                "range.obj",
                "line 15",
                "polygon 1",
                "vertex index 9",
                "out of bounds",
                "8 vertices",
            ],
        ),
        // A relative index reaching before the first vertex.
        (
            write(
                "relative.obj",
                cube.replacen("f 1/1 2/2 6/3 5/4", "f 1/1 2/2 -9/3 5/4", 1)
                    .as_bytes(),
            ),
            vec![
                "relative.obj",
                "line 16",
                "polygon 2",
                "-9",
                "out of bounds",
            ],
        ),
        // Not a number, and a polygon of two vertices.
        (
            write(
                "word.obj",
                cube.replacen("f 7/1 3/2 4/3 8/4", "f 7/1 3/2 x/3 8/4", 1)
                    .as_bytes(),
            ),
            vec!["word.obj", "line 17", "polygon 3", "\"x/3\""],
        ),
        (
            write(
                "two.obj",
                cube.replacen("f 8/1 4/2 1/3 5/4", "f 8/1 4/2", 1)
                    .as_bytes(),
            ),
            vec!["two.obj", "line 18", "polygon 4 has 2 vertices"],
        ),
    ];
    for (obj, needles) in &cases {
        for sub in ["check", "convert"] {
            let outdir = dir.join("out");
            let mut c = exe();
            c.arg(sub).arg(obj).arg("--ptex").arg(&ptx);
            if sub == "convert" {
                c.arg("-o").arg(&outdir).arg("-q");
            }
            let o = c.output().unwrap();
            fails(&o, 1, needles);
            one_line(&o);
            assert!(!outdir.exists(), "{sub} {}", obj.display());
        }
        // info reads the mesh alone: the same error.
        let o = exe().arg("info").arg(obj).output().unwrap();
        fails(&o, 1, needles);
    }
}

#[test]
fn reference_usage_errors_exit_2_before_any_work() {
    let dir = Scratch::new("errors-reference");
    let p = |name: &str| dir.join(name).display().to_string();
    std::fs::write(dir.join("a-file"), b"").unwrap();
    std::fs::create_dir(dir.join("d.exr")).unwrap();
    let exr = p("x.exr");
    let view7 = format!("asset:{}:7", example("cube.ptx").display());
    let in_file = format!("{}/x.exr", p("a-file"));
    let (dir_exr, png, edges_exr) = (p("d.exr"), p("x.png"), p("e.exr"));
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        // Unwritable outputs: a missing directory, a file where the directory should be, a
        // directory where the file should be.
        (
            vec!["--scene", "plane", "-o", "/nonexistent/dir/x.exr"],
            vec!["/nonexistent/dir/x.exr", "does not exist"],
        ),
        (
            vec!["--scene", "plane", "-o", &in_file],
            vec!["a-file/x.exr", "does not exist"],
        ),
        (
            vec!["--scene", "plane", "-o", &dir_exr],
            vec!["d.exr", "is a directory"],
        ),
        // A wrong extension: -o writes EXR, --edges-png PNG.
        (
            vec!["--scene", "plane", "-o", &png],
            vec!["x.png", "-o", ".exr"],
        ),
        (
            vec!["--scene", "plane", "-o", &exr, "--edges-png", &edges_exr],
            vec!["e.exr", "--edges-png", ".png"],
        ),
        // An unknown scene, an asset view that does not exist.
        (
            vec!["--scene", "nosuch", "-o", &exr],
            vec!["nosuch", "presets"],
        ),
        (vec!["--scene", &view7, "-o", &exr], vec!["view 7", "0..=3"]),
        // Sample counts outside 1..=64 (clap's message).
        (
            vec!["--scene", "plane", "--spp", "0", "-o", &exr],
            vec!["--spp", "'0'", "1..=64"],
        ),
        (
            vec!["--scene", "plane", "--spp", "65", "-o", &exr],
            vec!["--spp", "'65'", "1..=64"],
        ),
    ];
    let asset = p("asset");
    for (args, needles) in &cases {
        // --write-asset too: a usage error comes before the asset is written.
        let o = exe()
            .arg("reference")
            .args(args)
            .args(["--write-asset", &asset])
            .output()
            .unwrap();
        fails(&o, 2, needles);
        one_line(&o);
        assert!(
            o.stdout.is_empty(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stdout)
        );
        assert_eq!(
            dir.entries(),
            ["a-file", "d.exr"],
            "{args:?} left output behind"
        );
    }
}

#[test]
fn compare_and_report_outputs_are_checked_first() {
    let dir = Scratch::new("errors-compare");
    plane_asset(&dir);
    let exr = dir.join("plane.exr");
    let before = dir.entries();
    for (heatmap, needles) in [
        (
            PathBuf::from("/nonexistent/dir/h.png"),
            vec!["/nonexistent/dir/h.png", "does not exist"],
        ),
        (dir.join("h.exr"), vec!["h.exr", "--heatmap", ".png"]),
    ] {
        let o = exe()
            .arg("compare")
            .arg(&exr)
            .arg(&exr)
            .arg("--heatmap")
            .arg(&heatmap)
            .output()
            .unwrap();
        fails(&o, 2, &needles);
        one_line(&o);
        assert!(o.stdout.is_empty());
        assert_eq!(dir.entries(), before);
    }
    // convert --report to a directory that does not exist: refused before converting.
    let outdir = dir.join("out");
    let o = exe()
        .arg("convert")
        .arg(example("cube.obj"))
        .arg("--ptex")
        .arg(example("cube.ptx"))
        .arg("-o")
        .arg(&outdir)
        .arg("--report")
        .arg("/nonexistent/dir/r.json")
        .output()
        .unwrap();
    fails(
        &o,
        2,
        &["/nonexistent/dir/r.json", "--report", "does not exist"],
    );
    one_line(&o);
    assert!(!outdir.exists());
}

#[test]
fn conversion_flags_are_refused_at_parsing() {
    let dir = Scratch::new("errors-flags");
    let outdir = dir.join("out");
    let cases: [(&[&str], &[&str]); 6] = [
        (&["--zstd", "0"], &["--zstd", "'0'", "1..=22"]),
        (&["--zstd", "23"], &["--zstd", "'23'", "1..=22"]),
        (
            &["--max-res", "3"],
            &["--max-res", "3 is not a power of two", "2 and 4"],
        ),
        (&["--max-res", "1000"], &["--max-res", "512 and 1024"]),
        (
            &["--max-res", "0"],
            &["--max-res", "0 is not a power of two"],
        ),
        (&["--max-res", "big"], &["--max-res", "not a number"]),
    ];
    for (flags, needles) in cases {
        for sub in ["convert", "batch"] {
            let mut c = exe();
            c.arg(sub);
            if sub == "convert" {
                c.arg(example("cube.obj")).arg("--ptex");
            }
            c.arg(example("cube.ptx"))
                .arg("-o")
                .arg(&outdir)
                .args(flags);
            let o = c.output().unwrap();
            fails(&o, 2, needles);
            one_line(&o);
            assert!(o.stdout.is_empty());
            assert!(
                dir.entries().is_empty(),
                "{sub} {flags:?} left {:?}",
                dir.entries()
            );
        }
    }
    // A power of two is taken as given.
    let o = exe()
        .arg("convert")
        .arg(example("cube.obj"))
        .arg("--ptex")
        .arg(example("cube.ptx"))
        .arg("-o")
        .arg(&outdir)
        .args(["--max-res", "4", "--zstd", "3", "-q"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Every option that is wrong whatever the input is refused (exit 2, one line about the flag)
/// before any input is opened: here the mesh and the .ptx do not exist, so an error about
/// them would mean a file was looked at first. (A 2 GB asset costs nothing to refuse.)
#[test]
fn bad_options_are_refused_before_any_input_is_read() {
    let dir = Scratch::new("errors-before-input");
    let outdir = dir.join("out");
    let missing = dir.join("no/such/asset");
    let (mesh, ptx) = (missing.join("big.obj"), missing.join("big.ptx"));
    let cases: [(&[&str], &[&str]); 7] = [
        (&["--max-res", "0"], &["--max-res", "0"]),
        (&["--mip-levels", "0"], &["--mip-levels", "at least 1"]),
        (&["--texel-density", "0"], &["--texel-density", "positive"]),
        (
            &["--texel-density", "inf"],
            &["--texel-density", "positive"],
        ),
        (
            &["--compress", "bc7", "--format", "png"],
            &["--compress bc7", "--format ktx2"],
        ),
        (
            &["--views", "v.json", "--anisotropy", "0"],
            &["--anisotropy 0", "1..=16"],
        ),
        (
            &["--views", "v.json", "--texels-per-pixel", "100"],
            &["--texels-per-pixel 100"],
        ),
    ];
    for (flags, needles) in cases {
        for sub in ["convert", "batch"] {
            // batch has no view budget.
            if sub == "batch" && flags.contains(&"--views") {
                continue;
            }
            let mut c = exe();
            c.arg(sub);
            if sub == "convert" {
                c.arg(&mesh).arg("--ptex");
            }
            c.arg(&ptx).arg("-o").arg(&outdir).args(flags);
            let o = c.output().unwrap();
            let first = fails(&o, 2, needles);
            one_line(&o);
            assert!(
                !first.contains("big.") && !first.contains("no/such"),
                "{sub} {flags:?}: the error is about a file: {first}"
            );
            assert!(
                dir.entries().is_empty(),
                "{sub} {flags:?} left {:?}",
                dir.entries()
            );
        }
    }
}
