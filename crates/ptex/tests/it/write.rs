//! Tests of the native .ptx writer without the reader: its output is parsed here with
//! format.rs's decoders and flate2, checked for structural consistency, and compared with
//! files written by the reference library (`../shared/fixtures/ptex/generated`): every
//! inflated block must be identical, only the deflate bytes may differ.

use std::io::Read;
use std::path::{Path, PathBuf};

use flate2::read::ZlibDecoder;
use ptex::format::{
    face_flags, BorderMode, DataType, EdgeFilterMode, Encoding, ExtHeader, FaceDataHeader,
    FaceInfo, Header, LevelInfo, MeshType, MetaDataType, MetaEntry, MetaValue, Res,
    EXT_HEADER_SIZE, FACE_INFO_SIZE, HEADER_SIZE, LEVEL_INFO_SIZE, MAGIC,
};
use ptex::utils::{decode_difference, half_to_f32, planar_to_interleaved, PixelFormat};
use ptex::write::{
    calc_tile_res, encode_ptex, encode_ptex_to, write_ptex, write_ptex_with, FaceInput, FaceTexels,
    TextureSpec, WriteOptions,
};

// ---------------------------------------------------------------------------------------------
// A strict minimal parser (test-only)

/// A block with the compression removed: what must match the reference exactly.
#[derive(Debug, Clone, PartialEq)]
enum Norm {
    /// FaceDataHeader 0: a constant face at level 0.
    Empty,
    Const(Vec<u8>),
    Zip {
        enc: u32,
        inflated: Vec<u8>,
    },
    Tiled {
        tileres: (i8, i8),
        tiles: Vec<Norm>,
    },
}

#[derive(Debug)]
struct LargeMetaRec {
    key: String,
    dtype: u8,
    datasize: u32,
    inflated: Vec<u8>,
}

#[derive(Debug)]
struct Parsed {
    header: Header,
    ext: ExtHeader,
    faceinfo_raw: Vec<u8>,
    infos: Vec<FaceInfo>,
    constdata: Vec<u8>,
    levels: Vec<LevelInfo>,
    /// Per level, per entry.
    blocks: Vec<Vec<Norm>>,
    small_meta_raw: Vec<u8>,
    large_meta: Vec<LargeMetaRec>,
    /// The 8 zero bytes after the small meta data were present (reference writers omit them
    /// when a file has no meta data, §2; ours must always write them).
    barrier: bool,
    file_len: usize,
}

/// Inflates exactly `data` (one complete stream, nothing left over) to `expect` bytes.
fn inflate(data: &[u8], expect: usize) -> Vec<u8> {
    let mut d = ZlibDecoder::new(data);
    let mut out = Vec::new();
    d.read_to_end(&mut out).expect("valid zlib stream");
    assert_eq!(d.total_in() as usize, data.len(), "zlib stream length");
    assert_eq!(out.len(), expect, "inflated size");
    out
}

fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}

fn parse_block_fdh(fdh: FaceDataHeader, data: &[u8], res: Res, ps: usize) -> Norm {
    assert_eq!(data.len(), fdh.blocksize() as usize);
    match fdh.encoding() {
        Encoding::Constant if fdh.0 == 0 => Norm::Empty,
        Encoding::Constant => {
            assert_eq!(data.len(), ps);
            Norm::Const(data.to_vec())
        }
        Encoding::Zipped | Encoding::DiffZipped => Norm::Zip {
            enc: fdh.0 >> 30,
            inflated: inflate(data, res.size() * ps),
        },
        Encoding::Tiled => {
            let tileres = Res::new(data[0] as i8, data[1] as i8);
            assert!(tileres.ulog2 <= res.ulog2 && tileres.vlog2 <= res.vlog2);
            let ntiles = 1usize << ((res.ulog2 - tileres.ulog2) + (res.vlog2 - tileres.vlog2));
            assert!(ntiles > 1, "tiled block with one tile");
            let ths = u32_at(data, 2) as usize;
            let th = inflate(&data[6..6 + ths], ntiles * 4);
            let mut pos = 6 + ths;
            let mut tiles = Vec::new();
            for t in 0..ntiles {
                let tfdh = FaceDataHeader(u32_at(&th, 4 * t));
                assert_ne!(tfdh.encoding(), Encoding::Tiled, "nested tiles");
                assert_ne!(tfdh.0, 0, "empty tile");
                let sz = tfdh.blocksize() as usize;
                tiles.push(parse_block_fdh(tfdh, &data[pos..pos + sz], tileres, ps));
                pos += sz;
            }
            assert_eq!(pos, data.len(), "tile sizes sum to the block size");
            Norm::Tiled {
                tileres: (tileres.ulog2, tileres.vlog2),
                tiles,
            }
        }
    }
}

/// Reduction order of §9.1 (stable sort, key desc; constant faces count as 1).
fn reduction_order(infos: &[FaceInfo]) -> Vec<usize> {
    let key = |f: &FaceInfo| {
        if f.is_constant() {
            1
        } else {
            f.res.ulog2.min(f.res.vlog2)
        }
    };
    let mut order: Vec<usize> = (0..infos.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(key(&infos[i])));
    order
}

