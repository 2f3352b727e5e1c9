//! Converting within a memory budget (`--memory`, `Settings::memory`): faces left in the
//! .ptx and read through a bounded cache, the corner-sampled level 0 read back from the
//! staged file or made again after the boundary agreement. None of it may change a byte of
//! the output, and the texels held at once must not grow with the face count.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ptex::format::Res;
use ptexpack::encode::{self, LevelSink, TextureArray};
use ptexpack::input::faceset::{FaceSet, Residency};
use ptexpack::output::OutputError;
use ptexpack::{Runtime, Settings};
use testkit::Scratch;

use crate::common::{self, write_baked, write_mixed_grid};

/// Every file of a directory tree, by relative path.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).expect("below dir").to_path_buf();
                out.insert(rel, std::fs::read(&p).expect("read"));
            }
        }
    }
    out
}

fn settings(mesh: Option<PathBuf>, ptx: &Path, out: PathBuf, memory: u64) -> Settings {
    let mut s = Settings::new(mesh, ptx.to_path_buf(), out);
    s.runtimes = Runtime::per_face();
    s.memory = memory;
    s
}

/// Converts `ptx` with every runtime at the default budget and with none (every face left in
/// the file behind a cache of 0 bytes, level 0 read back), and compares the two trees.
fn same_bytes_without_memory(dir: &Path, tag: &str, mesh: Option<PathBuf>, ptx: &Path) {
    let s = settings(mesh.clone(), ptx, dir.join("unused"), 0);
    same_tree_without_memory(dir, tag, &s, 5);
    // And the budget did send the faces to the file.
    let set = FaceSet::load_with(mesh.as_deref(), ptx, Residency::of_budget(0)).expect("load");
    let (_, reads) = set.cache_stats().expect("faces left in the file");
    assert_eq!(reads, 0, "{tag}: loading reads nothing through the cache");
}

/// A 3 × 2 grid of faces at mixed resolutions (1:1 up to 8:1 and non-square).
fn mixed_asset(dir: &Path) -> PathBuf {
    let mesh = ptexpack::input::synth::grid_mesh(6).expect("3 x 2 grid");
    let res = [
        Res::new(5, 5),
        Res::new(2, 2),
        Res::new(4, 1),
        Res::new(0, 3),
        Res::new(3, 3),
        Res::new(5, 2),
    ];
    write_baked(dir, &mesh, &res, &|_, _, p| {
        [
            0.5 + 0.4 * (3.0 * p[0]).sin(),
            0.5 + 0.4 * (2.0 * p[1]).cos(),
            0.3 + 0.1 * p[0] * p[1],
        ]
    })
}

#[test]
fn no_memory_budget_writes_the_same_bytes() {
    let dir = Scratch::new("memory-bytes");
    let grid = dir.0.join("grid.ptx");
    ptexpack::input::synth::write_grid_asset(&grid, 40, 32).expect("grid asset");
    same_bytes_without_memory(&dir.0, "grid", None, &grid);
    let mixed_dir = dir.0.join("mixed");
    std::fs::create_dir_all(&mixed_dir).expect("dir");
    let mixed = mixed_asset(&mixed_dir);
    same_bytes_without_memory(&dir.0, "mixed", None, &mixed);
    let Some(_) = common::shared_fixtures("budgeted conversions of the reference fixtures") else {
        return;
    };
    let gen = common::shared().join("ptex/generated");
    // Real alpha (separate coverage), subfaces and constant faces, a float source.
    for name in [
        "cube_rgba_f16",
        "house_subfaces_rgb8",
        "grid5_const_tiled_rgb8",
    ] {
        same_bytes_without_memory(&dir.0, name, None, &gen.join(format!("{name}.ptx")));
    }
    let teapot = common::shared().join("ptex/disney/teapot");
    same_bytes_without_memory(
        &dir.0,
        "teapot",
        Some(teapot.join("teapot.obj")),
        &teapot.join("teapot.ptx"),
    );
}

/// Collects what is put, per (array, level); reads back only when `readable`.
struct Collect {
    readable: bool,
    levels: Mutex<BTreeMap<(usize, usize), Vec<u8>>>,
    sizes: Vec<Vec<usize>>,
}

