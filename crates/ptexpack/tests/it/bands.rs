//! The banded runtime's edge functions (docs/output-format.md §7), read back from the written files the way
//! its shader reads them (bands.bin's packed edges, the band array's samples): two faces that
//! share an edge read the same function along it — bit-exact where they read the same sample,
//! continuous in between — at every level; at every vertex every edge reads the same value at
//! every level; and the functions are the asset's signal on the edge (`ptex::signal`, what the
//! verifier's reference renders). Edges and vertices are found here from the mesh (polygon
//! vertex lists and the subface rule), independently of the converter's link code.

#![allow(clippy::needless_range_loop)] // faces and corners by index: the records, points and chains are per face

use std::collections::HashMap;

use format::manifest::{band_edge, BandRecord};
use mesh::{self, Topology};
use ptex::read::PtexReader;
use ptex::signal::AssetSignal;
use ptexpack::convert::Converted;
use ptexpack::encode::{load, ArrayKind};
use ptexpack::settings::Runtime;

use crate::common::*;
use crate::continuity::{corner_points, Point};
use testkit::Scratch;

/// Chain parameter of each mode per own edge parameter t: (base, scale).
const MODES: [(f64, f64); 6] = [
    (0.0, 1.0),
    (1.0, -1.0),
    (0.0, 0.5),
    (0.5, 0.5),
    (0.5, -0.5),
    (1.0, -0.5),
];

struct Bands {
    records: Vec<BandRecord>,
    /// A 1×1 face's one texel (raw and decoded), what it reads on an edge without a band.
    own: Vec<Option<(Vec<u8>, [f32; 4])>>,
    /// The band array's samples (raw bytes, and decoded).
    raw: Vec<Vec<u8>>,
    px: Vec<[f32; 4]>,
}

impl Bands {
    fn of(c: &Converted) -> Self {
        let records = c
            .encoded
            .table("bands")
            .and_then(|t| t.records::<BandRecord>())
            .expect("a bands table");
        let a = c
            .encoded
            .arrays_of(ArrayKind::Band)
            .next()
            .expect("a band array");
        assert_eq!(
            (a.layers, a.levels.len()),
            (1, 1),
            "band: one layer, one level"
        );
        let b = a.format.bytes();
        let raw: Vec<Vec<u8>> = a.levels[0].chunks_exact(b).map(|x| x.to_vec()).collect();
        let px = raw.iter().map(|x| load(a.format, x)).collect();
        let own = records
            .iter()
            .map(|r| {
                ((r.ulog2, r.vlog2) == (0, 0)).then(|| {
                    let cell = c
                        .encoded
                        .arrays_of(ArrayKind::Cell)
                        .find(|x| x.class == Some(r.class))
                        .expect("the 1x1 class's cell array");
                    let b = cell.format.bytes();
                    let bytes = cell.levels[0][r.slice as usize * b..][..b].to_vec();
                    let v = load(cell.format, &bytes);
                    (bytes, v)
                })
            })
            .collect();
        Self {
            records,
            own,
            raw,
            px,
        }
    }

    /// Whether face f reads a band on edge e (mode 7: its own lookup is B there).
    fn reads(&self, f: usize, e: usize) -> bool {
        band_edge::unpack(self.records[f].edges[e]).2 != band_edge::NONE
    }

    /// (first index of level l, samples − 1 at level l, mode) of face f's edge e.
    fn chain(&self, f: usize, e: usize, l: u32) -> (usize, usize, usize) {
        let (first, log2n, mode) = band_edge::unpack(self.records[f].edges[e]);
        assert!(mode < 6, "face {f} edge {e}: mode {mode}");
        let n = 1u32 << log2n;
        let l = l.min(log2n);
        let off = 2 * n - 2 * (n >> l) + l;
        ((first + off) as usize, (n >> l) as usize, mode as usize)
    }

    /// Levels stored: log2 n of them (the last with a midpoint), one for n = 1.
    fn levels(&self, f: usize, e: usize) -> u32 {
        if !self.reads(f, e) {
            return 1;
        }
        band_edge::unpack(self.records[f].edges[e]).1.max(1)
    }

    /// Samples − 1 of level l of face f's edge e, or of (g, e2)'s where f reads no band.
    fn level_len(&self, f: usize, e: usize, g: usize, e2: usize, l: u32) -> usize {
        if self.reads(f, e) {
            self.chain(f, e, l).1
        } else if self.reads(g, e2) {
            self.chain(g, e2, l).1
        } else {
            1
        }
    }

    fn own(&self, f: usize, e: usize) -> &(Vec<u8>, [f32; 4]) {
        self.own[f]
            .as_ref()
            .unwrap_or_else(|| panic!("face {f} edge {e} reads no band but is not 1x1"))
    }