fn parse(b: &[u8]) -> Parsed {
    let header = Header::decode(b[..HEADER_SIZE].try_into().unwrap());
    assert_eq!(header.magic, MAGIC);
    assert_eq!(header.version, 1);
    assert_eq!(header.extheadersize as usize, EXT_HEADER_SIZE);
    let ext = ExtHeader::decode(
        b[HEADER_SIZE..HEADER_SIZE + EXT_HEADER_SIZE]
            .try_into()
            .unwrap(),
    );
    let ps = header.pixel_size().unwrap();
    let nfaces = header.nfaces as usize;
    let nlevels = header.nlevels as usize;
    let pos = std::cell::Cell::new(HEADER_SIZE + EXT_HEADER_SIZE);
    let take = |n: usize| {
        let p = pos.get();
        pos.set(p + n);
        &b[p..p + n]
    };
    let faceinfo_raw = inflate(take(header.faceinfosize as usize), nfaces * FACE_INFO_SIZE);
    let infos: Vec<FaceInfo> = faceinfo_raw
        .chunks_exact(FACE_INFO_SIZE)
        .map(|c| FaceInfo::decode(c.try_into().unwrap()))
        .collect();
    let constdata = inflate(take(header.constdatasize as usize), nfaces * ps);
    assert_eq!(header.levelinfosize as usize, LEVEL_INFO_SIZE * nlevels);
    let li_raw = take(header.levelinfosize as usize);
    let levels: Vec<LevelInfo> = li_raw
        .chunks_exact(LEVEL_INFO_SIZE)
        .map(|c| LevelInfo::decode(c.try_into().unwrap()))
        .collect();
    assert_eq!(
        levels.iter().map(|l| l.leveldatasize).sum::<u64>(),
        header.leveldatasize,
        "level sizes sum to leveldatasize"
    );
    assert_eq!(levels[0].nfaces as usize, nfaces);
    let order = reduction_order(&infos);
    let mut blocks = Vec::new();
    for (l, li) in levels.iter().enumerate() {
        let level = take(li.leveldatasize as usize);
        let n = li.nfaces as usize;
        let hs = li.levelheadersize as usize;
        let fdhs = inflate(&level[..hs], n * 4);
        let mut p = hs;
        let mut norms = Vec::new();
        for (k, fdh) in fdhs.chunks_exact(4).enumerate() {
            let fdh = FaceDataHeader(u32::from_le_bytes(fdh.try_into().unwrap()));
            let face = if l == 0 { k } else { order[k] };
            let fr = infos[face].res;
            let res = Res::new(fr.ulog2 - l as i8, fr.vlog2 - l as i8);
            if l == 0 && infos[face].is_constant() {
                assert_eq!(fdh.0, 0, "constant face {face} has a level-0 block");
            }
            let sz = fdh.blocksize() as usize;
            norms.push(parse_block_fdh(fdh, &level[p..p + sz], res, ps));
            p += sz;
        }
        assert_eq!(p, level.len(), "level {l}: header + blocks = leveldatasize");
        blocks.push(norms);
    }
    let small_meta_raw = if header.metadatazipsize > 0 {
        inflate(
            take(header.metadatazipsize as usize),
            header.metadatamemsize as usize,
        )
    } else {
        assert_eq!(header.metadatamemsize, 0);
        Vec::new()
    };
    let barrier = pos.get() + 8 <= b.len();
    if barrier {
        assert_eq!(take(8), &[0u8; 8], "compatibility barrier");
    }
    let mut large_meta = Vec::new();
    if ext.lmdheaderzipsize > 0 {
        let h = inflate(
            take(ext.lmdheaderzipsize as usize),
            ext.lmdheadermemsize as usize,
        );
        let mut q = 0;
        let mut data_total = 0u64;
        while q < h.len() {
            let ks = h[q] as usize;
            let key = String::from_utf8(h[q + 1..q + ks].to_vec()).unwrap();
            assert_eq!(h[q + ks], 0);
            let dtype = h[q + 1 + ks];
            let datasize = u32_at(&h, q + 2 + ks);
            let zipsize = u32_at(&h, q + 6 + ks) as usize;
            q += 10 + ks;
            let inflated = inflate(take(zipsize), datasize as usize);
            data_total += zipsize as u64;
            large_meta.push(LargeMetaRec {
                key,
                dtype,
                datasize,
                inflated,
            });
        }
        assert_eq!(data_total, ext.lmddatasize);
    }
    assert_eq!(pos.get(), b.len(), "sections sum to the file size");
    Parsed {
        header,
        ext,
        faceinfo_raw,
        infos,
        constdata,
        levels,
        blocks,
        small_meta_raw,
        large_meta,
        barrier,
        file_len: b.len(),
    }
}

/// Interleaved texels of a parsed block.
fn decode(n: &Norm, res: Res, pf: PixelFormat) -> Vec<u8> {
    let ps = pf.pixel_size();
    match n {
        Norm::Empty => panic!("no data"),
        Norm::Const(px) => px.repeat(res.size()),
        Norm::Zip { enc, inflated } => {
            let mut d = inflated.clone();
            if *enc == 2 {
                decode_difference(&mut d, pf.data_type);
            }
            planar_to_interleaved(&d, res.size(), pf.nchannels, pf.data_type.size())
        }
        Norm::Tiled { tileres, tiles } => {
            let tr = Res::new(tileres.0, tileres.1);
            let ntu = res.u() / tr.u();
            let mut out = vec![0u8; res.size() * ps];
            for (t, tile) in tiles.iter().enumerate() {
                let td = decode(tile, tr, pf);
                let (tu, tv) = (t % ntu, t / ntu);
                for y in 0..tr.v() {
                    let o = ((tv * tr.v() + y) * res.u() + tu * tr.u()) * ps;
                    out[o..o + tr.u() * ps]
                        .copy_from_slice(&td[y * tr.u() * ps..(y + 1) * tr.u() * ps]);
                }
            }
            out
        }
    }
}