impl LevelSink for Collect {
    fn open(&mut self, arrays: &[TextureArray]) -> Result<(), OutputError> {
        self.sizes = arrays
            .iter()
            .map(|a| (0..a.levels.len()).map(|l| a.level_len(l)).collect())
            .collect();
        Ok(())
    }
    fn put(
        &self,
        array: usize,
        level: usize,
        offset: u64,
        bytes: &[u8],
    ) -> Result<(), OutputError> {
        let mut m = self.levels.lock().expect("lock");
        let v = m
            .entry((array, level))
            .or_insert_with(|| vec![0; self.sizes[array][level]]);
        v[offset as usize..offset as usize + bytes.len()].copy_from_slice(bytes);
        Ok(())
    }
    fn can_read(&self) -> bool {
        self.readable
    }
    fn get(
        &self,
        array: usize,
        level: usize,
        offset: u64,
        buf: &mut [u8],
    ) -> Result<(), OutputError> {
        let m = self.levels.lock().expect("lock");
        let v = &m[&(array, level)];
        buf.copy_from_slice(&v[offset as usize..offset as usize + buf.len()]);
        Ok(())
    }
}

#[test]
fn level_0_read_back_or_made_again_equals_level_0_kept() {
    let dir = Scratch::new("memory-level0");
    let ptx = mixed_asset(&dir.0);
    let s = settings(
        None,
        &ptx,
        dir.0.join("unused"),
        ptexpack::settings::DEFAULT_MEMORY,
    );
    let kept = ptexpack::convert::prepare(&s).expect("prepare");
    for readable in [true, false] {
        let mut s0 = s.clone();
        s0.memory = 0;
        let set = FaceSet::load_with(None, &ptx, Residency::of_budget(0)).expect("load");
        let mut sink = Collect {
            readable,
            levels: Mutex::new(BTreeMap::new()),
            sizes: Vec::new(),
        };
        let enc =
            encode::encode_streamed(&set, &kept.plan, &s0, &|| {}, &mut sink).expect("encode");
        let got = sink.levels.into_inner().expect("lock");
        let mut compared = 0;
        for (i, a) in enc.arrays.iter().enumerate() {
            let want = &kept.encoded.arrays[i];
            assert_eq!(a.name, want.name);
            for (l, w) in want.levels.iter().enumerate() {
                let g = if a.streamed {
                    &got[&(i, l)]
                } else {
                    &a.levels[l]
                };
                assert!(g == w, "{} level {l} (read back: {readable})", a.name);
                compared += 1;
            }
        }
        assert!(compared > 20, "{compared} levels");
    }
}

#[test]
fn the_texels_held_do_not_grow_with_the_face_count() {
    let dir = Scratch::new("memory-working-set");
    let cache = 64 << 10;
    let mut peaks = Vec::new();
    for faces in [256, 1024] {
        let ptx = dir.0.join(format!("grid{faces}.ptx"));
        ptexpack::input::synth::write_grid_asset(&ptx, faces, 16).expect("grid asset");
        let residency = Residency { texels: 0, cache };
        let set = FaceSet::load_with(None, &ptx, residency).expect("load");
        let mut s = settings(None, &ptx, dir.0.join("unused"), 0);
        s.runtimes = vec![Runtime::Discard, Runtime::Traverse, Runtime::Bordered];
        let plan = ptexpack::plan::Plan::new(&set, &s, None).expect("plan");
        let mut sink = Collect {
            readable: true,
            levels: Mutex::new(BTreeMap::new()),
            sizes: Vec::new(),
        };
        encode::encode_streamed(&set, &plan, &s, &|| {}, &mut sink).expect("encode");
        let (peak, reads) = set.cache_stats().expect("faces in the file");
        let decoded = faces * 16 * 16 * 3;
        eprintln!(
            "{faces} faces ({decoded} bytes decoded): cache peak {peak} bytes, {reads} reads"
        );
        assert!(peak <= cache as usize, "{faces}: peak {peak}");
        // Every face was read, and the cache was in the way of holding them all.
        assert!(reads >= faces as u64 && decoded > 2 * cache as usize);
        peaks.push(peak);
    }
    // At most one face's worth apart (which faces happen to be cached at the peak).
    assert!(peaks[1] <= peaks[0] + 16 * 16 * 3, "{peaks:?}");
}

