//! The filter port against the reference `PtexFilter::eval` outputs of every fixture
//! (`*.filter.json`, `*.filter_premult.json`), and the continuity of the continuous signal
//! (`ptex::signal`) across every edge and around every vertex of the fixture meshes.

use ptex::filter::run_filter_samples;
use serde_json::Value;
use testkit::fixtures;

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
    if fixtures::shared_fixtures("compares with the reference library's filter results").is_none() {
        return;
    }
    let files = fixtures::ptex_files(&[".filter.json", ".filter_premult.json"]);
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
        let ours = run_filter_samples(&ptx, path, &text, premult)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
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

// ---------------------------------------------------------------------------------------------
// Continuity of the continuous signal

use mesh::{self, Topology};
use ptex::filter::{FilterOptions, FilterType, PtexFilter};
use ptex::signal::AssetSignal;
use ptex::PtexReader;

/// Edge parameters sampled per edge: k/128, so a main face's s and a subface's t = 1 − 2s
/// (or 2 − 2s) land on the same 3-D points.
const STEPS: usize = 128;

fn edge_uv(e: usize, s: f32) -> (f32, f32) {
    match e {
        0 => (s, 0.0),
        1 => (1.0, s),
        2 => (1.0 - s, 1.0),
        _ => (0.0, 1.0 - s),
    }
}

/// One sample on a face's boundary: 3-D position, and the value at the point and just inside.
struct Sample {
    p: [f64; 3],
    face: usize,
    uv: (f32, f32),
    on: Vec<f32>,
    inside: Vec<f32>,
    /// Allowed |inside − on|: 1e-5 plus a slope bound of 4 per texel (a bilinear slope ≤ 1 and
    /// the correction's ≤ 2·|Δ| per half texel, for values in [0, 1]) times the step.
    step_tol: f32,
}