fn parse_small_meta(raw: &[u8]) -> Vec<MetaEntry> {
    let mut out = Vec::new();
    let mut q = 0;
    while q < raw.len() {
        let ks = raw[q] as usize;
        let key = String::from_utf8(raw[q + 1..q + ks].to_vec()).unwrap();
        let dtype = MetaDataType::from_u8(raw[q + 1 + ks]).unwrap();
        let size = u32_at(raw, q + 2 + ks) as usize;
        let data = &raw[q + 6 + ks..q + 6 + ks + size];
        out.push(MetaEntry {
            key,
            value: MetaValue::from_bytes(dtype, data),
        });
        q += 6 + ks + size;
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Reference fixtures

use testkit::{fixtures, Scratch};

fn fixture(name: &str) -> PathBuf {
    fixtures::ptex_dir().join("generated").join(name)
}

fn pixel_format(h: &Header) -> PixelFormat {
    PixelFormat {
        data_type: DataType::from_u32(h.datatype).unwrap(),
        nchannels: h.nchannels as usize,
        alpha: (h.alphachan >= 0 && (h.alphachan as u16) < h.nchannels)
            .then_some(h.alphachan as usize),
    }
}

fn spec_of(p: &Parsed) -> TextureSpec {
    let pf = pixel_format(&p.header);
    TextureSpec {
        mesh_type: MeshType::from_u32(p.header.meshtype).unwrap(),
        data_type: pf.data_type,
        nchannels: pf.nchannels,
        alpha_channel: pf.alpha,
        u_border: BorderMode::from_u16(p.ext.ubordermode).unwrap(),
        v_border: BorderMode::from_u16(p.ext.vbordermode).unwrap(),
        edge_filter: EdgeFilterMode::from_u16(p.ext.edgefiltermode).unwrap(),
        mipmaps: p.header.nlevels > 1,
    }
}

/// The writer's input recovered from a reference file. With `expand_constants`, constant
/// faces are given as full-res uniform texels (exercising the writer's constant detection).
fn inputs_of(p: &Parsed, expand_constants: bool) -> Vec<FaceInput<'static>> {
    let pf = pixel_format(&p.header);
    let ps = pf.pixel_size();
    p.infos
        .iter()
        .enumerate()
        .map(|(i, info)| {
            // Pass the stored flags unmasked: the writer must drop constant/nbconstant itself.
            let px = p.constdata[i * ps..(i + 1) * ps].to_vec();
            if info.is_constant() {
                if expand_constants {
                    FaceInput::texels(*info, px.repeat(info.res.size()))
                } else {
                    FaceInput::constant(*info, px)
                }
            } else {
                FaceInput::texels(*info, decode(&p.blocks[0][i], info.res, pf))
            }
        })
        .collect()
}

fn meta_of(p: &Parsed) -> Vec<MetaEntry> {
    let mut m = parse_small_meta(&p.small_meta_raw);
    for r in &p.large_meta {
        m.push(MetaEntry {
            key: r.key.clone(),
            value: MetaValue::from_bytes(MetaDataType::from_u8(r.dtype).unwrap(), &r.inflated),
        });
    }
    m
}

fn json_f32(v: &serde_json::Value) -> f32 {
    v.as_f64().unwrap() as f32
}

/// Checks our decoded data against the reference dump's crc32s and constant values.
fn check_against_dump(dump_path: &Path, p: &Parsed) {
    let name = dump_path.file_name().unwrap().to_string_lossy();
    let dump: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dump_path).unwrap()).unwrap();
    let pf = pixel_format(&p.header);
    let ps = pf.pixel_size();
    let faces = dump["faces"].as_array().unwrap();
    assert_eq!(faces.len(), p.infos.len());
    let order = reduction_order(&p.infos);
    for (i, f) in faces.iter().enumerate() {
        let info = &p.infos[i];
        assert_eq!(
            f["flags"].as_u64().unwrap() as u8,
            info.flags,
            "{name} face {i} flags"
        );
        // Constant value, as numbers.
        let cv = &p.constdata[i * ps..(i + 1) * ps];
        for (c, want) in f["constval"].as_array().unwrap().iter().enumerate() {
            let ds = pf.data_type.size();
            let b = &cv[c * ds..(c + 1) * ds];
            let got = match pf.data_type {
                DataType::U8 => b[0] as f32,
                DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f32,
                DataType::Half => half_to_f32(u16::from_le_bytes([b[0], b[1]])),
                DataType::F32 => f32::from_le_bytes(b.try_into().unwrap()),
            };
            assert_eq!(
                got.to_bits(),
                json_f32(want).to_bits(),
                "{name} face {i} constval[{c}]"
            );
        }
        // Full resolution.
        let full = if info.is_constant() {
            cv.repeat(info.res.size())
        } else {
            decode(&p.blocks[0][i], info.res, pf)
        };
        assert_eq!(
            crc32fast::hash(&full),
            f["crc32"].as_u64().unwrap() as u32,
            "{name} face {i} full-res crc32"
        );
        // Stored reductions: dump reductions[k-1] is (u-k, v-k).
        let reds = f.get("reductions").and_then(|r| r.as_array());
        let rank = order.iter().position(|&x| x == i).unwrap();
        for l in 1..p.levels.len() {
            if rank >= p.levels[l].nfaces as usize {
                break;
            }
            let want = &reds.expect("dump lists reductions")[l - 1];
            let res = Res::new(info.res.ulog2 - l as i8, info.res.vlog2 - l as i8);
            let want_res: Vec<i64> = want["res"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_i64().unwrap())
                .collect();
            assert_eq!(want_res, vec![res.ulog2 as i64, res.vlog2 as i64]);
            let d = decode(&p.blocks[l][rank], res, pf);
            assert_eq!(
                crc32fast::hash(&d),
                want["crc32"].as_u64().unwrap() as u32,
                "{name} face {i} level {l} crc32"
            );
        }
    }
}

