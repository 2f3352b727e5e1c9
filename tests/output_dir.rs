//! Output directory transaction (src/output/dir.rs): nothing visible before the commit,
//! everything after it, and nothing left behind by an abort.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use ptexpack::output::dir::STAGING_PREFIX;
use ptexpack::output::{OutputDir, OutputErrorKind};

/// A fresh scratch directory for one test, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new() -> Self {
        static N: AtomicU32 = AtomicU32::new(0);
        let p = std::env::temp_dir().join(format!(
            "ptexpack-output-dir-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&p);
        fs::create_dir_all(&p).unwrap();
        Scratch(p)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

#[test]
fn commit_makes_every_file_appear_and_removes_the_staging_dir() {
    let s = Scratch::new();
    let out = s.0.join("a/b/out");
    let mut dir = OutputDir::begin(&out).unwrap();
    assert_eq!(dir.path(), out);
    dir.write("c0.ktx2", b"ktx").unwrap();
    dir.write("mesh.glb", b"glb").unwrap();
    dir.write("manifest.json", b"{}").unwrap();
    // Before the commit only the hidden staging directory is there.
    let before = names(&out);
    assert_eq!(before.len(), 1);
    assert!(before[0].starts_with(STAGING_PREFIX), "{before:?}");
    assert_eq!(dir.files(), ["c0.ktx2", "mesh.glb", "manifest.json"]);
    let paths = dir.commit().unwrap();
    assert_eq!(
        paths,
        ["c0.ktx2", "mesh.glb", "manifest.json"].map(|n| out.join(n))
    );
    assert_eq!(names(&out), ["c0.ktx2", "manifest.json", "mesh.glb"]);
    assert_eq!(fs::read(out.join("mesh.glb")).unwrap(), b"glb");
    assert_eq!(fs::read(out.join("manifest.json")).unwrap(), b"{}");
}

#[test]
fn commit_replaces_old_files_and_keeps_others() {
    let s = Scratch::new();
    fs::write(s.0.join("mesh.glb"), b"old").unwrap();
    fs::write(s.0.join("notes.txt"), b"mine").unwrap();
    let mut dir = OutputDir::begin(&s.0).unwrap().with_sync(true);
    dir.write("mesh.glb", b"new").unwrap();
    // Still the old file until the commit.
    assert_eq!(fs::read(s.0.join("mesh.glb")).unwrap(), b"old");
    dir.commit().unwrap();
    assert_eq!(fs::read(s.0.join("mesh.glb")).unwrap(), b"new");
    assert_eq!(fs::read(s.0.join("notes.txt")).unwrap(), b"mine");
    assert_eq!(names(&s.0), ["mesh.glb", "notes.txt"]);
}

#[test]
fn drop_without_commit_leaves_nothing() {
    let s = Scratch::new();
    // OUTDIR (and a parent) created by begin: both go again.
    let out = s.0.join("new/out");
    {
        let mut dir = OutputDir::begin(&out).unwrap();
        dir.write("c0.ktx2", &[1; 1000]).unwrap();
        assert!(out.is_dir());
    }
    assert!(!s.0.join("new").exists());
    assert!(names(&s.0).is_empty());

    // An existing OUTDIR keeps exactly what it had.
    fs::write(s.0.join("mesh.glb"), b"old").unwrap();
    {
        let mut dir = OutputDir::begin(&s.0).unwrap();
        dir.write("mesh.glb", b"new").unwrap();
        dir.write("c1.ktx2", b"x").unwrap();
        // An error on the way: the caller returns early and the value is dropped.
        assert!(dir.write("c1.ktx2", b"again").is_err());
    }
    assert_eq!(names(&s.0), ["mesh.glb"]);
    assert_eq!(fs::read(s.0.join("mesh.glb")).unwrap(), b"old");

    // Nothing written at all: same.
    drop(OutputDir::begin(s.0.join("empty")).unwrap());
    assert_eq!(names(&s.0), ["mesh.glb"]);
}

#[test]
fn uncreatable_output_dirs_are_clear_errors() {
    let s = Scratch::new();
    let file = s.0.join("file");
    fs::write(&file, b"x").unwrap();
    // Tests run as root, so permission bits stop nothing: use a parent that is a regular
    // file, OUTDIR itself being a file, and /proc (no directories can be made there).
    for (out, msg) in [
        (file.join("out"), "cannot create the output directory"),
        (file.clone(), "is not a directory"),
        (
            PathBuf::from("/proc/ptexpack-no-such-dir"),
            "cannot create the output directory",
        ),
    ] {
        let e = OutputDir::begin(&out).unwrap_err();
        assert!(matches!(e.kind, OutputErrorKind::Io(..)), "{e:?}");
        assert_eq!(e.file.as_deref(), Some(out.as_path()));
        let text = e.to_string();
        assert!(
            text.starts_with(&format!("{}: ", out.display())) && text.contains(msg),
            "{text}"
        );
        // The cause is the error's source (the CLI joins the chain).
        assert!(std::error::Error::source(&e).is_some());
    }
    assert_eq!(fs::read(&file).unwrap(), b"x");
    assert_eq!(names(&s.0), ["file"]);
}

#[test]
fn file_names_are_checked() {
    let s = Scratch::new();
    let mut dir = OutputDir::begin(&s.0).unwrap();
    dir.write("ok.bin", b"").unwrap();
    for bad in ["", "a/b", "../x", ".", "..", ".hidden", "a\\b", "ok.bin"] {
        let e = dir.write(bad, b"x").unwrap_err();
        assert!(
            matches!(e.kind, OutputErrorKind::InvalidName(_)),
            "{bad:?}: {e}"
        );
    }
    dir.commit().unwrap();
    assert_eq!(names(&s.0), ["ok.bin"]);
}