    /// The sample index face f's edge e reads at own parameter t on level l, when t falls on
    /// a sample; else the two samples and the weight of the second.
    fn lookup(&self, f: usize, e: usize, t: f64, l: u32) -> (usize, usize, f64) {
        let (first, n, mode) = self.chain(f, e, l);
        let (base, scale) = MODES[mode];
        let x = (base + scale * t.clamp(0.0, 1.0)) * n as f64;
        let i = (x.floor() as usize).min(n - 1);
        (first + i, first + i + 1, x - i as f64)
    }

    fn value(&self, f: usize, e: usize, t: f64, l: u32) -> [f64; 4] {
        if !self.reads(f, e) {
            return self.own(f, e).1.map(|x| x as f64);
        }
        let (a, b, w) = self.lookup(f, e, t, l);
        [0, 1, 2, 3].map(|q| self.px[a][q] as f64 * (1.0 - w) + self.px[b][q] as f64 * w)
    }

    /// The raw sample at own parameter t, which must fall on a sample.
    fn raw_at(&self, f: usize, e: usize, t: f64, l: u32) -> &[u8] {
        if !self.reads(f, e) {
            return &self.own(f, e).0;
        }
        let (a, b, w) = self.lookup(f, e, t, l);
        if w < 1e-9 {
            &self.raw[a]
        } else {
            assert!((w - 1.0).abs() < 1e-9, "t = {t} is not on a sample (w {w})");
            &self.raw[b]
        }
    }
}

#[derive(Default, Debug)]
struct Stats {
    pieces: usize,
    samples_identical: usize,
    max_between: f64,
    vertex_checks: usize,
}

/// Checks continuity along every shared edge (full edges, and the halves a quad shares with
/// two subfaces) and at every vertex, at every level.
fn check_continuity(c: &Converted, mesh_path: &std::path::Path) -> Stats {
    let bands = Bands::of(c);
    let m = mesh::load(mesh_path).unwrap();
    let topo = Topology::quad(&m).unwrap();
    let points = corner_points(&m, &topo);
    let n = points.len();
    assert_eq!(bands.records.len(), n);
    let mut st = Stats::default();
    // Every face edge by its end points; a midpoint of a polygon edge splits it in halves.
    let mut by_ends: HashMap<(Point, Point), Vec<(usize, usize)>> = HashMap::new();
    for f in 0..n {
        for e in 0..4 {
            by_ends
                .entry((points[f][e], points[f][(e + 1) % 4]))
                .or_default()
                .push((f, e));
        }
    }
    // (f, e) over own [a, b] against (g, e2) over its whole edge, reversed.
    let mut piece = |f: usize, e: usize, a: f64, b: f64, g: usize, e2: usize| {
        st.pieces += 1;
        let levels = bands.levels(f, e).max(bands.levels(g, e2));
        for l in 0..levels {
            // Every sample position of the finer chain level (the chain is one: both read it).
            let nl = bands.level_len(f, e, g, e2, l);
            let steps = 4 * nl.max(1) * 2;
            for k in 0..=steps {
                let s = k as f64 / steps as f64; // g's parameter runs 1 → 0 along f's piece
                let tf = a + (b - a) * s;
                let tg = 1.0 - s;
                let (vf, vg) = (bands.value(f, e, tf, l), bands.value(g, e2, tg, l));
                for q in 0..4 {
                    let d = (vf[q] - vg[q]).abs();
                    st.max_between = st.max_between.max(d);
                    assert!(
                        d < 1e-5,
                        "face {f} edge {e} (t {tf}) vs face {g} edge {e2} (t {tg}), level {l}: \
                         {vf:?} vs {vg:?}"
                    );
                }
                if k % 8 == 0 {
                    // On a sample of this level from both sides: the same bytes.
                    let on = |f: usize, e: usize, t: f64| {
                        !bands.reads(f, e) || {
                            let (_, _, w) = bands.lookup(f, e, t, l);
                            w < 1e-9 || (w - 1.0).abs() < 1e-9
                        }
                    };
                    if on(f, e, tf) && on(g, e2, tg) {
                        assert_eq!(
                            bands.raw_at(f, e, tf, l),
                            bands.raw_at(g, e2, tg, l),
                            "face {f} edge {e} vs face {g} edge {e2} at t {tf}, level {l}"
                        );
                        st.samples_identical += 1;
                    }
                }
            }
        }
    };
    for f in 0..n {
        for e in 0..4 {
            let (p0, p1) = (points[f][e], points[f][(e + 1) % 4]);
            // The same edge, reversed.
            for &(g, e2) in by_ends.get(&(p1, p0)).into_iter().flatten() {
                if (f, e) < (g, e2) {
                    piece(f, e, 0.0, 1.0, g, e2);
                }
            }
            // A polygon edge p0 → p1 seen by two subfaces of the polygon across it.
            if let (Point::Vertex(a), Point::Vertex(b)) = (p0, p1) {
                let mid = Point::Midpoint(a.min(b), a.max(b));
                for &(g, e2) in by_ends.get(&(mid, p0)).into_iter().flatten() {
                    piece(f, e, 0.0, 0.5, g, e2);
                }
                for &(g, e2) in by_ends.get(&(p1, mid)).into_iter().flatten() {
                    piece(f, e, 0.5, 1.0, g, e2);
                }
            }
        }
    }
    // Vertices: corner c is edge c at t = 0 and edge c − 1 at t = 1; every edge at a point
    // reads the same bytes there at every level it may read (the faces at a vertex pick their
    // levels independently).
    let mut at: HashMap<Point, (Vec<u8>, (usize, usize))> = HashMap::new();
    for f in 0..n {
        for c in 0..4 {
            for (e, t) in [(c, 0.0), ((c + 3) % 4, 1.0)] {
                let a = bands.levels(f, e) as i32 - 1;
                for p in -16..=0 {
                    // Any level the lookup may read.
                    let l = (p + a).clamp(0, a) as u32;
                    let raw = bands.raw_at(f, e, t, l).to_vec();
                    st.vertex_checks += 1;
                    match at.get(&points[f][c]) {
                        Some((r, who)) => assert_eq!(
                            r, &raw,
                            "face {f} edge {e} at corner {c} ({:?}), level {l}, against face \
                             {} edge {}",
                            points[f][c], who.0, who.1
                        ),
                        None => {
                            at.insert(points[f][c], (raw, (f, e)));
                        }
                    }
                }
            }
        }
    }
    st
}