/// Re-encodes a reference file from its decoded content and compares every inflated block.
fn roundtrip_fixture(name: &str, expand_constants: bool) {
    // Here rather than in each `reference_*` test: those are this call and nothing else.
    if fixtures::shared_fixtures("round-trips a reference-library file").is_none() {
        return;
    }
    roundtrip_file(&fixture(&format!("{name}.ptx")), expand_constants);
}

/// `path` is a reference-written .ptx with a `.dump.json` beside it.
fn roundtrip_file(path: &Path, expand_constants: bool) {
    let name = path.file_name().unwrap().to_string_lossy();
    let reference = std::fs::read(path).unwrap();
    let r = parse(&reference);
    let spec = spec_of(&r);
    let faces = inputs_of(&r, expand_constants);
    let meta = meta_of(&r);
    let ours = encode_ptex(&spec, &faces, &meta).unwrap();
    let o = parse(&ours);
    assert!(o.barrier, "{name}: no compatibility barrier");

    let (rh, oh) = (&r.header, &o.header);
    assert_eq!(
        (oh.meshtype, oh.datatype, oh.alphachan, oh.nchannels),
        (rh.meshtype, rh.datatype, rh.alphachan, rh.nchannels),
        "{name}: header"
    );
    assert_eq!(oh.minorversion, 4);
    assert_eq!(
        (oh.nlevels, oh.nfaces),
        (rh.nlevels, rh.nfaces),
        "{name}: nlevels/nfaces"
    );
    assert_eq!(
        oh.metadatamemsize, rh.metadatamemsize,
        "{name}: metadatamemsize"
    );
    let (re, oe) = (&r.ext, &o.ext);
    assert_eq!(
        (
            oe.ubordermode,
            oe.vbordermode,
            oe.edgefiltermode,
            oe.lmdheadermemsize
        ),
        (
            re.ubordermode,
            re.vbordermode,
            re.edgefiltermode,
            re.lmdheadermemsize
        ),
        "{name}: ext header"
    );
    assert_eq!(oe.editdatasize, 0);
    assert_eq!(
        oe.editdatapos as usize, o.file_len,
        "{name}: editdatapos = file size"
    );

    for (i, (a, b)) in o.infos.iter().zip(&r.infos).enumerate() {
        assert_eq!(a, b, "{name}: face info {i}");
    }
    assert_eq!(o.faceinfo_raw, r.faceinfo_raw, "{name}: face info block");
    for i in 0..o.infos.len() {
        let ps = r.header.pixel_size().unwrap();
        assert_eq!(
            o.constdata[i * ps..(i + 1) * ps],
            r.constdata[i * ps..(i + 1) * ps],
            "{name}: constant data of face {i}"
        );
    }
    assert_eq!(o.constdata, r.constdata, "{name}: constant data block");
    let nf = |p: &Parsed| p.levels.iter().map(|l| l.nfaces).collect::<Vec<_>>();
    assert_eq!(nf(&o), nf(&r), "{name}: faces per level");
    let order = reduction_order(&r.infos);
    for (l, (ob, rb)) in o.blocks.iter().zip(&r.blocks).enumerate() {
        for (k, (a, b)) in ob.iter().zip(rb).enumerate() {
            let face = if l == 0 { k } else { order[k] };
            assert!(a == b, "{name}: level {l} entry {k} (face {face}) differs");
        }
    }
    assert_eq!(
        o.small_meta_raw, r.small_meta_raw,
        "{name}: small meta data"
    );
    assert_eq!(
        o.large_meta.len(),
        r.large_meta.len(),
        "{name}: large meta data count"
    );
    for (a, b) in o.large_meta.iter().zip(&r.large_meta) {
        assert_eq!(
            (&a.key, a.dtype, a.datasize, &a.inflated),
            (&b.key, b.dtype, b.datasize, &b.inflated),
            "{name}: large meta data item"
        );
    }
    check_against_dump(&path.with_extension("dump.json"), &o);
}

#[test]
fn reference_cube_rgb8() {
    roundtrip_fixture("cube_rgb8", false);
}

