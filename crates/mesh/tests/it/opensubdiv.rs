//! The 91 OpenSubdiv shapes against their INDEX.md table, parsed here as an independent
//! expectation: counts, boundary and non-manifold edges, extraordinary vertices, valences,
//! orientation, the notes' degenerate / non-manifold / unused vertex / component / genus /
//! volume figures; which meshes are refused; and the adjacency properties of the others.

use mesh::obj::load_obj;
use mesh::{MeshErrorKind, Topology};

use crate::common::{assert_adjacency_properties, fixtures, shared_fixtures};

/// Records a mismatch instead of stopping at the first one.
macro_rules! check_eq {
    ($errs:ident, $a:expr, $b:expr, $($fmt:tt)+) => {
        let (a, b) = (&$a, &$b);
        if a != b {
            $errs.push(format!("{}: ours {:?}, INDEX.md {:?}", format!($($fmt)+), a, b));
        }
    };
}
macro_rules! check {
    ($errs:ident, $c:expr, $($fmt:tt)+) => {
        if !$c {
            $errs.push(format!($($fmt)+));
        }
    };
}

#[derive(Debug)]
struct Row {
    file: String,
    v: usize,
    f: usize,
    q: usize,
    t: usize,
    o: usize,
    ngons: Vec<(usize, usize)>,
    bnd: usize,
    nm_over: usize,
    nm_same: usize,
    xord: usize,
    xord_bnd: usize,
    max_val: usize,
    repeated_half_edges: usize,
    notes: String,
}

fn num(s: &str) -> usize {
    s.trim()
        .parse()
        .unwrap_or_else(|_| panic!("not a number: {s:?}"))
}

/// The integer right before `suffix` in `notes` (e.g. "14 degenerate faces"), if present.
fn count_before(notes: &str, suffix: &str) -> Option<usize> {
    let at = notes.find(suffix)?;
    let head = notes[..at].trim_end();
    let start = head
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    head[start..].parse().ok()
}

/// The token right after `prefix` in `notes` (e.g. "vol +5.333"), if present.
fn token_after<'a>(notes: &'a str, prefix: &str) -> Option<&'a str> {
    let at = notes.find(prefix)? + prefix.len();
    notes[at..].split([',', ';', ']', ' ']).next()
}

fn parse_index() -> Vec<Row> {
    let text =
        std::fs::read_to_string(fixtures().join("meshes/opensubdiv/INDEX.md")).expect("INDEX.md");
    let mut rows = Vec::new();
    for line in text
        .lines()
        .filter(|l| l.starts_with("| ") && l.contains(".obj"))
    {
        let c: Vec<&str> = line.split('|').map(str::trim).collect();
        // c[0] is empty (leading '|').
        let file = c[1]
            .replace("**", "")
            .replace("(ACM)", "")
            .trim()
            .to_string();
        let (qto, ngon_text) = c[5].split_once(' ').unwrap_or((c[5], ""));
        let qto: Vec<usize> = qto.split('/').map(num).collect();
        let ngons = ngon_text
            .trim_matches(|ch| ch == '(' || ch == ')')
            .split(", ")
            .filter(|s| !s.is_empty())
            .map(|s| {
                let (n, k) = s.split_once("-gon x").expect("N-gon xK");
                (num(n), num(k))
            })
            .collect();
        let (nm_over, nm_same) = if c[7] == "0" {
            (0, 0)
        } else {
            let inner = c[7].split_once('(').expect("nm breakdown").1;
            (
                count_before(inner, " >2f").expect(">2f"),
                count_before(inner, " same-dir").expect("same-dir"),
            )
        };
        let xord = num(c[8].split(' ').next().unwrap());
        let xord_bnd = count_before(c[8], " bnd)").unwrap_or(0);
        let repeated_half_edges = if c[10] == "yes" {
            0
        } else {
            count_before(c[10], " repeated half-edges").expect("repeated half-edges")
        };
        rows.push(Row {
            file,
            v: num(c[3]),
            f: num(c[4]),
            q: qto[0],
            t: qto[1],
            o: qto[2],
            ngons,
            bnd: num(c[6]),
            nm_over,
            nm_same,
            xord,
            xord_bnd,
            max_val: num(c[9]),
            repeated_half_edges,
            notes: c[11].to_string(),
        });
    }
    rows
}

