//! ptexpack under real build systems: docs/build-systems.md's Makefile rule and CMake rule with
//! `convert --depfile` (GNU make; CMake with its Ninja and Makefile generators) and
//! `batch --emit-ninja` (ninja). Two assets each: the first build converts both, touching one
//! input rebuilds exactly that asset, and a build with nothing changed does nothing.

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, SystemTime};

use testkit::Scratch;

const EXE: &str = crate::BIN;

/// Whether `tool` runs; without it the test prints one line and passes, except under CI=true,
/// where .ci/run installs it and a missing tool is a failure.
fn have(tool: &str) -> bool {
    let ok = Command::new(tool)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{tool} is missing under CI=true (.ci/run installs it)"
        );
        println!("skipped: {tool} is not installed");
    }
    ok
}

/// cube.ptx + cube.obj (copied from the example) and gen.ptx (mesh in its meta keys).
fn assets(name: &str) -> Scratch {
    let d = Scratch::new(&format!("build-{name}"));
    let ex = testkit::fixtures::workspace_root().join("fixtures/example");
    for f in ["cube.ptx", "cube.obj"] {
        std::fs::copy(ex.join(f), d.join(f)).expect("copy example");
    }
    let o = crate::exe()
        .command()
        .args([
            "bench",
            "make-input",
            "gen.ptx",
            "--faces",
            "16",
            "--res",
            "8",
        ])
        .current_dir(&d)
        .output()
        .expect("run ptexpack");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    d
}

fn ok(o: Output, what: &str) -> String {
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{what}: {}\n{out}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

fn in_dir(dir: &Path, prog: &str, args: &[&str]) -> Output {
    Command::new(prog)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("run {prog}: {e}"))
}

fn mtime(p: &Path) -> SystemTime {
    std::fs::metadata(p)
        .and_then(|m| m.modified())
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Both manifests' mtimes.
fn stamps(dir: &Path) -> [SystemTime; 2] {
    ["cube", "gen"].map(|a| mtime(&dir.join("out").join(a).join("manifest.json")))
}

/// Marks `file` modified now, past the manifests' mtimes (a short pause first, so the
/// clock has moved on even where its steps are coarse).
fn touch(file: &Path) {
    std::thread::sleep(Duration::from_millis(50));
    std::fs::File::options()
        .append(true)
        .open(file)
        .and_then(|f| f.set_modified(SystemTime::now()))
        .expect("touch");
}

/// The first ```LANG block of docs/build-systems.md, so the rules tested are the ones users
/// copy.
fn readme_block(lang: &str) -> String {
    let doc = "docs/build-systems.md";
    let readme = std::fs::read_to_string(testkit::fixtures::workspace_root().join(doc)).expect(doc);
    let open = format!("```{lang}\n");
    let start = readme
        .find(&open)
        .unwrap_or_else(|| panic!("no {open} in {doc}"))
        + open.len();
    let len = readme[start..].find("```").expect("closing fence");
    readme[start..start + len].to_string()
}

#[test]
fn make_rebuilds_exactly_the_touched_asset() {
    if !have("make") {
        return;
    }
    let s = assets("make");
    let d = &s.0;
    std::fs::write(d.join("Makefile"), readme_block("make")).expect("write Makefile");
    let var = format!("PTEXPACK={EXE}");
    ok(in_dir(d, "make", &[&var]), "first make");
    // The depfile names what convert read: the mesh is a prerequisite make did not know.
    let dep = std::fs::read_to_string(d.join("out/cube/manifest.json.d")).expect("depfile");
    assert_eq!(
        dep,
        "out/cube/manifest.json: \\\n  cube.ptx \\\n  cube.obj\n"
    );
    assert!(in_dir(d, "make", &["-q", &var]).status.success());
    // An up-to-date skip writes the depfile too (a build that lost it learns it again).
    std::fs::remove_file(d.join("out/cube/manifest.json.d")).expect("rm depfile");
    let args = [
        "convert",
        "cube.obj",
        "--ptex",
        "cube.ptx",
        "-o",
        "out/cube",
        "--depfile",
        "out/cube/manifest.json.d",
    ];
    let out = ok(in_dir(d, EXE, &args), "convert again");
    assert!(out.contains("up to date"), "{out}");
    let again = std::fs::read_to_string(d.join("out/cube/manifest.json.d")).expect("depfile");
    assert_eq!(again, dep);

    let before = stamps(d);
    touch(&d.join("cube.obj"));
    assert_eq!(in_dir(d, "make", &["-q", &var]).status.code(), Some(1));
    let out = ok(in_dir(d, "make", &[&var]), "make after touch");
    assert!(
        out.contains("--ptex cube.ptx") && !out.contains("gen.ptx"),
        "{out}"
    );
    let after = stamps(d);
    assert!(after[0] > before[0], "cube was not rebuilt");
    assert_eq!(after[1], before[1], "gen was rebuilt");
    assert!(
        in_dir(d, "make", &["-q", &var]).status.success(),
        "make has work left after a build"
    );
    // Without PTEXPACK= the rule runs `ptexpack` from the PATH (not ImageMagick's convert),
    // and a successful step prints only make's own command line.
    let bin = d.join("bin");
    std::fs::create_dir(&bin).expect("mkdir");
    std::os::unix::fs::symlink(EXE, bin.join("ptexpack")).expect("symlink");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    touch(&d.join("gen.ptx"));
    let o = Command::new("make")
        .current_dir(d)
        .env("PATH", path)
        .env_remove("PTEXPACK")
        .output()
        .expect("make");
    let out = ok(o, "make with the default PTEXPACK");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 1, "{out}");
    assert!(
        lines[0].starts_with("ptexpack convert") && lines[0].contains("gen.ptx"),
        "{out}"
    );
}

