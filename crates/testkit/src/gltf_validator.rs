//! Finds (or installs) the Khronos glTF validator for the tests that run it under node.
//!
//! The package comes from the npm registry into `target/npm` on first use, so `cargo test`
//! needs no set-up step of its own; `.ci/run` installs it up front. Pinned: npm has only
//! 2.0.0-dev.* prereleases, which a range like @2 does not match.

use std::path::{Path, PathBuf};
use std::process::Command;

pub const PACKAGE: &str = "gltf-validator@2.0.0-dev.3.10";

/// The package directory, installing it if needed. `None` only when the check may be skipped
/// (`PTEXPACK_SKIP_GLTF_VALIDATOR=1` outside CI); otherwise a missing node or a failed
/// install fails the calling test with what to do.
pub fn package() -> Option<PathBuf> {
    let root = crate::fixtures::workspace_root();
    let package = match std::env::var_os("PTEXPACK_GLTF_VALIDATOR") {
        Some(p) => PathBuf::from(p),
        None => root.join("target/npm/node_modules/gltf-validator"),
    };
    let ok = |cmd: &str| {
        Command::new(cmd)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let mut why = None;
    if !ok("node") {
        why = Some("node is not installed (Debian: apt-get install nodejs npm)".to_string());
    } else if !package.join("package.json").is_file() {
        let installed = ok("npm")
            && Command::new("npm")
                .args(["install", "--no-audit", "--no-fund", "--prefix"])
                .arg(root.join("target/npm"))
                .arg(PACKAGE)
                .output()
                .is_ok_and(|o| o.status.success());
        if !installed || !package.join("package.json").is_file() {
            why = Some(format!(
                "gltf-validator not found at {} and `npm install --prefix target/npm {PACKAGE}` \
                 failed (or set PTEXPACK_GLTF_VALIDATOR to the package directory)",
                package.display()
            ));
        }
    }
    match why {
        None => Some(package),
        Some(why) => {
            // In CI the check always runs; elsewhere it may be skipped explicitly, never silently.
            let skip = std::env::var("PTEXPACK_SKIP_GLTF_VALIDATOR").is_ok_and(|v| v == "1");
            let ci = std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false");
            if skip && !ci {
                eprintln!("skipping the Khronos glTF validator: {why}");
                return None;
            }
            panic!("{why}");
        }
    }
}

/// The script that runs the validator on the files named on its command line
/// (`node validate_gltf.mjs FILE...`, one JSON line per file).
pub fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src/validate_gltf.mjs")
}