#[test]
fn opensubdiv_meshes_match_index() {
    if shared_fixtures("loads the OpenSubdiv meshes listed in their INDEX.md").is_none() {
        return;
    }
    let rows = parse_index();
    assert_eq!(rows.len(), 91);
    let dir = fixtures().join("meshes/opensubdiv");
    let (mut refused, mut repaired, mut accepted) = (0, 0, 0);
    let mut errs: Vec<String> = Vec::new();
    for r in &rows {
        let name = &r.file;
        let mesh = load_obj(dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
        let t = Topology::quad(&mesh);
        let a = match &t {
            Ok(t) => t.analysis.clone(),
            Err(_) => mesh::MeshAnalysis::new(&mesh),
        };
        let s = &a.stats;
        check_eq!(errs, (s.vertices, s.polygons), (r.v, r.f), "{name}: V, F");
        check_eq!(
            errs,
            (s.quads, s.triangles, s.others),
            (r.q, r.t, r.o),
            "{name}: q/t/o"
        );
        check_eq!(errs, s.ngon_sizes, r.ngons, "{name}: n-gon sizes");
        check_eq!(errs, s.boundary_edges, r.bnd, "{name}: bnd E");
        check_eq!(
            errs,
            (s.over_used_edges, s.same_direction_edges),
            (r.nm_over, r.nm_same),
            "{name}: nm E"
        );
        check_eq!(
            errs,
            (s.extraordinary_interior, s.extraordinary_boundary),
            (r.xord, r.xord_bnd),
            "{name}: xord"
        );
        check_eq!(errs, s.max_valence, r.max_val, "{name}: max val");
        check_eq!(
            errs,
            s.repeated_half_edges,
            r.repeated_half_edges,
            "{name}: orientation"
        );
        let n = &r.notes;
        check_eq!(
            errs,
            s.degenerate_polygons,
            count_before(n, " degenerate faces").unwrap_or(0),
            "{name}: degenerate"
        );
        check_eq!(
            errs,
            s.non_manifold_vertices,
            count_before(n, " non-manifold verts").unwrap_or(0),
            "{name}: nm verts"
        );
        check_eq!(
            errs,
            s.unused_vertices,
            count_before(n, " unused verts").unwrap_or(0),
            "{name}: unused verts"
        );
        check_eq!(
            errs,
            s.components,
            count_before(n, " components").unwrap_or(1),
            "{name}: components"
        );
        if let Some(g) = token_after(n, "genus ") {
            check_eq!(
                errs,
                s.boundary_edges,
                0,
                "{name}: genus given for an open mesh"
            );
            let genus = (2 * s.components as i64 - s.euler_characteristic) / 2;
            check_eq!(errs, genus, g.parse::<i64>().unwrap(), "{name}: genus");
        }
        if let Some(vol) = token_after(n, "vol ") {
            let want: f64 = vol.parse().unwrap();
            let decimals = vol.split_once('.').map_or(0, |(_, d)| d.len());
            let tol = 0.5 * 10f64.powi(-(decimals as i32)) + 1e-9;
            let close = (s.signed_volume - want).abs() <= tol;
            check!(errs, close, "{name}: volume {} vs {vol}", s.signed_volume);
        }
        let ptex_faces = r.q + r.ngons.iter().map(|(k, c)| k * c).sum::<usize>() + 3 * r.t;
        assert_eq!(s.ptex_faces, ptex_faces, "{name}: Ptex faces");

        if r.nm_over + r.nm_same > 0 {
            // Refused, naming the edges' vertices and the polygons that use them.
            let err = t.expect_err(name);
            let MeshErrorKind::NonManifoldEdges(edges) = &err.kind else {
                panic!("{name}: {err}")
            };
            assert_eq!(edges.len(), r.nm_over + r.nm_same, "{name}");
            for e in edges {
                assert!(e.polygons.len() >= 2, "{name}: {e}");
                for &p in &e.polygons {
                    let poly = mesh.polygon(p as usize);
                    let uses = (0..poly.len()).any(|i| {
                        let (x, y) = (poly[i], poly[(i + 1) % poly.len()]);
                        [x.min(y), x.max(y)]
                            == [
                                e.vertices[0].min(e.vertices[1]),
                                e.vertices[0].max(e.vertices[1]),
                            ]
                    });
                    assert!(uses, "{name}: polygon {p} does not use {e}");
                }
            }
            let msg = err.to_string();
            assert!(
                msg.contains(name.as_str()) && msg.contains("non-manifold edge"),
                "{msg}"
            );
            refused += 1;
        } else {
            let t = t.unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(t.faces.len(), ptex_faces, "{name}: Ptex faces");
            assert_eq!(
                t.kept_degenerate().len(),
                s.degenerate_polygons,
                "{name}: repairs"
            );
            if !t.kept_degenerate().is_empty() {
                repaired += 1;
            }
            assert_adjacency_properties(name, &t);
            accepted += 1;
        }
    }
    assert!(
        errs.is_empty(),
        "{} mismatches with INDEX.md:\n{}",
        errs.len(),
        errs.join("\n")
    );
    // fan, nonman_edge100, nonman_edges, val2_nonman are refused; the three quad poles are
    // kept with their collapsed edges reported.
    assert_eq!((refused, repaired, accepted), (4, 3, 87));
}
