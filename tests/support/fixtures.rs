//! The shared reference fixtures (`../shared/fixtures/ptex`), walked the same way by every test.

#![allow(dead_code)] // each test binary uses part of this

use std::path::{Path, PathBuf};

/// `../shared/fixtures/ptex` beside the checkout.
pub fn ptex_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures/ptex")
}

/// Every file below the Ptex fixtures whose name ends with one of `suffixes`, sorted by path.
pub fn ptex_files(suffixes: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![ptex_dir()];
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