#[test]
fn ninja_rebuilds_exactly_the_touched_asset() {
    if !have("ninja") {
        return;
    }
    let s = assets("ninja");
    let d = &s.0;
    let out = ok(
        in_dir(
            d,
            EXE,
            &[
                "batch",
                "cube.ptx",
                "gen.ptx",
                "-o",
                "out",
                "--runtime",
                "discard",
                "--quiet",
                "--emit-ninja",
                "build.ninja",
            ],
        ),
        "emit-ninja",
    );
    assert!(out.contains("2 build edges"), "{out}");
    assert!(!d.join("out").exists(), "--emit-ninja converted something");
    let ninja = std::fs::read_to_string(d.join("build.ninja")).expect("build.ninja");
    for want in [
        "depfile = $out.d",
        "deps = gcc",
        "restat = 1",
        "build out/cube/manifest.json: ptexpack cube.ptx | cube.obj",
        "build out/gen/manifest.json: ptexpack gen.ptx\n",
        "--runtime discard",
    ] {
        assert!(ninja.contains(want), "no {want:?} in\n{ninja}");
    }
    // The binary that wrote the file, by absolute path: the build needs no PATH set-up.
    let exe = std::fs::canonicalize(EXE).expect("exe");
    assert!(ninja.contains(&*exe.to_string_lossy()), "{ninja}");

    ok(in_dir(d, "ninja", &[]), "first ninja");
    let m = std::fs::read_to_string(d.join("out/cube/manifest.json")).expect("manifest");
    assert!(m.contains("\"discard\"") && !m.contains("\"traverse\""));
    let dry = ok(in_dir(d, "ninja", &["-n"]), "ninja -n");
    assert!(dry.contains("no work to do"), "{dry}");

    let before = stamps(d);
    touch(&d.join("gen.ptx"));
    let out = ok(in_dir(d, "ninja", &[]), "ninja after touch");
    assert!(out.contains("[1/1] ptexpack out/gen"), "{out}");
    let after = stamps(d);
    assert_eq!(after[0], before[0], "cube was rebuilt");
    assert!(after[1] > before[1], "gen was not rebuilt");
    // The mesh came from convert's depfile (the deps log), not from the build line alone.
    let deps = ok(in_dir(d, "ninja", &["-t", "deps"]), "ninja -t deps");
    assert!(deps.contains("cube.obj"), "{deps}");
    let dry = ok(in_dir(d, "ninja", &["-n"]), "ninja -n");
    assert!(dry.contains("no work to do"), "{dry}");
}

#[test]
fn cmake_rebuilds_exactly_the_touched_asset() {
    if !have("cmake") || !have("make") {
        return;
    }
    let s = assets("cmake");
    let src = s.0.join("src");
    std::fs::create_dir_all(&src).expect("src");
    for f in ["cube.ptx", "cube.obj", "gen.ptx"] {
        std::fs::rename(s.0.join(f), src.join(f)).expect("move asset");
    }
    std::fs::write(src.join("CMakeLists.txt"), readme_block("cmake")).expect("CMakeLists");
    let mut generators = vec!["Unix Makefiles"];
    if Command::new("ninja").arg("--version").output().is_ok() {
        generators.push("Ninja");
    }
    for g in generators {
        let b = s.0.join(format!("build-{}", g.replace(' ', "-")));
        let exe = format!("-DPTEXPACK={EXE}");
        let src_s = src.to_string_lossy().into_owned();
        let b_s = b.to_string_lossy().into_owned();
        let cfg = [
            "-S",
            src_s.as_str(),
            "-B",
            b_s.as_str(),
            "-G",
            g,
            exe.as_str(),
        ];
        ok(in_dir(&s.0, "cmake", &cfg), g);
        let build = || ok(in_dir(&s.0, "cmake", &["--build", b_s.as_str()]), g);
        build();
        let before = stamps(&b);
        // The mesh is known to CMake only through the depfile.
        touch(&src.join("cube.obj"));
        let out = build();
        // The line the second build must not print.
        assert!(out.contains("Generating"), "{g}: {out}");
        let after = stamps(&b);
        assert!(after[0] > before[0], "{g}: cube was not rebuilt");
        assert_eq!(after[1], before[1], "{g}: gen was rebuilt");
        let out = build();
        assert!(
            !out.contains("Generating"),
            "{g}: a second build ran:\n{out}"
        );
        assert_eq!(stamps(&b), after, "{g}: a second build touched a manifest");
    }
}