fn banded(mesh: std::path::PathBuf, ptx: std::path::PathBuf, max_res: Option<u32>) -> Converted {
    let mut s = settings(Some(mesh), ptx, &[Runtime::Banded]);
    s.max_res = max_res;
    run(&s)
}

#[test]
fn the_example_cube_is_continuous_at_every_edge_vertex_and_level() {
    let (mesh, ptx) = (
        testkit::fixtures::example("cube.obj"),
        testkit::fixtures::example("cube.ptx"),
    );
    let c = banded(mesh.clone(), ptx, None);
    let st = check_continuity(&c, &mesh);
    eprintln!("example cube: {st:?}");
    assert_eq!(st.pieces, 12);
    assert!(st.samples_identical > 0 && st.vertex_checks > 0);
}

#[test]
fn fixtures_with_subfaces_and_budgets_are_continuous() {
    if shared_fixtures("converts the reference-library fixtures for the banded runtime").is_none() {
        return;
    }
    for (mesh, ptx, max_res) in [
        ("house.obj", "house_subfaces_rgb8.ptx", None),
        ("house.obj", "house_subfaces_rgb8.ptx", Some(4)),
        ("pyramid.obj", "pyramid_subfaces_rgb8.ptx", None),
        ("grid5.obj", "grid5_const_tiled_rgb8.ptx", Some(64)),
        ("cube.obj", "cube_rgba_f16.ptx", None),
    ] {
        let c = banded(generated(mesh), generated(ptx), max_res);
        let st = check_continuity(&c, &generated(mesh));
        eprintln!("{ptx} max-res {max_res:?}: {st:?}");
        assert!(st.pieces > 0 && st.vertex_checks > 0);
    }
}

