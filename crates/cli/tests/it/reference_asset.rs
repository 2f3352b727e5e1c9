//! `ptexpack reference` through the binary: the asset it writes passes `check`, and its
//! `asset:PTX:VIEW` scenes render (the library side is crates/reference/tests/it/asset.rs).

use testkit::Scratch;

use crate::exe;

/// The CLI: `--write-asset DIR` writes the scene as an asset that `check` accepts and that
/// `--scene asset:PTX:VIEW` renders.
#[test]
fn cli_writes_and_renders_an_asset() {
    let dir = Scratch::new("reference-cli");
    let run = |args: &[&str]| {
        let out = exe().run(args);
        let text = String::from_utf8_lossy(&out.stdout).into_owned()
            + &String::from_utf8_lossy(&out.stderr);
        (out.status.code(), text)
    };
    let p = |f: &str| dir.join(f).display().to_string();
    let (code, text) = run(&[
        "reference",
        "--scene",
        "cube",
        "--size",
        "16x16",
        "--spp",
        "1",
        "-o",
        &p("cube.exr"),
        "--write-asset",
        &dir.display().to_string(),
    ]);
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("cube.obj") && text.contains("cube.ptx"),
        "{text}"
    );
    let (code, text) = run(&["check", &p("cube.obj"), "--ptex", &p("cube.ptx")]);
    assert_eq!(code, Some(0), "{text}");
    let spec = format!("asset:{}:3", p("cube.ptx"));
    let (code, text) = run(&[
        "reference",
        "--scene",
        &spec,
        "--size",
        "16x16",
        "--spp",
        "1",
        "-o",
        &p("view3.exr"),
    ]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("cube_view3"), "{text}");
}