#[test]
fn reference_cube_rgb8_nomip() {
    roundtrip_fixture("cube_rgb8_nomip", false);
}

#[test]
fn reference_cube_rgba_f32() {
    roundtrip_fixture("cube_rgba_f32", false);
}

#[test]
fn reference_cube_rgba_f16() {
    roundtrip_fixture("cube_rgba_f16", false);
}

#[test]
fn reference_cube_tanvec_f32() {
    roundtrip_fixture("cube_tanvec_f32", false);
}

#[test]
fn reference_grid5_const_tiled_rgb8() {
    roundtrip_fixture("grid5_const_tiled_rgb8", false);
}

#[test]
fn reference_grid5_constants_detected_from_texels() {
    // Faces 0,1,2,5,6,7,10,11,12 (and 20, written by writeConstantFace at 32×32, and 14) are
    // given as uniform texels here: detection must reproduce the same file.
    roundtrip_fixture("grid5_const_tiled_rgb8", true);
}

#[test]
fn reference_grid3_border_black_periodic_rgb8() {
    roundtrip_fixture("grid3_border_black_periodic_rgb8", false);
}

#[test]
fn reference_house_subfaces_rgb8() {
    roundtrip_fixture("house_subfaces_rgb8", false);
}

#[test]
fn reference_pyramid_subfaces_rgb8() {
    roundtrip_fixture("pyramid_subfaces_rgb8", false);
}

#[test]
fn reference_icosphere_tri_rgb8() {
    roundtrip_fixture("icosphere_tri_rgb8", false);
}

#[test]
fn reference_wtest_test_u16() {
    roundtrip_fixture("wtest_test_u16", false);
}

#[test]
fn reference_real_files_written_by_older_writers() {
    if fixtures::shared_fixtures("round-trips the Disney and OpenUSD sample files").is_none() {
        return;
    }
    // Minor-version-3 files from Disney's samples and OpenUSD's tests: subfaces (nonquad,
    // pentagon, hdSt test.ptx: 68 subfaces), constant subfaces (tetrahedron_quads), a triangle
    // mesh without mips or meta data, many tiled faces. They re-encode identically too.
    // Not here: envcube/hdrenv (v1.0, no ext header) and the `_force_*` variants (mislabelled).
    for f in [
        "disney/holeycube/holeycube.ptx",
        "disney/nonquad/nonquad.ptx",
        "disney/pentagon/pentagon.ptx",
        "disney/teapot/teapot.ptx",
        "disney/triangle/triangle.ptx",
        "openusd/imaging__hdSt__testHdStPtex__test.ptx",
        "openusd/imaging__hdSt__testHdStPtexTetrahedron__tetrahedron.ptx",
        "openusd/imaging__hdSt__testHdStPtexTetrahedron__tetrahedron_quads.ptx",
        "openusd/usdImaging__usdImagingGL__testUsdImagingGLInstancing__test.ptx",
    ] {
        roundtrip_file(&fixtures::ptex_dir().join(f), false);
    }
}

#[test]
fn reference_dumps_agree_with_reference_files() {
    if fixtures::shared_fixtures("compares with the reference library's dumps").is_none() {
        return;
    }
    // Sanity of the test parser itself: the reference files decode to the dumps' values.
    for name in [
        "cube_rgb8",
        "cube_rgba_f16",
        "grid5_const_tiled_rgb8",
        "icosphere_tri_rgb8",
    ] {
        let r = parse(&std::fs::read(fixture(&format!("{name}.ptx"))).unwrap());
        check_against_dump(&fixture(&format!("{name}.dump.json")), &r);
    }
}

#[test]
fn grid5_nbconstant_and_constant_faces() {
    if fixtures::shared_fixtures("re-encodes the reference constant-tiled grid").is_none() {
        return;
    }
    let r = parse(&std::fs::read(fixture("grid5_const_tiled_rgb8.ptx")).unwrap());
    let ours = parse(&encode_ptex(&spec_of(&r), &inputs_of(&r, true), &meta_of(&r)).unwrap());
    let nb: Vec<usize> = (0..25)
        .filter(|&i| ours.infos[i].is_nb_constant())
        .collect();
    assert_eq!(nb, vec![0, 1, 5, 6]);
    assert!(ours.infos[14].is_constant() && ours.infos[20].is_constant());
    assert_eq!(
        ours.infos[20].res,
        Res::new(5, 5),
        "logical res of a constant face is kept"
    );
    // Black/periodic borders disqualify faces at the mesh border.
    let mut spec = spec_of(&r);
    spec.u_border = BorderMode::Black;
    let p = parse(&encode_ptex(&spec, &inputs_of(&r, false), &meta_of(&r)).unwrap());
    let nb: Vec<usize> = (0..25).filter(|&i| p.infos[i].is_nb_constant()).collect();
    assert_eq!(nb, vec![6]);
}

// ---------------------------------------------------------------------------------------------
// Synthetic textures

fn rgb8() -> TextureSpec {
    TextureSpec::new(MeshType::Quad, DataType::U8, 3)
}

/// Deterministic non-constant texels.
fn pattern(res: Res, ps: usize, seed: u32) -> Vec<u8> {
    (0..res.size() * ps)
        .map(|i| ((i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) >> 13) as u8)
        .collect()
}