/// The chains hold the asset's signal on its edges: at every level-0 sample, the reference
/// renderer's signal at that edge point, to the storage precision — except within half a texel
/// of the coarser side of a vertex, where the reference tapers towards the vertex's mean value
/// (the same taper here, but the vertex means differ by the corner rule: the reference filter
/// reads the diagonal face at valence 4, the converter extrapolates its ghosts).
fn check_signal(c: &Converted, ptx: &std::path::Path) -> (usize, f64, f64) {
    let bands = Bands::of(c);
    let r = PtexReader::open(ptx).unwrap();
    let sig = AssetSignal::new(&r);
    let nch = r.info().nchannels.min(3);
    let (mut checked, mut max_mid, mut max_near) = (0usize, 0f64, 0f64);
    for (f, face) in c.set.faces.iter().enumerate() {
        for e in 0..4 {
            if !bands.reads(f, e) {
                continue;
            }
            let (_, n, mode) = bands.chain(f, e, 0);
            let (base, scale) = MODES[mode];
            let along = if e % 2 == 0 {
                face.info.res.u()
            } else {
                face.info.res.v()
            } as f64;
            let other = usize::try_from(face.info.adjfaces[e])
                .ok()
                .map_or(along, |g| {
                    let gi = &c.set.faces[g].info;
                    let ge = face.info.adjedge(e);
                    (if ge % 2 == 0 { gi.res.u() } else { gi.res.v() }) as f64
                });
            // Vertices at the ends, and at the midpoint where subfaces meet a quad.
            let taper = 0.5 / along.min(other);
            for k in 0..=n {
                let cpar = k as f64 / n as f64;
                let t = (cpar - base) / scale;
                if !(-1e-9..=1.0 + 1e-9).contains(&t) {
                    continue;
                }
                let (u, v) = match e {
                    0 => (t, 0.0),
                    1 => (1.0, t),
                    2 => (1.0 - t, 1.0),
                    _ => (0.0, 1.0 - t),
                };
                let mut want = [0f32; 4];
                sig.eval(f, u as f32, v as f32, &mut want[..nch]).unwrap();
                let got = bands.value(f, e, t, 0);
                let d = (0..nch)
                    .map(|q| (got[q] - want[q] as f64).abs())
                    .fold(0.0, f64::max);
                let near = [0.0, 0.5, 1.0].iter().any(|x| (t - x).abs() < taper + 1e-9);
                if near {
                    max_near = max_near.max(d);
                } else {
                    max_mid = max_mid.max(d);
                }
                checked += 1;
            }
        }
    }
    (checked, max_mid, max_near)
}

#[test]
fn the_chains_hold_the_assets_signal_on_its_edges() {
    let ptx = testkit::fixtures::example("cube.ptx");
    let c = banded(testkit::fixtures::example("cube.obj"), ptx.clone(), None);
    let (n, mid, near) = check_signal(&c, &ptx);
    eprintln!(
        "example cube: {n} samples, max |B - signal| {mid:.2e} away from vertices, {near:.2e} near"
    );
    // 8-bit storage: half a step; and the reference reads a finer neighbour through the
    // reader's reductions, rounded to 8 bits at each level, where the converter averages the
    // source texels in f32: up to another step where resolutions differ.
    assert!(mid <= 1.5 / 255.0, "{mid}");
    assert!(near <= 0.05, "{near}");
}

/// The edge functions do not depend on the other runtimes asked for. Banded alone builds each
/// face's ghost cells one ring deep (all its edge functions read), banded beside discard and
/// bordered two rings deep (their kernels read both); the band array and the bands table must
/// be the same bytes either way. The inputs: the mixed asset (faces of 16 texels beside faces
/// of 256), the same capped to one texel a face (`--max-res 1`: every outer ring lies beyond
/// its neighbour, an edge the kernels then treat as a border), and the long strips (a face
/// 64 × 1 beside one 1 × 64).
#[test]
fn the_edge_functions_do_not_depend_on_the_other_runtimes() {
    let dir = Scratch::new("bands-beside");
    let mixed = dir.0.join("mixed.ptx");
    ptexpack::input::synth::write_mixed_asset(&mixed, 256).expect("the mixed asset");
    let strips = dir.0.join("strips.ptx");
    ptexpack::input::synth::write_strip_asset(&strips, 6).expect("the strips");
    for (ptx, max_res) in [(&mixed, None), (&mixed, Some(1)), (&strips, None)] {
        let with = |runtimes: &[Runtime]| {
            let mut s = settings(None, ptx.clone(), runtimes);
            s.max_res = max_res;
            run(&s)
        };
        let alone = with(&[Runtime::Banded]);
        let beside = with(&[Runtime::Banded, Runtime::Discard, Runtime::Bordered]);
        let what = format!("{} max-res {max_res:?}", ptx.display());
        if ptx == &strips || max_res.is_some() {
            let thin = Bands::of(&alone)
                .records
                .iter()
                .filter(|r| r.ulog2 == 0 || r.vlog2 == 0)
                .count();
            assert!(thin > 0, "{what}: faces one texel deep");
        }
        let band = |c: &Converted| {
            let a = c
                .encoded
                .arrays_of(ArrayKind::Band)
                .next()
                .expect("a band array");
            (a.width, a.height, a.levels.clone())
        };
        assert!(band(&alone) == band(&beside), "{what}: band array differs");
        let table = |c: &Converted| {
            c.encoded
                .table("bands")
                .expect("a bands table")
                .bytes
                .clone()
        };
        assert_eq!(table(&alone), table(&beside), "{what}: bands table differs");
    }
}
