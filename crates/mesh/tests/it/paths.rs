//! The output-path rule (`mesh::paths`): an output that is an input, through another spelling,
//! a symlink or a hard link, is refused; one inside a replaced directory only where the rule
//! allows it; a replaced directory may hold no input nor the current directory.

use std::path::Path;

use mesh::paths::{ClashKind, Paths};

fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ptexpack-paths-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch");
    d
}

const OWN: &[&str] = &["manifest.json"];
const EXT: &[&str] = &["ktx2"];

fn kind(p: &Paths) -> Option<ClashKind> {
    p.check().err().map(|e| e.kind)
}

#[test]
fn the_same_file_by_any_name_is_refused() {
    let d = scratch("same");
    let input = d.join("a.ptx");
    std::fs::write(&input, b"x").expect("write");
    std::os::unix::fs::symlink(&input, d.join("link.ptx")).expect("symlink");
    std::fs::hard_link(&input, d.join("hard.ptx")).expect("hard link");
    for out in ["a.ptx", "./a.ptx", "sub/../a.ptx", "link.ptx", "hard.ptx"] {
        std::fs::create_dir_all(d.join("sub")).expect("mkdir");
        let mut p = Paths::new();
        p.input("--ptex", &input).output("--report", &d.join(out));
        assert_eq!(kind(&p), Some(ClashKind::Is), "{out}");
        let e = p.check().unwrap_err().to_string();
        assert!(e.contains("--report") && e.contains("--ptex"), "{e}");
    }
    let mut p = Paths::new();
    p.input("--ptex", &input)
        .output("--report", &d.join("r.json"));
    assert_eq!(kind(&p), None);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn side_files_in_a_replaced_directory() {
    let d = scratch("replaced");
    let out = d.join("out");
    let with = |f: &Path| {
        let mut p = Paths::new();
        p.replaced_dir("-o", &out, OWN, EXT)
            .output_after("--depfile", f);
        kind(&p)
    };
    // Directly in it under another name (ninja's $out.d): fine.
    assert_eq!(with(&out.join("manifest.json.d")), None);
    // One of its own files, or deeper inside: refused.
    assert_eq!(with(&out.join("manifest.json")), Some(ClashKind::Is));
    assert_eq!(with(&out.join("a.ktx2")), Some(ClashKind::Is));
    assert_eq!(with(&out.join("x/y.d")), Some(ClashKind::Inside));
    // A replaced directory that holds an input or the current directory.
    let mut p = Paths::new();
    p.input("MESH", &out.join("m.obj"))
        .replaced_dir("-o", &out, OWN, EXT);
    assert_eq!(kind(&p), Some(ClashKind::Holds));
    let mut p = Paths::new();
    p.kept("the current directory", &out.join("x"))
        .replaced_dir("-o", &out, OWN, EXT);
    assert_eq!(kind(&p), Some(ClashKind::Holds));
    // Written into (not replaced), the current directory is fine.
    let mut p = Paths::new();
    p.kept("the current directory", &d)
        .output("--report", &d.join("r.json"));
    assert_eq!(kind(&p), None);
    let _ = std::fs::remove_dir_all(&d);
}