fn info(res: Res) -> FaceInfo {
    FaceInfo {
        res,
        ..FaceInfo::default()
    }
}

#[test]
fn tiling_layout_matches_calc_tile_res_examples() {
    assert_eq!(calc_tile_res(Res::new(9, 9), 3), Res::new(8, 7));
    assert_eq!(calc_tile_res(Res::new(10, 6), 3), Res::new(8, 6));
    assert_eq!(calc_tile_res(Res::new(7, 7), 3), Res::new(7, 7)); // 48 KiB: untiled
                                                                  // 128 KiB: ntileslog2 = 1 → 2 tiles; 64 KiB: ntileslog2 = 0 → untiled.
    assert_eq!(calc_tile_res(Res::new(8, 7), 4), Res::new(7, 7));
    assert_eq!(calc_tile_res(Res::new(8, 7), 2), Res::new(8, 7));

    let mut big = pattern(Res::new(9, 9), 3, 1);
    // Tile 0 (u 0..256, v 0..128) constant.
    for y in 0..128 {
        for x in 0..256 {
            big[(y * 512 + x) * 3..(y * 512 + x) * 3 + 3].copy_from_slice(&[9, 8, 7]);
        }
    }
    let faces = vec![
        FaceInput::texels(info(Res::new(9, 9)), big.as_slice()),
        FaceInput::texels(info(Res::new(10, 6)), pattern(Res::new(10, 6), 3, 2)),
    ];
    let bytes = encode_ptex(&rgb8(), &faces, &[]).unwrap();
    let p = parse(&bytes);
    match &p.blocks[0][0] {
        Norm::Tiled { tileres, tiles } => {
            assert_eq!(*tileres, (8, 7));
            assert_eq!(tiles.len(), 8);
            assert_eq!(tiles[0], Norm::Const(vec![9, 8, 7]));
            assert!(tiles[1..]
                .iter()
                .all(|t| matches!(t, Norm::Zip { enc: 2, .. })));
        }
        other => panic!("512x512 face not tiled: {other:?}"),
    }
    match &p.blocks[0][1] {
        Norm::Tiled { tileres, tiles } => {
            assert_eq!(*tileres, (8, 6));
            assert_eq!(tiles.len(), 4);
        }
        other => panic!("1024x64 face not tiled: {other:?}"),
    }
    // Level 1 of the 512² face (256² RGB8 = 192 KiB) is tiled too, 2 tiles of 256×128.
    let pf = rgb8().pixel_format();
    assert!(matches!(&p.blocks[1][0], Norm::Tiled { tileres: (8, 7), tiles } if tiles.len() == 2));
    assert_eq!(decode(&p.blocks[0][0], Res::new(9, 9), pf), big);
    // Levels: 512² → 7 reductions (down to 4×4), 1024×64 → 4 (down to 64×4).
    assert_eq!(p.levels.len(), 8);
    let nf: Vec<u32> = p.levels.iter().map(|l| l.nfaces).collect();
    assert_eq!(nf, vec![2, 2, 2, 2, 2, 1, 1, 1]);
}

#[test]
fn barrier_and_sizes_without_meta_data() {
    let faces = vec![FaceInput::texels(
        info(Res::new(2, 2)),
        pattern(Res::new(2, 2), 3, 5),
    )];
    let bytes = encode_ptex(&rgb8(), &faces, &[]).unwrap();
    let p = parse(&bytes); // asserts that the sizes sum to the length
    assert!(p.barrier);
    assert_eq!(p.header.metadatazipsize, 0);
    assert_eq!(p.ext.lmdheaderzipsize, 0);
    assert_eq!(p.ext.editdatapos as usize, bytes.len());
    assert_eq!(&bytes[bytes.len() - 8..], &[0u8; 8]);
    assert_eq!(p.header.nlevels, 1, "4×4 faces have no reductions");
}

#[test]
fn large_meta_data_goes_to_its_own_section() {
    let faces = vec![FaceInput::texels(
        info(Res::new(3, 3)),
        pattern(Res::new(3, 3), 3, 5),
    )];
    let meta = vec![
        MetaEntry {
            key: "small".into(),
            value: MetaValue::Int32(vec![1, 2, 3]),
        },
        MetaEntry {
            key: "big".into(),
            value: MetaValue::Double((0..200).map(|i| i as f64).collect()),
        },
        MetaEntry {
            key: "edge".into(),
            value: MetaValue::Int8(vec![7; 1024]), // exactly the threshold: stays small
        },
        MetaEntry {
            key: "small".into(), // duplicate: last value wins, first position kept
            value: MetaValue::String("again".into()),
        },
    ];
    let p = parse(&encode_ptex(&rgb8(), &faces, &meta).unwrap());
    assert_eq!(p.large_meta.len(), 1);
    assert_eq!(p.large_meta[0].key, "big");
    assert_eq!(p.large_meta[0].datasize, 1600);
    let small = parse_small_meta(&p.small_meta_raw);
    assert_eq!(small.len(), 2);
    assert_eq!(small[0].key, "small");
    assert_eq!(small[0].value, MetaValue::String("again".into()));
    assert_eq!(small[1].key, "edge");
}