/// Checks one asset: every boundary point against every other face's point at the same 3-D
/// position (edges, corners of every valence, T-vertices), and against the value just inside
/// its own face. `raw` evaluates the uncorrected width-0 bilinear filter instead (to show the
/// test has teeth). Returns (pairs compared, pairs over 1e-5, worst difference, worst inside
/// step as a fraction of its bound, first failure).
fn continuity(ptx: &str, obj: &str, raw: bool) -> (usize, usize, f32, f32, String) {
    let tex = PtexReader::open(fixtures::ptex_dir().join(ptx)).unwrap();
    let mesh = mesh::load(&fixtures::ptex_dir().join(obj)).unwrap();
    let topo = Topology::quad(&mesh).unwrap();
    assert_eq!(
        topo.face_count(),
        tex.nfaces(),
        "{ptx}: mesh and texture face counts"
    );
    for (i, (a, b)) in topo.face_infos().iter().zip(tex.face_infos()).enumerate() {
        assert_eq!(
            a.adjfaces, b.adjfaces,
            "{ptx}: face {i} adjacency of mesh and texture"
        );
    }
    let sig = AssetSignal::new(&tex);
    let bil = PtexFilter::new(
        &tex,
        FilterOptions {
            filter: FilterType::Bilinear,
            ..Default::default()
        },
    );
    let n = tex.info().nchannels;
    let value = |f: usize, u: f32, v: f32| -> Vec<f32> {
        let mut o = vec![0.0; n];
        if raw {
            bil.eval(&mut o, 0, n, f, u, v, 0., 0., 0., 0., 1., 0.)
                .unwrap();
        } else {
            sig.eval(f, u, v, &mut o).unwrap();
        }
        o
    };
    // Just inside: one f32 step of 2^-23 towards the face centre on each axis at the edge.
    let eps = 1.0 / 8_388_608.0f32;
    let inward = |x: f32| {
        if x >= 1.0 {
            1.0 - eps
        } else if x <= 0.0 {
            eps
        } else {
            x
        }
    };
    let mut samples = Vec::new();
    for (f, pf) in topo.faces.iter().enumerate() {
        let c = pf.corners.map(|p| p.map(f64::from));
        for e in 0..4 {
            for k in 0..STEPS {
                let s = k as f32 / STEPS as f32;
                let (u, v) = edge_uv(e, s);
                let (ud, vd) = (u as f64, v as f64);
                // Bilinear position of (u, v) on the quad.
                let p = [0, 1, 2].map(|i| {
                    (1.0 - ud) * (1.0 - vd) * c[0][i]
                        + ud * (1.0 - vd) * c[1][i]
                        + ud * vd * c[2][i]
                        + (1.0 - ud) * vd * c[3][i]
                });
                let (iu, iv) = match e {
                    0 | 2 => (u, inward(v)),
                    _ => (inward(u), v),
                };
                let res = tex.face_infos()[f].res;
                let r = if e % 2 == 0 { res.v() } else { res.u() } as f32;
                samples.push(Sample {
                    p,
                    face: f,
                    uv: (u, v),
                    on: value(f, u, v),
                    inside: value(f, iu, iv),
                    step_tol: 1e-5 + 4.0 * r * eps,
                });
            }
        }
    }
    // Group by position: a hash grid with cells far larger than the rounding of positions.
    let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
    for s in &samples {
        for i in 0..3 {
            lo[i] = lo[i].min(s.p[i]);
            hi[i] = hi[i].max(s.p[i]);
        }
    }
    let size = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max).max(1e-9);
    let cell = size * 1e-4;
    let tol = size * 1e-7;
    let key = |p: &[f64; 3]| p.map(|x| (x / cell).floor() as i64);
    let mut grid: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    for (i, s) in samples.iter().enumerate() {
        grid.entry(key(&s.p)).or_default().push(i);
    }
    let (mut pairs, mut bad, mut worst, mut worst_in) = (0, 0, 0.0f32, 0.0f32);
    let mut first_bad = String::new();
    let diff = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    };
    for (i, s) in samples.iter().enumerate() {
        let step = diff(&s.on, &s.inside);
        worst_in = worst_in.max(step / s.step_tol);
        let k = key(&s.p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                        continue;
                    };
                    for &j in list {
                        let t = &samples[j];
                        if j <= i || t.face == s.face {
                            continue;
                        }
                        let d2: f64 = (0..3).map(|a| (s.p[a] - t.p[a]).powi(2)).sum();
                        if d2.sqrt() > tol {
                            continue;
                        }
                        pairs += 1;
                        let d = diff(&s.on, &t.on);
                        if d > 1e-5 {
                            bad += 1;
                            if first_bad.is_empty() {
                                first_bad = format!(
                                    "face {} {:?} vs face {} {:?}: {:?} vs {:?}",
                                    s.face, s.uv, t.face, t.uv, s.on, t.on
                                );
                            }
                        }
                        worst = worst.max(d);
                    }
                }
            }
        }
    }
    (pairs, bad, worst, worst_in, first_bad)
}

const MESHES: [(&str, &str); 5] = [
    ("generated/cube_rgb8.ptx", "generated/cube.obj"),
    ("generated/house_subfaces_rgb8.ptx", "generated/house.obj"),
    (
        "generated/grid5_const_tiled_rgb8.ptx",
        "generated/grid5.obj",
    ),
    ("disney/nonquad/nonquad.ptx", "disney/nonquad/nonquad.obj"),
    ("disney/teapot/teapot.ptx", "disney/teapot/teapot.obj"),
];

