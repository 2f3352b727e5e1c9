//! Fuzz-style robustness of the reader with a fixed seed: truncations and byte flips of real
//! fixtures (anywhere, and concentrated in the headers and face info) must never panic, and
//! the memory a case allocates must stay within a small multiple of the file size. A counting
//! global allocator (per thread, so parallel tests do not disturb each other) measures it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::io::{Read, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};

use ptex::format::{FaceInfo, Header, MeshType, Res, FACE_INFO_SIZE, HEADER_SIZE};
use ptex::{FaceData, PtexReader, ReadOptions};

struct Counting;

thread_local! {
    static CUR: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn track(d: isize) {
    let _ = CUR.try_with(|c| {
        let v = c.get() + d;
        c.set(v);
        let _ = PEAK.try_with(|p| {
            if v > p.get() {
                p.set(v)
            }
        });
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            track(l.size() as isize);
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(l) };
        if !p.is_null() {
            track(l.size() as isize);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        track(-(l.size() as isize));
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            track(new as isize - l.size() as isize);
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Bytes allocated at the peak of `f` beyond what was live when it started (this thread).
fn peak_of(f: impl FnOnce()) -> usize {
    let base = CUR.with(|c| c.get());
    PEAK.with(|p| p.set(base));
    f();
    (PEAK.with(|p| p.get()) - base).max(0) as usize
}

use testkit::fixtures;

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Every resolution the dumps ask for: full res, isotropic reductions, and one step in u or v.
fn resolutions(fi: &FaceInfo, mesh: MeshType) -> Vec<Res> {
    let r = fi.res;
    let mut v = vec![r];
    for k in 1..=r.ulog2.min(r.vlog2).max(0) {
        v.push(Res::new(r.ulog2 - k, r.vlog2 - k));
    }
    if mesh == MeshType::Quad {
        if r.ulog2 > 0 {
            v.push(Res::new(r.ulog2 - 1, r.vlog2));
        }
        if r.vlog2 > 0 {
            v.push(Res::new(r.ulog2, r.vlog2 - 1));
        }
    }
    v
}

/// Opens and reads everything through the compact API; returns whether it opened.
fn exercise(bytes: Vec<u8>, premultiply: bool) -> bool {
    let Ok(r) = PtexReader::from_bytes("fuzz.ptx", bytes, ReadOptions { premultiply }) else {
        return false;
    };
    let ps = r.pixel_size();
    let mesh = r.info().mesh_type;
    let _ = r.meta().len();
    for f in 0..r.nfaces() {
        let fi = r.face_infos()[f];
        let _ = r.face_storage(f);
        let _ = r.constant_value(f);
        for res in resolutions(&fi, mesh) {
            if let Ok(d) = r.face_data_at(f, res) {
                assert_eq!(d.res(), res);
                // Expand only what is small: a constant face may legally claim 32768².
                if !d.is_constant() || res.size() * ps <= 1 << 16 {
                    assert_eq!(d.to_vec(ps).len(), res.size() * ps);
                }
            }
        }
    }
    true
}

/// Where the headers, face info, constant data, level info and level headers end.
fn header_region(bytes: &[u8]) -> usize {
    let mut h = [0u8; HEADER_SIZE];
    h.copy_from_slice(&bytes[..HEADER_SIZE]);
    let h = Header::decode(&h);
    let mut end = HEADER_SIZE as u64
        + h.extheadersize as u64
        + h.faceinfosize as u64
        + h.constdatasize as u64
        + h.levelinfosize as u64;
    // The first level's face data header too.
    if let Some(b) = bytes.get(end as usize + 8..end as usize + 12) {
        end += u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64;
    }
    (end as usize).min(bytes.len())
}

#[derive(Default)]
struct Stats {
    original_peak: usize,
    cases: usize,
    opened: usize,
    worst_ratio: f64,
    worst_case: String,
}

const ALLOWED_FACTOR: usize = 64;
const ALLOWED_SLACK: usize = 1 << 20;

fn run(name: &str, orig: &[u8], case: String, bytes: Vec<u8>, premult: bool, st: &mut Stats) {
    let mut opened = false;
    let peak = peak_of(|| {
        let res = catch_unwind(AssertUnwindSafe(|| exercise(bytes, premult)));
        match res {
            Ok(o) => opened = o,
            Err(_) => panic!("{name}: panic in case {case}"),
        }
    });
    if st.cases == 0 {
        st.original_peak = peak;
    }
    st.cases += 1;
    st.opened += opened as usize;
    let ratio = peak as f64 / orig.len() as f64;
    if ratio > st.worst_ratio {
        st.worst_ratio = ratio;
        st.worst_case = format!("{case} ({peak} bytes)");
    }
    assert!(
        peak <= ALLOWED_FACTOR * orig.len() + ALLOWED_SLACK,
        "{name}: case {case} allocated {peak} bytes at its peak for a {}-byte file",
        orig.len()
    );
    // And never much more than reading the intact file needs.
    assert!(
        peak <= 2 * st.original_peak + (256 << 10),
        "{name}: case {case} allocated {peak} bytes at its peak, the intact file {}",
        st.original_peak
    );
}

fn fuzz_file(rel: &str, seed: u64) -> Stats {
    let orig = std::fs::read(fixtures::ptex_dir().join(rel)).unwrap();
    let mut rng = Rng(seed);
    let mut st = Stats::default();
    let n = orig.len();
    // The unmodified file reads (sanity for the harness itself).
    run(rel, &orig, "original".into(), orig.clone(), false, &mut st);
    assert_eq!(st.opened, 1, "{rel} does not open");
    for k in 0..200 {
        let len = if k < 70 {
            rng.below(200.min(n))
        } else {
            rng.below(n)
        };
        run(
            rel,
            &orig,
            format!("truncate to {len}"),
            orig[..len].to_vec(),
            k % 2 == 1,
            &mut st,
        );
    }
    let hdr = header_region(&orig);
    for k in 0..500 {
        let mut b = orig.clone();
        let nflip = 1 + rng.below(8);
        let mut desc = Vec::new();
        for _ in 0..nflip {
            // Half the cases hit the headers / face info / level headers.
            let at = if k % 2 == 0 {
                rng.below(hdr)
            } else {
                rng.below(n)
            };
            let x = 1 + rng.below(255) as u8;
            b[at] ^= x;
            desc.push(format!("{at}^{x:#04x}"));
        }
        run(
            rel,
            &orig,
            format!("flip {}", desc.join(",")),
            b,
            k % 3 == 0,
            &mut st,
        );
    }
    st
}

#[test]
fn truncated_and_corrupted_files_never_panic_and_stay_bounded() {
    if fixtures::shared_fixtures("damages copies of reference fixtures").is_none() {
        return;
    }
    let files = [
        ("generated/cube_rgb8.ptx", 1),
        ("generated/cube_rgba_f16.ptx", 2),
        ("generated/grid5_edits_rgb8.ptx", 3),
        ("generated/icosphere_tri_rgb8.ptx", 4),
        ("generated/wtest_test_u16.ptx", 5),
        ("disney/triangle/triangle.ptx", 6),
        ("disney/envcube/envcube.ptx", 7),
    ];
    let mut total = 0;
    for (rel, seed) in files {
        let st = fuzz_file(rel, 0x9e37_79b9_7f4a_7c15 ^ seed);
        println!(
            "{rel}: {} cases, {} opened; peak reading the original {:.1}× file size, worst case {:.1}×: {}",
            st.cases,
            st.opened,
            st.original_peak as f64 / std::fs::metadata(fixtures::ptex_dir().join(rel)).unwrap().len() as f64,
            st.worst_ratio,
            st.worst_case
        );
        total += st.cases;
    }
    assert!(total >= 4000);
}

fn zlib(data: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

/// Rewrites a file's face info block (the only section before it is the header).
fn with_face_info(orig: &[u8], edit: impl FnOnce(&mut [FaceInfo])) -> Vec<u8> {
    let mut hb = [0u8; HEADER_SIZE];
    hb.copy_from_slice(&orig[..HEADER_SIZE]);
    let mut h = Header::decode(&hb);
    let fi_pos = HEADER_SIZE + h.extheadersize as usize;
    let fi_end = fi_pos + h.faceinfosize as usize;
    let mut raw = Vec::new();
    flate2::read::ZlibDecoder::new(&orig[fi_pos..fi_end])
        .read_to_end(&mut raw)
        .unwrap();
    let mut fis: Vec<FaceInfo> = raw
        .chunks_exact(FACE_INFO_SIZE)
        .map(|c| FaceInfo::decode(c.try_into().unwrap()))
        .collect();
    edit(&mut fis);
    let z = zlib(&fis.iter().flat_map(|f| f.encode()).collect::<Vec<u8>>());
    h.faceinfosize = z.len() as u32;
    let mut out = h.encode().to_vec();
    out.extend_from_slice(&orig[HEADER_SIZE..fi_pos]);
    out.extend_from_slice(&z);
    out.extend_from_slice(&orig[fi_end..]);
    out
}

/// A constant face claiming 32768×16384 stays one pixel until expanded on purpose.
#[test]
fn huge_constant_faces_stay_compact() {
    if fixtures::shared_fixtures("edits a reference cube").is_none() {
        return;
    }
    let orig = std::fs::read(fixtures::ptex_dir().join("generated/cube_rgb8_nomip.ptx")).unwrap();
    let file = with_face_info(&orig, |fis| {
        fis[0].res = Res::new(15, 14);
        fis[0].flags |= 1;
    });
    let len = file.len();
    let peak = peak_of(|| {
        let r = PtexReader::from_bytes("big.ptx", file, ReadOptions::default()).unwrap();
        for res in resolutions(&r.face_infos()[0], MeshType::Quad) {
            let d = r.face_data_at(0, res).unwrap();
            assert!(matches!(d, FaceData::Constant { .. }));
            assert_eq!(d.res(), res);
        }
    });
    assert!(peak < 64 * len + (1 << 20), "peak {peak}");

    // Beyond 2 GiB of texels a face is refused at open, naming the face.
    let file = with_face_info(&orig, |fis| {
        fis[2].res = Res::new(15, 15);
        fis[2].flags |= 1;
    });
    let e = PtexReader::from_bytes("big.ptx", file, ReadOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("face 2") && e.contains("2 GiB"), "{e}");

    // A non-constant face claiming that res cannot be fed by its small block.
    let file = with_face_info(&orig, |fis| fis[1].res = Res::new(15, 14));
    let r = PtexReader::from_bytes("big.ptx", file, ReadOptions::default()).unwrap();
    let peak = peak_of(|| {
        let e = r.face_data(1).unwrap_err().to_string();
        assert!(e.contains("face 1") && e.contains("cannot inflate"), "{e}");
    });
    assert!(peak < 1 << 20, "peak {peak}");
}

/// Adjacency, resolution and tile checks name the face and the problem.
#[test]
fn face_info_validation_names_the_face() {
    if fixtures::shared_fixtures("edits a reference cube").is_none() {
        return;
    }
    let orig = std::fs::read(fixtures::ptex_dir().join("generated/cube_rgb8.ptx")).unwrap();
    type Edit = fn(&mut [FaceInfo]);
    let cases: [(Edit, &str); 3] = [
        (
            |f| f[3].adjfaces[1] = 6,
            "face 3: adjacent face 6 across edge 1 out of range",
        ),
        (|f| f[4].adjfaces[0] = -7, "face 4: adjacent face -7"),
        (
            |f| f[5].res = Res::new(16, 1),
            "face 5: resolution log2 (16, 1) out of range",
        ),
    ];
    for (edit, needle) in cases {
        let file = with_face_info(&orig, edit);
        let e = PtexReader::from_bytes("x.ptx", file, ReadOptions::default())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains(needle), "{e:?} lacks {needle:?}");
        assert!(!e.contains('\n'));
    }
}