#[test]
fn mipmaps_can_be_disabled() {
    let faces = vec![FaceInput::texels(
        info(Res::new(6, 5)),
        pattern(Res::new(6, 5), 3, 3),
    )];
    let mut spec = rgb8();
    assert_eq!(
        parse(&encode_ptex(&spec, &faces, &[]).unwrap())
            .levels
            .len(),
        4
    );
    spec.mipmaps = false;
    let p = parse(&encode_ptex(&spec, &faces, &[]).unwrap());
    assert_eq!(p.levels.len(), 1);
}

#[test]
fn flags_are_masked_and_one_texel_faces_are_constant() {
    let mut a = info(Res::new(0, 0));
    a.flags = 0xff;
    let mut b = info(Res::new(3, 3));
    b.flags = face_flags::CONSTANT | face_flags::NB_CONSTANT | face_flags::HAS_EDITS;
    let faces = vec![
        FaceInput::texels(a, vec![1, 2, 3]),
        FaceInput::texels(b, pattern(Res::new(3, 3), 3, 9)),
    ];
    let p = parse(&encode_ptex(&rgb8(), &faces, &[]).unwrap());
    // An isolated constant face with clamp borders has a constant neighbourhood too.
    assert_eq!(
        p.infos[0].flags,
        face_flags::SUBFACE | face_flags::CONSTANT | face_flags::NB_CONSTANT
    );
    assert_eq!(p.infos[1].flags, 0);

    // Triangle meshes: no user flags, adjfaces[3] = -1, edge-3 adjedge bits cleared.
    let mut t = info(Res::new(2, 2));
    t.flags = face_flags::SUBFACE;
    t.adjfaces = [-1, -1, -1, 0];
    t.adjedges = 0xff;
    let spec = TextureSpec::new(MeshType::Triangle, DataType::U8, 1);
    let p = parse(
        &encode_ptex(
            &spec,
            &[FaceInput::texels(t, pattern(Res::new(2, 2), 1, 1))],
            &[],
        )
        .unwrap(),
    );
    assert_eq!(p.infos[0].flags, 0);
    assert_eq!(p.infos[0].adjfaces[3], -1);
    assert_eq!(p.infos[0].adjedges, 0x3f);
}

#[test]
fn nbconstant_on_a_mesh_with_subfaces() {
    if fixtures::shared_fixtures("re-encodes the reference subface house").is_none() {
        return;
    }
    // No fixture has constant subfaces with a constant neighbourhood, so check the properties
    // every walk must have on house_subfaces (quads, subfaces, T-vertices, borders).
    let r = parse(&std::fs::read(fixture("house_subfaces_rgb8.ptx")).unwrap());
    let spec = spec_of(&r);
    let n = r.infos.len();
    let faces = |odd: Option<usize>| -> Vec<FaceInput<'static>> {
        (0..n)
            .map(|i| {
                let px = if Some(i) == odd {
                    vec![1, 2, 4]
                } else {
                    vec![1, 2, 3]
                };
                FaceInput::constant(r.infos[i], px)
            })
            .collect()
    };
    // All equal: every face has a constant neighbourhood (walks only stop, never fail).
    let p = parse(&encode_ptex(&spec, &faces(None), &[]).unwrap());
    assert!(p.infos.iter().all(|f| f.is_nb_constant()));
    // One face differs: it and every face across one of its edges lose the flag.
    for odd in 0..n {
        let p = parse(&encode_ptex(&spec, &faces(Some(odd)), &[]).unwrap());
        assert!(!p.infos[odd].is_nb_constant());
        for g in 0..n {
            if r.infos[g].adjfaces.contains(&(odd as i32)) {
                assert!(!p.infos[g].is_nb_constant(), "face {g} next to {odd}");
            }
        }
    }
}

