//! `ptexpack batch` as a user meets it: a directory of good and bad assets (the bad ones fail
//! alone, named on stderr, nothing left behind; the good ones byte-identical to a direct
//! `convert`), the summary and the JSON report, `@list` input, usage errors, and `--jobs`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use testkit::{fixtures, Scratch};

fn run(args: &[&Path]) -> Output {
    crate::exe().run(args)
}

fn p(s: &str) -> &Path {
    Path::new(s)
}

/// cube.ptx + cube.obj, gen.ptx (meta keys); with `bad`: a truncated .ptx and a triangle mesh.
fn assets(bad: bool) -> Scratch {
    let dir = Scratch::new("batch-in");
    let ex = fixtures::workspace_root().join("fixtures/example");
    for f in ["cube.ptx", "cube.obj"] {
        std::fs::copy(ex.join(f), dir.join(f)).expect("copy example");
    }
    let o = run(&[
        p("bench"),
        p("make-input"),
        &dir.join("gen.ptx"),
        p("--faces"),
        p("16"),
        p("--res"),
        p("8"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    if bad {
        let cube = std::fs::read(ex.join("cube.ptx")).expect("read cube");
        std::fs::write(dir.join("bad.ptx"), &cube[..cube.len() / 2]).expect("write bad");
        let tri = fixtures::ptex_dir().join("generated/icosphere_tri_rgb8.ptx");
        std::fs::copy(tri, dir.join("tri.ptx")).expect("copy tri");
    }
    dir
}

/// Every file under `dir`, by relative path.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir").flatten() {
            let path = e.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).expect("under dir").to_path_buf();
                out.insert(rel, std::fs::read(&path).expect("read"));
            }
        }
    }
    out
}

fn direct_convert(mesh: Option<&Path>, ptex: &Path, out: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut args: Vec<&Path> = vec![p("convert")];
    args.extend(mesh);
    args.extend([p("--ptex"), ptex, p("-o"), out]);
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    tree(out)
}

