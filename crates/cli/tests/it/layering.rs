//! The layering of the workspace, read from the members' manifests (`cargo metadata`): data
//! flows down ptex → mesh → format → reference → ptexpack (the converter) → verify → cli, and
//! a crate depends only on crates above it — so the verifier can never reach the converter's
//! memory, only its files, and the Ptex crate stands alone. Cargo refuses an import a manifest
//! does not allow; this test keeps the manifests themselves in order.

use std::collections::{BTreeMap, BTreeSet};

/// The stages in data-flow order (package names).
const ORDER: [&str; 7] = [
    "ptex-rs",
    "ptexpack-mesh",
    "ptexpack-format",
    "ptexpack-reference",
    "ptexpack",
    "ptexpack-verify",
    "ptexpack-cli",
];
/// The tests' support crate: may use the lowest stages only.
const TESTKIT: &str = "ptexpack-testkit";
/// The integration example (examples/engine): what an engine links, and nothing else.
const EXAMPLE: &str = "ptexpack-engine-example";

/// Per member: its dependencies on other members, (name, kind: "normal", "build" or "dev").
fn member_dependencies() -> BTreeMap<String, Vec<(String, String)>> {
    let root = testkit::fixtures::workspace_root();
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(&root)
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m: serde_json::Value = serde_json::from_slice(&out.stdout).expect("metadata JSON");
    let members: BTreeSet<String> = m["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .map(|p| p["name"].as_str().expect("name").to_string())
        .collect();
    let mut deps = BTreeMap::new();
    for p in m["packages"].as_array().expect("packages") {
        let name = p["name"].as_str().expect("name").to_string();
        let mut d = Vec::new();
        for x in p["dependencies"].as_array().expect("dependencies") {
            let dep = x["name"].as_str().expect("dependency name");
            if members.contains(dep) {
                let kind = x["kind"].as_str().unwrap_or("normal").to_string();
                d.push((dep.to_string(), kind));
            }
        }
        deps.insert(name, d);
    }
    deps
}

#[test]
fn every_crate_depends_only_on_the_stages_above_it() {
    let deps = member_dependencies();
    let mut members: Vec<&str> = ORDER.to_vec();
    members.extend([TESTKIT, EXAMPLE]);
    assert_eq!(
        deps.keys().map(String::as_str).collect::<BTreeSet<_>>(),
        members.into_iter().collect(),
        "the workspace's members are the stages, the test support and the example"
    );
    // The example reads the files through the format crate alone.
    assert_eq!(
        deps[EXAMPLE],
        [("ptexpack-format".to_string(), "normal".to_string())],
        "the integration example links only the format crate"
    );
    let rank = |n: &str| ORDER.iter().position(|&o| o == n);
    for (name, ds) in &deps {
        for (dep, kind) in ds {
            if name == EXAMPLE {
                continue;
            }
            if kind == "dev" {
                // Tests may use the test support and the example, and only them beyond the
                // stages above.
                assert!(
                    dep == TESTKIT || dep == EXAMPLE || rank(dep) < rank(name),
                    "{name}'s tests use {dep}"
                );
                continue;
            }
            if name == TESTKIT {
                assert!(
                    matches!(dep.as_str(), "ptex-rs" | "ptexpack-mesh"),
                    "the test support uses {dep}: a lower crate's tests would build it"
                );
                continue;
            }
            assert!(
                rank(dep) < rank(name),
                "{name} depends on {dep}, which is not above it"
            );
        }
    }
    // The Ptex crate depends on no other member.
    assert!(
        deps["ptex-rs"].iter().all(|(_, k)| k == "dev"),
        "{:?}",
        deps["ptex-rs"]
    );
}

#[test]
fn the_verifier_never_reaches_the_converter() {
    let deps = member_dependencies();
    // Everything the verifier builds with, its tests included, transitively.
    let mut seen = BTreeSet::new();
    let mut todo = vec!["ptexpack-verify".to_string()];
    while let Some(n) = todo.pop() {
        for (d, _) in &deps[&n] {
            if seen.insert(d.clone()) {
                todo.push(d.clone());
            }
        }
    }
    assert!(
        !seen.contains("ptexpack"),
        "verify reaches the converter: {seen:?}"
    );
}
