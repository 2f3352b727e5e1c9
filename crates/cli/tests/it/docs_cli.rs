//! The user docs against the binary, so the two cannot drift: docs/cli.md is every command's
//! `--help` as the binary prints it (regenerate it with
//! `UPDATE_DOCS=1 cargo test --release -p ptexpack-cli --test it -- docs_cli`), and the JSON
//! schema of report.json (docs/report.schema.json) must accept a real report ([`check_report_schema`],
//! called by the verifier's command test) and list nothing the report lacks.

use std::process::Command;

use serde_json::Value;

fn root() -> std::path::PathBuf {
    testkit::fixtures::workspace_root()
}

/// `ptexpack ARGS --help` as the binary prints it.
fn help(args: &[&str]) -> String {
    let o = Command::new(crate::BIN)
        .args(args)
        .arg("--help")
        .env_remove("COLUMNS")
        .output()
        .expect("ptexpack runs");
    assert!(
        o.status.success(),
        "{args:?} --help: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).expect("UTF-8 help")
}

/// The subcommands a help text lists under "Commands:" (but `help`).
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| l.trim() != "Commands:")
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

/// docs/cli.md as the binary's help gives it: every command, subcommands after their parent.
pub fn cli_markdown() -> String {
    let mut md = String::from(
        "# The `ptexpack` command line\n\n\
         <!-- Generated from the binary's --help by crates/cli/tests/it/docs_cli.rs: do not edit.\n     \
         Regenerate: UPDATE_DOCS=1 cargo test --release -p ptexpack-cli --test it -- docs_cli -->\n\n\
         Every command's `--help`, as `ptexpack COMMAND --help` prints it (built with the default\n\
         features, so `verify` is in). What the commands do beyond their flags is in\n\
         [commands.md](commands.md) and [verify.md](verify.md); exit codes are in the README.\n",
    );
    let mut stack: Vec<Vec<String>> = vec![Vec::new()];
    while let Some(path) = stack.pop() {
        let args: Vec<&str> = path.iter().map(String::as_str).collect();
        let text = help(&args);
        let title = if path.is_empty() {
            "ptexpack".to_string()
        } else {
            format!("ptexpack {}", path.join(" "))
        };
        md.push_str(&format!(
            "\n## `{title}`\n\n```text\n{}\n```\n",
            text.trim_end()
        ));
        // Depth first, in the order the help lists them.
        for c in subcommands(&text).into_iter().rev() {
            let mut p = path.clone();
            p.push(c);
            stack.push(p);
        }
    }
    md
}

#[test]
fn cli_md_is_the_binarys_help() {
    let path = root().join("docs/cli.md");
    let want = cli_markdown();
    if std::env::var_os("UPDATE_DOCS").is_some() {
        std::fs::write(&path, &want).expect("write docs/cli.md");
        return;
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    if have != want {
        let line = have
            .lines()
            .zip(want.lines())
            .position(|(a, b)| a != b)
            .map_or(have.lines().count().min(want.lines().count()), |i| i);
        panic!(
            "docs/cli.md differs from the binary's --help from line {}: regenerate it with \
             UPDATE_DOCS=1 cargo test --release -p ptexpack-cli --test it -- docs_cli\n\
             doc:    {:?}\nbinary: {:?}",
            line + 1,
            have.lines().nth(line).unwrap_or(""),
            want.lines().nth(line).unwrap_or("")
        );
    }
}

#[test]
fn every_command_is_in_the_readme() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    assert!(readme.lines().count() <= 150, "README.md is over 150 lines");
    for c in subcommands(&help(&[])) {
        assert!(
            readme.contains(&format!("`{c}`")),
            "README.md does not name `{c}`"
        );
    }
    // Installs build the tested versions (Cargo.lock), never fresh ones.
    for doc in [
        "README.md",
        "docs/testing.md",
        "docs/commands.md",
        "docs/build-systems.md",
    ] {
        let text = std::fs::read_to_string(root().join(doc)).expect(doc);
        for l in text.lines().filter(|l| l.contains("cargo install")) {
            assert!(
                l.contains("--locked"),
                "{doc}: an install without --locked: {l}"
            );
        }
    }
}

/// The JSON schema of report.json, docs/report.schema.json (docs/verify.md describes it).
pub fn report_schema() -> Value {
    let p = root().join("docs/report.schema.json");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).expect("the schema is JSON")
}