#[test]
fn signal_is_continuous_across_edges_and_vertices() {
    if fixtures::shared_fixtures("samples reference meshes and textures").is_none() {
        return;
    }
    let mut failures = Vec::new();
    for (ptx, obj) in MESHES {
        let (pairs, bad, worst, worst_in, first) = continuity(ptx, obj, false);
        let (_, raw_bad, raw_worst, _, _) = continuity(ptx, obj, true);
        println!(
            "{ptx}: {pairs} coincident boundary points compared, {bad} differ > 1e-5 (worst \
             {worst:.2e}; step to just inside at most {worst_in:.2} of its bound); uncorrected \
             bilinear: {raw_bad} \
             differ, worst {raw_worst:.2e}"
        );
        assert!(pairs > 0, "{ptx}: no coincident points found");
        if bad > 0 || worst_in > 1.0 {
            failures.push(format!(
                "{ptx}: {bad} discontinuities, inside step {worst_in:.2e}; first: {first}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// The signal is the reference where no correction applies; nothing panics on any query

/// Every width-0 bilinear fixture sample more than half a texel from every edge of its face
/// (where the correction is 0 by construction) is reproduced bit for bit by the signal.
#[test]
fn signal_is_the_reference_bilinear_in_face_interiors() {
    if fixtures::shared_fixtures("compares with the reference library's filter results").is_none() {
        return;
    }
    let files = fixtures::ptex_files(&[".filter.json", ".filter_premult.json"]);
    let (mut checked, mut exact) = (0, 0);
    for path in &files {
        let reference: Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        if reference["meshtype"] != "quad" {
            continue;
        }
        let premultiply = reference["premultiply"].as_bool().unwrap_or(false);
        let ptx = path.with_file_name(reference["file"].as_str().unwrap());
        let tex = PtexReader::open_with(&ptx, ptex::ReadOptions { premultiply }).unwrap();
        let sig = AssetSignal::new(&tex);
        for s in reference["samples"].as_array().unwrap() {
            let f = |k: &str| s[k].as_f64().unwrap() as f32;
            let zero = ["uw1", "vw1", "uw2", "vw2", "blur"]
                .iter()
                .all(|k| f(k) == 0.0);
            if s["filter"] != "bilinear" || s["noedgeblend"] == true || !zero || s["firstchan"] != 0
            {
                continue;
            }
            let face = s["face"].as_u64().unwrap() as usize;
            let res = tex.face_infos()[face].res;
            let (u, v) = (f("u"), f("v"));
            let (hu, hv) = (0.5 / res.u() as f32, 0.5 / res.v() as f32);
            if !(u > hu && u < 1.0 - hu && v > hv && v < 1.0 - hv) {
                continue;
            }
            let want: Vec<f32> = s["result"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect();
            let mut got = vec![0.0; want.len()];
            sig.eval(face, u, v, &mut got).unwrap();
            checked += 1;
            if got
                .iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            {
                exact += 1;
            }
        }
    }
    println!("{checked} interior width-0 bilinear samples, {exact} bit-exact");
    assert!(checked > 50);
    assert_eq!(checked, exact);
}

/// Hostile queries on every readable fixture (incl. the meshtype-flipped OpenUSD files):
/// NaN/inf/huge coordinates and widths, out-of-range faces and channels, every filter type.
/// Nothing may panic; out-of-range faces write nothing.
#[test]
fn no_query_panics() {
    if fixtures::shared_fixtures("queries every reference fixture").is_none() {
        return;
    }
    let ptxs = fixtures::ptex_files(&[".ptx"]);
    let vals = [
        f32::NAN,
        f32::INFINITY,
        -f32::INFINITY,
        -1e30,
        -3.0,
        -1.0,
        -0.5,
        -1e-30,
        0.0,
        1e-40,
        0.3,
        1.0,
        1.5,
        2.0,
        7.0,
        1e30,
    ];
    let kinds = [
        FilterType::Point,
        FilterType::Bilinear,
        FilterType::Box,
        FilterType::Gaussian,
        FilterType::Bicubic,
        FilterType::Mitchell,
    ];
    let mut opened = 0;
    for p in &ptxs {
        let Ok(tex) = PtexReader::open(p) else {
            continue;
        };
        opened += 1;
        let nf = tex.nfaces();
        let faces = [0, nf / 2, nf.saturating_sub(1), nf, usize::MAX];
        let sig = AssetSignal::new(&tex);
        for (ki, &filter) in kinds.iter().enumerate() {
            for lerp in [false, true] {
                let opts = FilterOptions {
                    filter,
                    lerp,
                    sharpness: vals[ki * 2 % vals.len()],
                    noedgeblend: ki % 2 == 1,
                };
                let f = PtexFilter::new(&tex, opts);
                let mut out = [0.0f32; 8];
                for (i, &face) in faces.iter().enumerate() {
                    for (j, &u) in vals.iter().enumerate() {
                        let v = vals[(j * 7 + i) % vals.len()];
                        let w = vals[(j * 3 + ki) % vals.len()];
                        let r = f.eval(&mut out, i % 3, 8, face, u, v, w, 0.0, 0.0, w, 1.0, 0.0);
                        if face >= nf {
                            assert_eq!(r.ok(), Some(0), "{}: face {face}", p.display());
                        }
                        let _ = f.eval(&mut out, 0, 3, face, 0.5, 0.5, w, w, w, -w, w, w);
                        let _ = sig.eval(face, u, v, &mut out);
                    }
                }
            }
        }
    }
    assert!(opened >= 20, "only {opened} fixtures opened");
}