#[test]
fn output_does_not_depend_on_thread_count() {
    if fixtures::shared_fixtures("re-encodes the reference constant-tiled grid").is_none() {
        return;
    }
    let r = parse(&std::fs::read(fixture("grid5_const_tiled_rgb8.ptx")).unwrap());
    let (spec, faces, meta) = (spec_of(&r), inputs_of(&r, true), meta_of(&r));
    let run = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| encode_ptex(&spec, &faces, &meta).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

#[test]
fn encode_to_writer_matches_encode() {
    let faces = vec![FaceInput::texels(
        info(Res::new(3, 2)),
        pattern(Res::new(3, 2), 3, 4),
    )];
    let bytes = encode_ptex(&rgb8(), &faces, &[]).unwrap();
    let mut out = Vec::new();
    let n = encode_ptex_to(&mut out, &rgb8(), &faces, &[]).unwrap();
    assert_eq!(n as usize, bytes.len());
    assert_eq!(out, bytes);
}

// ---------------------------------------------------------------------------------------------
// Bad input and the atomic write

fn usage_err(spec: &TextureSpec, faces: &[FaceInput], meta: &[MetaEntry]) -> String {
    let e = encode_ptex(spec, faces, meta).expect_err("invalid input accepted");
    assert!(matches!(e.kind, ptex::ErrorKind::Usage(_)), "{e}");
    e.to_string()
}

#[test]
fn invalid_input_is_an_error() {
    let good = || FaceInput::texels(info(Res::new(2, 2)), pattern(Res::new(2, 2), 3, 1));
    let spec = rgb8();

    let e = usage_err(
        &spec,
        &[FaceInput::texels(info(Res::new(2, 2)), vec![0u8; 47])],
        &[],
    );
    assert!(
        e.contains("face 0") && e.contains("47 bytes, expected 48"),
        "{e}"
    );
    let e = usage_err(
        &spec,
        &[
            good(),
            FaceInput::constant(info(Res::new(5, 5)), vec![1, 2]),
        ],
        &[],
    );
    assert!(e.contains("face 1"), "{e}");
    usage_err(
        &spec,
        &[FaceInput::constant(info(Res::new(16, 0)), vec![1, 2, 3])],
        &[],
    );
    usage_err(
        &spec,
        &[FaceInput::constant(info(Res::new(-1, 0)), vec![1, 2, 3])],
        &[],
    );
    let mut adj = info(Res::new(2, 2));
    adj.adjfaces[2] = 1;
    let e = usage_err(
        &spec,
        &[FaceInput::texels(adj, pattern(Res::new(2, 2), 3, 1))],
        &[],
    );
    assert!(e.contains("edge 2"), "{e}");
    adj.adjfaces[2] = -2;
    usage_err(
        &spec,
        &[FaceInput::texels(adj, pattern(Res::new(2, 2), 3, 1))],
        &[],
    );
    usage_err(&spec, &[], &[]);

    let mut bad = spec;
    bad.alpha_channel = Some(3);
    usage_err(&bad, &[good()], &[]);
    bad = spec;
    bad.nchannels = 0;
    usage_err(&bad, &[], &[]);

    let tri = TextureSpec::new(MeshType::Triangle, DataType::U8, 3);
    let e = usage_err(
        &tri,
        &[FaceInput::texels(
            info(Res::new(3, 2)),
            pattern(Res::new(3, 2), 3, 1),
        )],
        &[],
    );
    assert!(e.contains("square"), "{e}");

    let meta = |key: &str, value: MetaValue| {
        vec![MetaEntry {
            key: key.into(),
            value,
        }]
    };
    usage_err(&spec, &[good()], &meta("", MetaValue::Int8(vec![1])));
    usage_err(
        &spec,
        &[good()],
        &meta(&"k".repeat(255), MetaValue::Int8(vec![1])),
    );
    assert!(encode_ptex(
        &spec,
        &[good()],
        &meta(&"k".repeat(254), MetaValue::Int8(vec![1]))
    )
    .is_ok());
    usage_err(&spec, &[good()], &meta("a\0b", MetaValue::Int8(vec![1])));
    usage_err(&spec, &[good()], &meta("empty", MetaValue::Float(vec![])));
    usage_err(
        &spec,
        &[good()],
        &meta("nul", MetaValue::String("a\0b".into())),
    );
    assert!(encode_ptex(
        &spec,
        &[good()],
        &meta("s", MetaValue::String(String::new()))
    )
    .is_ok());
}

fn dir_entries(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn write_ptex_is_atomic() {
    let dir = Scratch::new("write-atomic");
    let faces = vec![FaceInput::texels(
        info(Res::new(3, 3)),
        pattern(Res::new(3, 3), 3, 4),
    )];
    let path = dir.join("out.ptx");
    write_ptex(&path, &rgb8(), &faces, &[]).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        encode_ptex(&rgb8(), &faces, &[]).unwrap()
    );
    write_ptex_with(&path, &rgb8(), &faces, &[], &WriteOptions { sync: true }).unwrap();
    assert_eq!(dir_entries(&dir), vec!["out.ptx"]);

    // Invalid input: the existing file is untouched and nothing is added.
    let before = std::fs::read(&path).unwrap();
    let bad = vec![FaceInput::texels(info(Res::new(3, 3)), vec![0u8; 5])];
    assert!(write_ptex(&path, &rgb8(), &bad, &[]).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(dir_entries(&dir), vec!["out.ptx"]);

    // Missing directory: an I/O error, nothing created.
    let e = write_ptex(&dir.join("missing/out.ptx"), &rgb8(), &faces, &[]).unwrap_err();
    assert!(matches!(e.kind, ptex::ErrorKind::Io(_)));
    assert_eq!(dir_entries(&dir), vec!["out.ptx"]);

    // The rename fails (the destination is a non-empty directory): the temp file is removed.
    let blocker = dir.join("blocker");
    std::fs::create_dir(&blocker).unwrap();
    std::fs::write(blocker.join("keep"), b"x").unwrap();
    assert!(write_ptex(&blocker, &rgb8(), &faces, &[]).is_err());
    assert_eq!(dir_entries(&dir), vec!["blocker", "out.ptx"]);
    assert_eq!(dir_entries(&blocker), vec!["keep"]);
}

#[test]
fn constant_face_input_variants_agree() {
    // Explicit constant at a logical res vs. uniform texels at that res: same file.
    let a = vec![FaceInput::constant(info(Res::new(4, 3)), vec![5, 6, 7])];
    let b = vec![FaceInput {
        info: info(Res::new(4, 3)),
        texels: FaceTexels::Texels([5u8, 6, 7].repeat(128).into()),
    }];
    assert_eq!(
        encode_ptex(&rgb8(), &a, &[]).unwrap(),
        encode_ptex(&rgb8(), &b, &[]).unwrap()
    );
}