/// Over the budget a face's constant test is settled from its stored reduction, so a bad
/// level-0 block is not decoded at load: it must still fail the conversion, naming the face,
/// with nothing written — as it does when the faces stay in memory (decoded at load).
#[test]
fn a_bad_block_left_in_the_file_fails_the_conversion_naming_the_face() {
    let dir = Scratch::new("memory-bad-block");
    let ptx = dir.0.join("grid.ptx");
    ptexpack::input::synth::write_grid_asset(&ptx, 40, 32).expect("grid asset");
    let mut bytes = std::fs::read(&ptx).expect("read");
    let r = ptex::read::PtexReader::open(&ptx).expect("open");
    let h = r.header();
    let level0 = ptex::format::HEADER_SIZE as u64
        + h.extheadersize as u64
        + h.faceinfosize as u64
        + h.constdatasize as u64
        + h.levelinfosize as u64;
    let l0 = r.level_infos()[0];
    let (start, end) = (
        level0 + l0.levelheadersize as u64,
        level0 + l0.leveldatasize,
    );
    drop(r);
    // Sixteen bytes in the middle of level 0's face blocks (the reductions stay sound).
    let mid = ((start + end) / 2) as usize;
    for b in &mut bytes[mid..mid + 16] {
        *b ^= 0x5a;
    }
    std::fs::write(&ptx, &bytes).expect("write");
    for memory in [ptexpack::settings::DEFAULT_MEMORY, 0] {
        let out = dir.0.join(format!("out-{memory}"));
        let mut s = settings(None, &ptx, out.clone(), memory);
        s.runtimes = vec![Runtime::Banded];
        let e = ptexpack::convert(&s).expect_err("a bad block converts");
        let msg = format!("{e}");
        assert!(
            msg.contains("grid.ptx") && msg.contains("face"),
            "memory {memory}: {msg}"
        );
        assert!(
            !out.exists(),
            "memory {memory}: {} was written",
            out.display()
        );
    }
}

/// Converts with `s` at the default budget and with none, and asserts the two trees equal
/// (and hold more than `min_files` files).
fn same_tree_without_memory(dir: &Path, tag: &str, s: &Settings, min_files: usize) {
    let a = dir.join(format!("{tag}-default"));
    let b = dir.join(format!("{tag}-none"));
    let mut s = s.clone();
    s.memory = ptexpack::settings::DEFAULT_MEMORY;
    s.out_dir = a.clone();
    ptexpack::convert(&s).unwrap_or_else(|e| panic!("{tag}: {e}"));
    s.memory = 0;
    s.out_dir = b.clone();
    ptexpack::convert(&s).unwrap_or_else(|e| panic!("{tag}: {e}"));
    let (ta, tb) = (tree(&a), tree(&b));
    assert!(ta.len() > min_files, "{tag}: {} files", ta.len());
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "{tag}"
    );
    for (k, v) in &ta {
        assert!(v == &tb[k], "{tag}: {} differs without memory", k.display());
    }
}

/// Resolutions (log2) of the 3 × 2 grid the compression test converts ([`write_mixed_grid`]):
/// mixed, two of them (4 × 1 and 1 × 8) too small to compress.
const SMALL_RES: [(i8, i8); 6] = [(5, 5), (2, 0), (4, 4), (0, 3), (3, 3), (5, 2)];

/// Block compression within the budget compresses the arrays held in memory; over it (here
/// no budget at all) the arrays stream to scratch files and are read back a run of layers at
/// a time to be compressed. Both must write the same bytes: BC7, BC1 and BC5 with the
/// boundary agreement (the 4 × 1 and 1 × 8 classes stay uncompressed, so the agreement reads
/// their level 0 back), BC4 one-arrays of a source with alpha, zstd over the blocks,
/// and the naive pages and the band texture, compressed or not, held in memory either way.
#[test]
fn compression_over_the_budget_writes_the_same_bytes() {
    use ptexpack::settings::{BcQuality, Compression};
    let dir = Scratch::new("memory-bc");
    let mixed = write_mixed_grid(&dir.0, 3, SMALL_RES);
    let grey = write_mixed_grid(&dir.0, 1, SMALL_RES);
    let alpha = dir.0.join("alpha.ptx");
    ptexpack::input::synth::write_mixed_asset(&alpha, 24).expect("mixed asset with alpha");
    let cases = [
        (
            "mixed-bc7",
            &mixed,
            Compression::Bc7,
            vec![Runtime::Discard, Runtime::Traverse, Runtime::Naive],
            None,
        ),
        (
            "mixed-bc1-banded",
            &mixed,
            Compression::Bc1,
            vec![Runtime::Banded, Runtime::Discard, Runtime::Bordered],
            None,
        ),
        (
            "grey-auto",
            &grey,
            Compression::Auto,
            vec![Runtime::Discard, Runtime::Traverse],
            None,
        ),
        (
            "alpha-auto-zstd",
            &alpha,
            Compression::Auto,
            Runtime::per_face(),
            Some(3),
        ),
    ];
    for (tag, ptx, mode, runtimes, zstd) in cases {
        let mut s = settings(None, ptx, dir.0.join("unused"), 0);
        s.runtimes = runtimes;
        s.compress = mode;
        s.bc_quality = BcQuality::VeryFast;
        s.zstd = zstd;
        same_tree_without_memory(&dir.0, tag, &s, 3);
    }
}