/// Checks `v` against the subset of JSON Schema the doc uses: `type` (a name or a list),
/// `properties` with `required` and `additionalProperties: false`, `items`, `enum`.
fn check(schema: &Value, v: &Value, at: &str, errors: &mut Vec<String>) {
    if let Some(t) = schema.get("type") {
        let types: Vec<&str> = match t {
            Value::Array(a) => a.iter().filter_map(Value::as_str).collect(),
            t => t.as_str().into_iter().collect(),
        };
        let is = |t: &str| match t {
            "null" => v.is_null(),
            "boolean" => v.is_boolean(),
            "integer" => v.is_u64() || v.is_i64(),
            "number" => v.is_number(),
            "string" => v.is_string(),
            "array" => v.is_array(),
            "object" => v.is_object(),
            _ => false,
        };
        if !types.iter().any(|t| is(t)) {
            errors.push(format!("{at}: {v} is not {types:?}"));
            return;
        }
    }
    if let Some(e) = schema.get("enum").and_then(Value::as_array) {
        if !e.contains(v) {
            errors.push(format!("{at}: {v} is not one of {e:?}"));
        }
    }
    if let (Some(props), Some(obj)) = (
        schema.get("properties").and_then(Value::as_object),
        v.as_object(),
    ) {
        for r in schema
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
            .filter_map(Value::as_str)
        {
            if !obj.contains_key(r) {
                errors.push(format!("{at}: no {r:?}"));
            }
        }
        for (k, x) in obj {
            match props.get(k) {
                Some(s) => check(s, x, &format!("{at}.{k}"), errors),
                None => errors.push(format!("{at}.{k}: not in the schema")),
            }
        }
    }
    if let (Some(items), Some(arr)) = (schema.get("items"), v.as_array()) {
        for (i, x) in arr.iter().enumerate() {
            check(items, x, &format!("{at}[{i}]"), errors);
        }
    }
}

/// Panics unless `report` (a report.json) is what docs/report.schema.json describes: every
/// key documented and typed as the doc says, every required key there.
pub fn check_report_schema(report: &Value) {
    let mut errors = Vec::new();
    check(&report_schema(), report, "report", &mut errors);
    assert!(
        errors.is_empty(),
        "report.json against docs/report.schema.json:\n{}",
        errors.join("\n")
    );
}

#[test]
fn the_report_schema_catches_drift() {
    // A report with an undocumented key, a missing one and a wrong type must fail.
    let schema = report_schema();
    let mut errors = Vec::new();
    let bad = serde_json::json!({ "tool": 3, "nonsense": true });
    check(&schema, &bad, "report", &mut errors);
    assert!(errors.iter().any(|e| e.contains("nonsense")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("tool")), "{errors:?}");
    assert!(
        errors.iter().any(|e| e.contains("no \"runs\"")),
        "{errors:?}"
    );
}

/// The lines of the README's shell blocks marked `<!-- example: ... -->`.
fn readme_examples() -> Vec<String> {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let mut lines = Vec::new();
    let mut rest = readme.as_str();
    while let Some(at) = rest.find("<!-- example:") {
        rest = &rest[at..];
        let start = rest
            .find("```sh\n")
            .expect("a ```sh block after the marker")
            + 6;
        let len = rest[start..].find("```").expect("closing fence");
        lines.extend(
            rest[start..start + len]
                .lines()
                .map(|l| l.split(" #").next().unwrap_or(l).trim().to_string())
                .filter(|l| !l.is_empty()),
        );
        rest = &rest[start + len..];
    }
    lines
}

#[test]
fn the_readme_quick_start_runs_as_written() {
    let lines = readme_examples();
    assert!(lines.len() >= 3, "{lines:?}");
    // A directory like the clone's root: the fixtures, and nothing written beside them.
    let dir = testkit::Scratch::new("readme-quick-start");
    std::os::unix::fs::symlink(root().join("fixtures"), dir.join("fixtures")).expect("symlink");
    let gpu = verify::Gpu::new().is_ok();
    for line in &lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words[..] {
            ["ptexpack", "verify", ..] if !gpu => {
                assert!(
                    std::env::var("CI").as_deref() != Ok("true"),
                    "no GPU adapter under CI=true"
                );
                eprintln!("skipped: {line} (no GPU adapter)");
                return;
            }
            ["ptexpack", ref args @ ..] => {
                let o = Command::new(crate::BIN)
                    .args(args)
                    .current_dir(&dir.0)
                    .output()
                    .expect("ptexpack runs");
                let err = String::from_utf8_lossy(&o.stderr);
                assert!(o.status.success(), "{line}: {err}");
                assert!(!err.contains("error"), "{line}: {err}");
            }
            // Opening the page: it must be there.
            ["xdg-open", page] => assert!(dir.join(page).is_file(), "{line}: no {page}"),
            _ => panic!("a README example that is not ptexpack or xdg-open: {line}"),
        }
    }
}
