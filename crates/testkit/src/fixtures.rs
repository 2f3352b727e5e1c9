//! The shared reference fixtures (`../shared/fixtures`: files written by the reference Ptex
//! library, their dumps, the OpenSubdiv meshes), walked the same way by every test.
//!
//! A fresh clone has no `../shared` beside it, so every test (or part of a test) that reads it
//! starts with
//!
//! ```ignore
//! if fixtures::shared_fixtures("what the test checks with them").is_none() {
//!     return;
//! }
//! ```
//!
//! Without the fixtures that prints one line naming the test and the reason, and the test
//! passes as skipped; under CI (`CI` set, not `false`) it panics instead, so CI cannot pass
//! by skipping. The path helpers below only build paths (and [`ptex_files`] panics on a
//! missing directory rather than return nothing): call `shared_fixtures` first.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The workspace root (the checkout): this crate is `crates/testkit` in it, so every crate's
/// tests resolve the same paths.
pub fn workspace_root() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    // Without the `..`s where it can (paths in outputs and messages read as before).
    root.canonicalize().unwrap_or(root)
}

/// `fixtures/example/NAME` of the checkout (the example asset the repository ships).
pub fn example(name: &str) -> PathBuf {
    workspace_root().join("fixtures/example").join(name)
}

/// `../shared/fixtures` beside the checkout, whether it exists or not.
pub fn shared_dir() -> PathBuf {
    workspace_root().join("../shared/fixtures")
}

/// True under CI: the same rule as the glTF validator's (`CI` set, not empty, not `false`).
fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false")
}

/// `../shared/fixtures`, or `None` when it is missing: then one line on stderr says which test
/// skips (all of itself, or the part that needs the fixtures) and `why` it needed them. Under
/// CI a missing directory panics instead.
pub fn shared_fixtures(why: &str) -> Option<PathBuf> {
    let dir = shared_dir();
    if dir.is_dir() {
        return Some(dir);
    }
    // libtest names each test's thread after the test.
    let thread = std::thread::current();
    let test = thread.name().unwrap_or("a test");
    if in_ci() {
        panic!(
            "{test}: {} is missing, and under CI (CI={:?}) that is a failure, not a skip; \
             check the shared fixtures out beside the repository ({why})",
            dir.display(),
            std::env::var("CI").unwrap_or_default()
        );
    }
    // Straight to stderr: libtest captures `eprintln!` of passing tests, and a skip nobody
    // sees is a silent one.
    let _ = writeln!(
        std::io::stderr(),
        "{test}: skipping what needs ../shared/fixtures (not beside the checkout): {why}"
    );
    None
}

/// `../shared/fixtures/ptex` beside the checkout.
pub fn ptex_dir() -> PathBuf {
    shared_dir().join("ptex")
}

/// Every file below the Ptex fixtures whose name ends with one of `suffixes`, sorted by path.
/// Panics when the directory is missing: an empty list would let a test pass checking nothing.
pub fn ptex_files(suffixes: &[&str]) -> Vec<PathBuf> {
    let root = ptex_dir();
    assert!(
        root.is_dir(),
        "{} is missing: call shared_fixtures first",
        root.display()
    );
    let mut out = Vec::new();
    let mut stack = vec![root];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for p in entries.flatten().map(|e| e.path()) {
            if p.is_dir() {
                stack.push(p);
            } else if suffixes.iter().any(|s| p.to_string_lossy().ends_with(s)) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The inputs kept from the findings of fuzz target `target` (`fuzz/regressions/TARGET/`), by
/// file name, sorted. Each is a crash, leak, time-out or limit hit that was fixed; the crate's
/// `fuzz_regressions` test module replays them.
pub fn fuzz_regressions(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = workspace_root().join("fuzz/regressions").join(target);
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let e = e.expect("directory entry");
            let (p, name) = (e.path(), e.file_name().to_string_lossy().into_owned());
            let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (name, bytes)
        })
        .filter(|(n, _)| !n.starts_with('.') && !n.ends_with(".md"))
        .collect();
    out.sort();
    out
}