#[test]
fn bad_assets_fail_alone() {
    if fixtures::shared_fixtures("the triangle-mesh asset is a reference-library file").is_none() {
        return;
    }
    let input = assets(true);
    let root = Scratch::new("batch-out");
    let out = root.join("lib");
    let report = root.join("r.json");
    let o = run(&[p("batch"), &input, p("-o"), &out, p("--report"), &report]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{stderr}");

    // The bad ones: one line each naming the file, no output directory.
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    for name in ["bad", "tri"] {
        let file = input.join(format!("{name}.ptx")).display().to_string();
        assert!(
            lines.iter().any(|l| l.contains(&file)),
            "{name} not named: {stderr}"
        );
        assert!(!out.join(name).exists(), "{name} left an output dir");
    }
    assert!(stdout.contains("batch: converted 2, failed 2"), "{stdout}");

    // The good ones: byte-identical to a direct convert of the same pair.
    let direct = Scratch::new("batch-direct");
    let cube = direct_convert(
        Some(&input.join("cube.obj")),
        &input.join("cube.ptx"),
        &direct.join("cube"),
    );
    assert_eq!(tree(&out.join("cube")), cube);
    let gen = direct_convert(None, &input.join("gen.ptx"), &direct.join("gen"));
    assert_eq!(tree(&out.join("gen")), gen);
    let dirs: Vec<_> = std::fs::read_dir(&out)
        .expect("out")
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(dirs.len(), 2, "{dirs:?}");

    // The report: input order (sorted), results, files and bytes that match the disk.
    let r: Value = serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("json");
    assert_eq!(r["converted"], 2);
    assert_eq!(r["failed"], 2);
    let a = r["assets"].as_array().expect("assets");
    let names: Vec<&str> = a
        .iter()
        .map(|x| x["input"].as_str().expect("input"))
        .collect();
    let expect: Vec<String> = ["bad", "cube", "gen", "tri"]
        .iter()
        .map(|n| input.join(format!("{n}.ptx")).display().to_string())
        .collect();
    assert_eq!(names, expect);
    let ok: Vec<bool> = a.iter().map(|x| x["ok"] == true).collect();
    assert_eq!(ok, [false, true, true, false]);
    assert_eq!(
        a[1]["mesh"].as_str(),
        Some(input.join("cube.obj").display().to_string().as_str()),
        "the sibling mesh wins"
    );
    assert!(a[2]["mesh"].is_null());
    let mut total = 0;
    for (x, files) in [(&a[1], &cube), (&a[2], &gen)] {
        let bytes: u64 = files.values().map(|v| v.len() as u64).sum();
        assert_eq!(x["bytes"], bytes);
        assert_eq!(x["files"].as_array().map(Vec::len), Some(files.len()));
        assert!(x["error"].is_null());
        total += bytes;
    }
    assert_eq!(r["bytes"], total);
    assert!(stdout.contains(&format!("{total} bytes")), "{stdout}");
    for x in [&a[0], &a[3]] {
        assert_eq!(x["bytes"], 0);
        let e = x["error"].as_str().expect("error message");
        assert!(e.contains(x["input"].as_str().expect("input")), "{e}");
    }
    assert!(a[3]["error"]
        .as_str()
        .is_some_and(|e| e.contains("triangle")));
}

#[test]
fn all_good_list_and_jobs() {
    let input = assets(false);
    let root = Scratch::new("batch-out");
    // A directory, one after another.
    let o = run(&[p("batch"), &input, p("-o"), &root.join("j1")]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("batch: converted 2, failed 0"));
    // --jobs 2: the same bytes.
    let o = run(&[
        p("batch"),
        &input,
        p("-o"),
        &root.join("j2"),
        p("--jobs"),
        p("2"),
    ]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(tree(&root.join("j1")), tree(&root.join("j2")));
    let t = tree(&root.join("j1"));
    for name in ["cube", "gen"] {
        assert!(t.contains_key(&Path::new(name).join("manifest.json")));
    }

    // @list: paths relative to the list; `MESH PTEX` and `PTEX` lines.
    let list = input.join("assets.txt");
    std::fs::write(&list, "# the library\ncube.obj cube.ptx\n\ngen.ptx\n").expect("list");
    let mut at = std::ffi::OsString::from("@");
    at.push(&list);
    let o = run(&[p("batch"), Path::new(&at), p("-o"), &root.join("l")]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let mut dirs: Vec<_> = std::fs::read_dir(root.join("l"))
        .expect("out")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    dirs.sort();
    assert_eq!(dirs, ["cube", "gen"]);
}

#[test]
fn usage_errors_exit_2() {
    let root = Scratch::new("batch-usage");
    // No inputs at all, and a directory without any .ptx.
    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).expect("empty");
    for args in [
        vec![p("batch"), p("-o"), &root.join("o")],
        vec![p("batch"), &empty, p("-o"), &root.join("o")],
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains("no inputs"));
    }
    // A missing input, --jobs 0, an output root that is a file: nothing runs.
    let input = assets(false);
    let file = root.join("file");
    std::fs::write(&file, "x").expect("file");
    for args in [
        vec![
            p("batch"),
            &root.join("missing.ptx"),
            p("-o"),
            &root.join("o"),
        ],
        vec![
            p("batch"),
            &input,
            p("-o"),
            &root.join("o"),
            p("--jobs"),
            p("0"),
        ],
        vec![p("batch"), &input, p("-o"), &file],
    ] {
        let o = run(&args);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert_eq!(String::from_utf8_lossy(&o.stderr).lines().count(), 1);
    }
    assert!(!root.join("o").exists());
    // Two assets bound for the same directory: named, before anything runs.
    let other = root.join("other");
    std::fs::create_dir_all(&other).expect("other");
    std::fs::copy(input.join("gen.ptx"), other.join("gen.ptx")).expect("copy");
    let o = run(&[p("batch"), &input, &other, p("-o"), &root.join("o")]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains(&other.join("gen.ptx").display().to_string()),
        "{e}"
    );
    assert!(!root.join("o").exists());
}

#[test]
fn shards_together_are_one_batch() {
    // cube + gen, and six more generated assets, so that each of three shards gets some.
    let input = assets(false);
    for (i, faces) in [4, 6, 8, 10, 12, 14].iter().enumerate() {
        let f = faces.to_string();
        let o = run(&[
            p("bench"),
            p("make-input"),
            &input.join(format!("g{i}.ptx")),
            p("--faces"),
            p(&f),
            p("--res"),
            p("8"),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let root = Scratch::new("batch-shards");
    let whole = root.join("whole");
    let o = run(&[p("batch"), &input, p("-o"), &whole, p("--quiet")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = tree(&whole);

    let mut union = BTreeMap::new();
    let mut sizes = Vec::new();
    for i in 0..3 {
        let out = root.join(format!("s{i}"));
        let shard = format!("{i}/3");
        let o = run(&[
            p("batch"),
            &input,
            p("-o"),
            &out,
            p("--quiet"),
            p("--shard"),
            p(&shard),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // An empty shard leaves no OUTROOT (as a batch that converted nothing).
        let t = if out.exists() {
            tree(&out)
        } else {
            BTreeMap::new()
        };
        let assets: std::collections::BTreeSet<_> =
            t.keys().filter_map(|k| k.iter().next()).collect();
        sizes.push(assets.len());
        for (k, v) in t {
            assert!(union.insert(k.clone(), v).is_none(), "{k:?} in two shards");
        }
    }
    assert_eq!(union, want, "the shards differ from one batch");
    println!("assets per shard: {sizes:?}");
    assert_eq!(sizes.iter().sum::<usize>(), 8, "{sizes:?}");
    assert!(sizes.iter().filter(|&&n| n > 0).count() > 1, "{sizes:?}");

    // Out-of-range and malformed shards: usage errors before any work.
    for bad in ["3/3", "0/0", "1", "a/2", "1/x"] {
        let out = root.join("bad");
        let o = run(&[p("batch"), &input, p("-o"), &out, p("--shard"), p(bad)]);
        assert_eq!(o.status.code(), Some(2), "--shard {bad}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("--shard"), "{bad}: {e}");
        assert!(!out.exists(), "--shard {bad} made {}", out.display());
    }
}

/// Modification times of every file under `dir`, by relative path.
fn mtimes(dir: &Path) -> BTreeMap<PathBuf, std::time::SystemTime> {
    tree(dir)
        .into_keys()
        .map(|k| {
            let t = std::fs::metadata(dir.join(&k))
                .and_then(|m| m.modified())
                .expect("mtime");
            (k, t)
        })
        .collect()
}

fn set_mtime(path: &Path, t: std::time::SystemTime) {
    let f = std::fs::File::options()
        .append(true)
        .open(path)
        .expect("open");
    f.set_modified(t).expect("set mtime");
}

/// Issue 9's batch acceptance on a small library of reference-library files (meta-key meshes,
/// subfaces, a sibling .obj) and one malformed asset: the good ones convert and the bad one is
/// named (exit 1); `--jobs 1` and `--jobs 2` write the same bytes; a second run converts
/// nothing; a touched input (mtime, then content under an old mtime) reconverts that asset
/// alone, the others' files untouched.
#[test]
fn a_fixture_library_converts_once_and_then_per_touched_input() {
    let Some(shared) =
        fixtures::shared_fixtures("the library is copies of reference-library .ptx files")
    else {
        return;
    };
    let src = shared.join("ptex");
    let input = Scratch::new("batch-fixlib");
    for f in [
        "generated/cube_rgb8.ptx",
        "generated/grid3_border_black_periodic_rgb8.ptx",
        "generated/house_subfaces_rgb8.ptx",
        "disney/teapot/teapot.ptx",
        "disney/teapot/teapot.obj",
    ] {
        let from = src.join(f);
        let name = from.file_name().expect("name").to_owned();
        std::fs::copy(&from, input.join(name)).expect("copy fixture");
    }
    std::fs::copy(
        src.join("malformed/bad-magic.ptx"),
        input.join("broken.ptx"),
    )
    .expect("copy malformed");
    let good = [
        "cube_rgb8",
        "grid3_border_black_periodic_rgb8",
        "house_subfaces_rgb8",
        "teapot",
    ];
    let broken = input.join("broken.ptx").display().to_string();

    let root = Scratch::new("batch-fixout");
    let (out, out2, report) = (root.join("j1"), root.join("j2"), root.join("r.json"));
    let o = run(&[p("batch"), &input, p("-o"), &out, p("--report"), &report]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(1), "{stdout}{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains(&broken), "{stderr}");
    assert!(
        stdout.contains("batch: converted 4, failed 1, up to date 0"),
        "{stdout}"
    );
    assert!(!out.join("broken").exists());
    for name in good {
        let m = format::manifest::Manifest::read(&out.join(name))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(m.faces > 0, "{name}");
    }
    let r: Value = serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("json");
    let bad: Vec<&Value> = r["assets"]
        .as_array()
        .expect("assets")
        .iter()
        .filter(|a| a["ok"] == false)
        .collect();
    assert_eq!(bad.len(), 1, "{r}");
    assert_eq!(bad[0]["input"].as_str(), Some(broken.as_str()));
    assert!(bad[0]["error"]
        .as_str()
        .is_some_and(|e| e.contains(&broken)));

    // Two at once: the same tree.
    let o = run(&[p("batch"), &input, p("-o"), &out2, p("--jobs"), p("2")]);
    assert_eq!(o.status.code(), Some(1));
    let first = tree(&out);
    assert_eq!(first, tree(&out2), "--jobs 2 wrote other bytes");
    assert_eq!(
        first
            .keys()
            .filter(|k| k.ends_with("manifest.json"))
            .count(),
        4
    );

    // Again: nothing converted, nothing rewritten (a coarse clock would hide a rewrite).
    let before = mtimes(&out);
    std::thread::sleep(std::time::Duration::from_millis(50));
    let again = |want: &str| {
        let o = run(&[p("batch"), &input, p("-o"), &out]);
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        assert_eq!(o.status.code(), Some(1), "{stdout}");
        assert!(stdout.contains(want), "{stdout}");
        stdout
    };
    let stdout = again("batch: converted 0, failed 1, up to date 4");
    for name in good {
        let line = format!("{}: up to date", out.join(name).display());
        assert!(stdout.lines().any(|l| l == line), "{name}: {stdout}");
    }
    assert_eq!(mtimes(&out), before);

    // Touch the teapot's mesh (a sibling .obj): the teapot alone converts again, to the same
    // bytes; the others' files keep their mtimes.
    let touched = std::time::SystemTime::now();
    set_mtime(&input.join("teapot.obj"), touched);
    let stdout = again("batch: converted 1, failed 1, up to date 3");
    assert!(
        stdout.contains(&format!(
            "{} -> {}",
            input.join("teapot.ptx").display(),
            out.join("teapot").display()
        )),
        "{stdout}"
    );
    let after = mtimes(&out);
    for (k, t) in &before {
        if !k.starts_with("teapot") {
            assert_eq!(after[k], *t, "{k:?} rewritten");
        }
    }
    assert!(after[Path::new("teapot/manifest.json")] > before[Path::new("teapot/manifest.json")]);
    assert_eq!(
        tree(&out),
        first,
        "a reconversion of the same input changed bytes"
    );

    // New content under an old mtime (the hash tells): the cube alone, now other bytes.
    let cube = input.join("cube_rgb8.ptx");
    let old = std::fs::metadata(&cube)
        .and_then(|m| m.modified())
        .expect("mtime");
    std::fs::copy(src.join("generated/cube_rgb8_nomip.ptx"), &cube).expect("replace");
    set_mtime(&cube, old);
    let before = mtimes(&out);
    std::thread::sleep(std::time::Duration::from_millis(50));
    let stdout = again("batch: converted 1, failed 1, up to date 3");
    assert!(
        stdout.contains(&format!("{} ->", cube.display())),
        "{stdout}"
    );
    let after = mtimes(&out);
    let now = tree(&out);
    for (k, t) in &before {
        if k.starts_with("cube_rgb8") {
            continue;
        }
        assert_eq!(after[k], *t, "{k:?} rewritten");
        assert_eq!(now[k], first[k], "{k:?} changed");
    }
    assert_ne!(
        now[Path::new("cube_rgb8/manifest.json")],
        first[Path::new("cube_rgb8/manifest.json")]
    );
}

/// `s` quoted for `sh -c`.
fn sh_quote(s: &Path) -> String {
    format!("'{}'", s.display().to_string().replace('\'', r"'\''"))
}

/// `ptexpack ARGS` with a pseudo-terminal as stdin, stdout and stderr (util-linux `script`,
/// in every Debian install): the transcript and the exit code.
fn on_terminal(args: &[&Path]) -> (String, Option<i32>) {
    let mut cmd = sh_quote(crate::exe().path());
    for a in args {
        cmd.push(' ');
        cmd.push_str(&sh_quote(a));
    }
    let o = Command::new("script")
        .args(["-q", "-e", "-c", &cmd, "/dev/null"])
        .stdin(std::process::Stdio::null())
        .output()
        .expect("run util-linux `script` (the pseudo-terminal for this test)");
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        o.status.code(),
    )
}

/// The report without its timings.
fn untimed(report: &Path) -> Value {
    let mut r: Value =
        serde_json::from_slice(&std::fs::read(report).expect("report")).expect("json");
    r["seconds"] = Value::Null;
    for a in r["assets"].as_array_mut().expect("assets") {
        a["seconds"] = Value::Null;
    }
    r
}

/// On a terminal the batch shows its progress (assets done of total, MB/s of input, a
/// labelled ETA); `-q` or a non-terminal stderr shows none; the files and the report are the
/// same in every case.
#[test]
fn progress_on_a_terminal_only_and_the_same_output() {
    let input = assets(false);
    let root = Scratch::new("batch-tty");
    let (tty, pipe, quiet) = (root.join("tty"), root.join("pipe"), root.join("quiet"));
    let (rt, rp) = (root.join("rt.json"), root.join("rp.json"));

    let (shown, code) = on_terminal(&[p("batch"), &input, p("-o"), &tty, p("--report"), &rt]);
    assert_eq!(code, Some(0), "{shown}");
    assert!(shown.contains("batch 0/2 assets"), "{shown}");
    assert!(shown.contains("MB/s input, ETA"), "{shown}");
    assert!(shown.contains("batch: converted 2, failed 0"), "{shown}");

    let o = run(&[p("batch"), &input, p("-o"), &pipe, p("--report"), &rp]);
    assert!(o.status.success());
    assert!(
        o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(!stdout.contains("ETA"), "{stdout}");
    assert_eq!(stdout.lines().count(), 3, "{stdout}");

    let (silent, code) = on_terminal(&[p("batch"), &input, p("-o"), &quiet, p("-q")]);
    assert_eq!(code, Some(0), "{silent}");
    assert!(!silent.contains("ETA"), "{silent}");
    assert!(silent.contains("batch: converted 2, failed 0"), "{silent}");

    let want = tree(&pipe);
    assert_eq!(tree(&tty), want);
    assert_eq!(tree(&quiet), want);
    let (mut a, b) = (untimed(&rt), untimed(&rp));
    // Each report names its own OUTROOT.
    let (ts, ps) = (tty.display().to_string(), pipe.display().to_string());
    for x in a["assets"].as_array_mut().expect("assets") {
        let d = x["out_dir"].as_str().expect("out_dir").replace(&ts, &ps);
        x["out_dir"] = Value::String(d);
    }
    assert_eq!(a, b);
}
