//! docs/output-format.md against the code, where that is cheap and independent of the prose:
//! the table layouts it lists must be the typed records' layouts, and the manifest keys it
//! describes must be the keys a fresh conversion writes. An integrator builds a loader from the
//! doc, so a layout change that forgets the doc must fail here rather than in their engine.

use std::collections::BTreeSet;

use format::manifest::{
    BandRecord, CornersRecord, FaceRecord, FieldEntry, NaiveRect, PageRecord, Record,
    TraverseRecord,
};
use testkit::Scratch;

fn doc() -> String {
    let p = testkit::fixtures::workspace_root().join("docs/output-format.md");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The cells of the data rows of the first markdown table after line `start` (header and
/// separator rows dropped), cells trimmed and stripped of backticks.
fn table_after(lines: &[&str], start: usize) -> Vec<Vec<String>> {
    let rows: Vec<&str> = lines[start + 1..]
        .iter()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .copied()
        .collect();
    rows.iter()
        .skip(2)
        .map(|r| {
            r.trim()
                .trim_matches('|')
                .split('|')
                .map(|c| c.trim().replace('`', ""))
                .collect()
        })
        .collect()
}

/// Per "### Table `NAME` (`Type`, N bytes)" heading: (name, record size, fields).
fn doc_tables(doc: &str) -> Vec<(String, usize, Vec<FieldEntry>)> {
    let lines: Vec<&str> = doc.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let Some(rest) = l.strip_prefix("### Table `") else {
            continue;
        };
        let name = rest.split('`').next().unwrap().to_string();
        let size: usize = rest
            .split(", ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("heading without a record size: {l}"));
        let fields = table_after(&lines, i)
            .into_iter()
            .map(|c| FieldEntry {
                offset: c[0]
                    .parse()
                    .unwrap_or_else(|_| panic!("{name}: offset {:?}", c[0])),
                name: c[1].clone(),
                ty: c[2]
                    .parse()
                    .unwrap_or_else(|e| panic!("{name}: field type: {e}")),
            })
            .collect();
        out.push((name, size, fields));
    }
    out
}

fn layout<R: Record>() -> (String, usize, Vec<FieldEntry>) {
    (R::TABLE.to_string(), R::SIZE, R::fields())
}

#[test]
fn table_layouts_in_the_doc_are_the_records() {
    let documented = doc_tables(&doc());
    let code = vec![
        layout::<FaceRecord>(),
        layout::<TraverseRecord>(),
        layout::<CornersRecord>(),
        layout::<NaiveRect>(),
        layout::<BandRecord>(),
        layout::<PageRecord>(),
    ];
    assert_eq!(documented, code);
}

fn keys_below(v: &serde_json::Value, out: &mut BTreeSet<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                out.insert(k.clone());
                keys_below(x, out);
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| keys_below(x, out)),
        _ => {}
    }
}

#[test]
fn manifest_keys_in_the_doc_are_the_written_ones() {
    let root = testkit::fixtures::workspace_root();
    let tmp = Scratch::new("docs");
    let out = tmp.0.join("out");
    let st = crate::exe()
        .command()
        .arg("convert")
        .arg(root.join("fixtures/example/cube.obj"))
        .arg("--ptex")
        .arg(root.join("fixtures/example/cube.ptx"))
        .arg("-o")
        .arg(&out)
        .args([
            "--runtime",
            "discard,discard-plain,banded,traverse,traverse-corners,bordered,naive",
            "-q",
        ])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let text = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // The same asset block-compressed: its `compression` object's keys are documented too.
    let bc = tmp.0.join("bc");
    let st = crate::exe()
        .command()
        .arg("convert")
        .arg(root.join("fixtures/example/cube.obj"))
        .arg("--ptex")
        .arg(root.join("fixtures/example/cube.ptx"))
        .arg("-o")
        .arg(&bc)
        .args(["--runtime", "discard,traverse", "--compress", "bc7", "-q"])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let bc_text = std::fs::read_to_string(bc.join("manifest.json")).unwrap();
    let bc_v: serde_json::Value = serde_json::from_str(&bc_text).unwrap();
    assert!(bc_v["compression"]["boundary"]["edges"].is_object());
    v["compression"] = bc_v["compression"].clone();

    // The top-level keys are exactly the rows of the key table in §3.
    let doc = doc();
    let lines: Vec<&str> = doc.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.starts_with("## 3. `manifest.json`"))
        .expect("doc has the manifest section");
    let documented: BTreeSet<String> = table_after(&lines, at)
        .into_iter()
        .map(|c| c[0].clone())
        .collect();
    let written: BTreeSet<String> = v.as_object().unwrap().keys().cloned().collect();
    assert_eq!(documented, written, "top-level keys of manifest.json");

    // Every key at any depth is named somewhere in the doc.
    let mut all = BTreeSet::new();
    keys_below(&v, &mut all);
    // And those of the page layout (`layout` in settings and runtimes).
    let pages = tmp.0.join("pages");
    let st = crate::exe()
        .command()
        .arg("convert")
        .arg(root.join("fixtures/example/cube.obj"))
        .arg("--ptex")
        .arg(root.join("fixtures/example/cube.ptx"))
        .arg("-o")
        .arg(&pages)
        .args([
            "--runtime",
            "discard,banded,traverse",
            "--layout",
            "pages",
            "-q",
        ])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let pages_v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(pages.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(pages_v["runtimes"][0]["layout"], "pages");
    keys_below(&pages_v, &mut all);
    let missing: Vec<&String> = all
        .iter()
        .filter(|k| !doc.contains(&format!("`{k}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "manifest keys the doc does not name: {missing:?}"
    );
}
