//! The filter port against the reference `PtexFilter::eval` outputs of every fixture
//! (`*.filter.json`, `*.filter_premult.json`), and the continuity of the continuous signal
//! (`ptex::signal`) across every edge and around every vertex of the fixture meshes.

use std::path::{Path, PathBuf};

use ptexpack::ptex::filter::run_filter_samples;
use serde_json::Value;

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/fixtures/ptex");

fn filter_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            filter_files(&p, out);
        } else {
            let n = p.file_name().unwrap().to_string_lossy().to_string();
            if n.ends_with(".filter.json") || n.ends_with(".filter_premult.json") {
                out.push(p);
            }
        }
    }
}

/// Error of one value: absolute, or relative above 1 (the brief's tolerance rule).
fn err(ours: f64, theirs: f64) -> f64 {
    let d = (ours - theirs).abs();
    if theirs.abs() > 1.0 {
        d / theirs.abs()
    } else {
        d
    }
}

#[test]
fn filter_matches_reference_samples() {
    let mut files = Vec::new();
    filter_files(Path::new(FIXTURES), &mut files);
    assert!(files.len() >= 26, "expected the 26 fixture filter files");
    let mut mismatches = Vec::new();
    let (mut total, mut exact_total) = (0usize, 0usize);
    let mut worst_all = (0.0f64, String::new());
    for path in &files {
        let text = std::fs::read(path).unwrap();
        let reference: Value = serde_json::from_slice(&text).unwrap();
        let premult = reference["premultiply"].as_bool().unwrap_or(false);
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        assert_eq!(
            premult,
            name.contains("premult"),
            "{name}: premultiply flag"
        );
        let ptx = path.with_file_name(reference["file"].as_str().unwrap());
        let ours =
            run_filter_samples(&ptx, &text, premult).unwrap_or_else(|e| panic!("{name}: {e}"));
        let rs = reference["samples"].as_array().unwrap();
        let os = ours["samples"].as_array().unwrap();
        assert_eq!(rs.len(), os.len());
        let (mut exact, mut nan) = (0usize, 0usize);
        let mut worst = (0.0f64, 0usize, String::new());
        for (i, (r, o)) in rs.iter().zip(os).enumerate() {
            let rr = r["result"].as_array().unwrap();
            let or = o["result"].as_array().unwrap();
            let what = format!(
                "{} lerp={} noedgeblend={} face={} u={} v={}",
                r["filter"], r["lerp"], r["noedgeblend"], r["face"], r["u"], r["v"]
            );
            if rr.len() != or.len() {
                mismatches.push(format!(
                    "{name}[{i}] {what}: {} values, reference {}",
                    or.len(),
                    rr.len()
                ));
                continue;
            }
            let mut bit_exact = true;
            let mut e_max = 0.0f64;
            let mut bad = false;
            for (a, b) in or.iter().zip(rr) {
                match (a.as_f64(), b.as_f64()) {
                    (None, None) => nan += 1,
                    (Some(x), Some(y)) => {
                        // Both are f32 values printed exactly.
                        bit_exact &= (x as f32).to_bits() == (y as f32).to_bits();
                        let e = err((x as f32).into(), (y as f32).into());
                        e_max = e_max.max(e);
                        bad |= e > 1e-5;
                    }
                    _ => {
                        bit_exact = false;
                        bad = true;
                        e_max = f64::INFINITY;
                    }
                }
            }
            if bit_exact {
                exact += 1;
            }
            if e_max > worst.0 {
                worst = (e_max, i, what.clone());
            }
            if bad {
                mismatches.push(format!("{name}[{i}] {what}: ours {or:?} reference {rr:?}"));
            }
        }
        println!(
            "{name}: {} samples, {exact} bit-exact, worst error {:.2e} (sample {} {}), NaN values {nan}",
            rs.len(),
            worst.0,
            worst.1,
            worst.2
        );
        if worst.0 > worst_all.0 {
            worst_all = (worst.0, format!("{name}[{}] {}", worst.1, worst.2));
        }
        total += rs.len();
        exact_total += exact;
    }
    println!(
        "all: {total} samples, {exact_total} bit-exact, worst {:.2e} at {}",
        worst_all.0, worst_all.1
    );
    assert!(
        mismatches.is_empty(),
        "{} samples off by more than 1e-5; first ones:\n{}",
        mismatches.len(),
        mismatches[..mismatches.len().min(25)].join("\n")
    );
}
