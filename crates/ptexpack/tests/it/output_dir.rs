//! Output directory transaction (src/output/dir.rs): nothing visible before the commit, the
//! new directory whole after it (the old one gone), and nothing left behind by an abort.

use std::fs;
use std::path::{Path, PathBuf};

use ptexpack::output::dir::{STAGING_TAG, TRASH_TAG};
use ptexpack::output::{OutputDir, OutputErrorKind};
use testkit::Scratch;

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
    let s = Scratch::new("output-dir");
    let out = s.0.join("a/b/out");
    let mut dir = OutputDir::begin(&out).unwrap();
    assert_eq!(dir.path(), out);
    dir.write("c0.ktx2", b"ktx").unwrap();
    dir.write("mesh.glb", b"glb").unwrap();
    dir.write("manifest.json", b"{}").unwrap();
    // Before the commit OUTDIR does not exist; the hidden staging directory is its sibling.
    assert!(!out.exists());
    let parent = s.0.join("a/b");
    let before = names(&parent);
    assert_eq!(before.len(), 1);
    let staging = format!(".out.{STAGING_TAG}.{}", std::process::id());
    assert!(before[0].starts_with(&staging), "{before:?}");
    assert_eq!(dir.files(), ["c0.ktx2", "mesh.glb", "manifest.json"]);
    let paths = dir.commit().unwrap();
    assert_eq!(
        paths,
        ["c0.ktx2", "mesh.glb", "manifest.json"].map(|n| out.join(n))
    );
    assert_eq!(names(&out), ["c0.ktx2", "manifest.json", "mesh.glb"]);
    assert_eq!(fs::read(out.join("mesh.glb")).unwrap(), b"glb");
    assert_eq!(fs::read(out.join("manifest.json")).unwrap(), b"{}");
    assert_eq!(names(&parent), ["out"]);
}

/// A manifest.json that says ptexpack wrote the directory (only `format` is looked at).
const OUR_MANIFEST: &[u8] = br#"{"format": "ptexpack-manifest"}"#;

#[test]
fn commit_replaces_the_whole_directory() {
    let s = Scratch::new("output-dir");
    let out = s.0.join("out");
    fs::create_dir(&out).unwrap();
    fs::write(out.join("manifest.json"), OUR_MANIFEST).unwrap();
    fs::write(out.join("mesh.glb"), b"old").unwrap();
    fs::write(out.join("c9.ktx2"), b"old runtime").unwrap();
    let mut dir = OutputDir::begin(&out).unwrap().with_sync(true);
    dir.write("mesh.glb", b"new").unwrap();
    // Still the old files until the commit.
    assert_eq!(fs::read(out.join("mesh.glb")).unwrap(), b"old");
    dir.commit().unwrap();
    assert_eq!(fs::read(out.join("mesh.glb")).unwrap(), b"new");
    // Nothing of the old output survives, and the old tree is gone (no sibling).
    assert_eq!(names(&out), ["mesh.glb"]);
    assert_eq!(names(&s.0), ["out"]);
}

#[test]
fn a_foreign_non_empty_directory_is_refused_unless_forced() {
    let s = Scratch::new("output-dir");
    let out = s.0.join("photos");
    fs::create_dir(&out).unwrap();
    fs::write(out.join("notes.txt"), b"mine").unwrap();
    // A manifest of another format does not make it ours.
    fs::write(out.join("manifest.json"), br#"{"format": "other"}"#).unwrap();
    let e = OutputDir::begin(&out).unwrap_err();
    assert!(matches!(e.kind, OutputErrorKind::NotOurs), "{e:?}");
    assert!(
        e.to_string().starts_with(&format!("{}: ", out.display())),
        "{e}"
    );
    assert_eq!(names(&out), ["manifest.json", "notes.txt"]);
    assert_eq!(names(&s.0), ["photos"]);
    // An empty directory (made by a build system, say) is fine without force.
    let empty = s.0.join("empty");
    fs::create_dir(&empty).unwrap();
    OutputDir::begin(&empty).unwrap().commit().unwrap();
    // Forced, the foreign directory is replaced whole.
    let mut dir = OutputDir::begin_with(&out, true).unwrap();
    dir.write("mesh.glb", b"new").unwrap();
    dir.commit().unwrap();
    assert_eq!(names(&out), ["mesh.glb"]);
}

#[test]
fn stale_siblings_of_dead_processes_are_cleaned_up() {
    let s = Scratch::new("output-dir");
    let out = s.0.join("out");
    // No pid this high is live (the kernel's limit is 2^22).
    let dead_staging = s.0.join(format!(".out.{STAGING_TAG}.999999999"));
    let dead_trash = s.0.join(format!(".out.{TRASH_TAG}.999999998.3"));
    // A live process's staging (our own pid, another OutputDir) stays.
    let live =
        s.0.join(format!(".out.{STAGING_TAG}.{}.77", std::process::id()));
    // Another OUTDIR's staging stays too.
    let other = s.0.join(format!(".outer.{STAGING_TAG}.999999999"));
    for d in [&dead_staging, &dead_trash, &live, &other] {
        fs::create_dir(d).unwrap();
        fs::write(d.join("mesh.glb"), b"x").unwrap();
    }
    // A run killed between moving OUTDIR aside and moving the new one in: OUTDIR is missing
    // and the trash holds the old output, which the next run puts back first.
    fs::write(dead_trash.join("manifest.json"), OUR_MANIFEST).unwrap();
    let dir = OutputDir::begin(&out).unwrap();
    assert_eq!(names(&out), ["manifest.json", "mesh.glb"]);
    assert!(!dead_staging.exists() && !dead_trash.exists());
    assert!(live.exists() && other.exists());
    dir.commit().unwrap();
    assert!(names(&out).is_empty());
    let mut left = names(&s.0);
    left.retain(|n| n != "out");
    assert_eq!(left.len(), 2, "{left:?}");
}

#[test]
fn drop_without_commit_leaves_nothing() {
    let s = Scratch::new("output-dir");
    // OUTDIR (and a parent) created by begin: both go again.
    let out = s.0.join("new/out");
    {
        let mut dir = OutputDir::begin(&out).unwrap();
        dir.write("c0.ktx2", &[1; 1000]).unwrap();
        // The parent is made at once (the staging directory lives there); OUTDIR at commit.
        assert!(s.0.join("new").is_dir() && !out.exists());
    }
    assert!(!s.0.join("new").exists());
    assert!(names(&s.0).is_empty());

    // An existing OUTDIR keeps exactly what it had.
    fs::write(s.0.join("mesh.glb"), b"old").unwrap();
    fs::write(s.0.join("manifest.json"), OUR_MANIFEST).unwrap();
    {
        let mut dir = OutputDir::begin(&s.0).unwrap();
        dir.write("mesh.glb", b"new").unwrap();
        dir.write("c1.ktx2", b"x").unwrap();
        // An error on the way: the caller returns early and the value is dropped.
        assert!(dir.write("c1.ktx2", b"again").is_err());
    }
    assert_eq!(names(&s.0), ["manifest.json", "mesh.glb"]);
    assert_eq!(fs::read(s.0.join("mesh.glb")).unwrap(), b"old");

    // Nothing written at all: same.
    drop(OutputDir::begin(s.0.join("empty")).unwrap());
    assert_eq!(names(&s.0), ["manifest.json", "mesh.glb"]);
}

#[test]
fn uncreatable_output_dirs_are_clear_errors() {
    let s = Scratch::new("output-dir");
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
    let s = Scratch::new("output-dir");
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
