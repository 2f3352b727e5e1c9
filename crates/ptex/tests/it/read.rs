//! The native reader against the reference library's read-back of every fixture
//! (`*.dump.json`, schema in fixtures/README.md): header, ext header, levels, info, meta data,
//! and per face info, storage, constant value, full-res crc32/texels and every listed reduction,
//! plus the premultiplied read of alpha files; and the malformed fixtures.

use std::path::{Path, PathBuf};

use ptex::format::{DataType, MetaValue, Res};
use ptex::utils::half_to_f32;
use ptex::{PtexReader, ReadOptions};
use serde_json::Value;
use testkit::fixtures;

fn dump_of(ptx: &Path) -> Option<PathBuf> {
    let d = ptx.with_extension("dump.json");
    d.exists().then_some(d)
}

/// Collects mismatches instead of stopping at the first one.
struct Check {
    errs: Vec<String>,
    n: usize,
}

impl Check {
    fn eq<T: PartialEq + std::fmt::Debug>(
        &mut self,
        what: impl FnOnce() -> String,
        ours: T,
        theirs: T,
    ) {
        self.n += 1;
        if ours != theirs {
            self.errs
                .push(format!("{}: ours {ours:?}, reference {theirs:?}", what()));
        }
    }
}

fn u(v: &Value) -> u64 {
    v.as_u64()
        .unwrap_or_else(|| panic!("not an unsigned int: {v}"))
}
fn i(v: &Value) -> i64 {
    v.as_i64().unwrap_or_else(|| panic!("not an int: {v}"))
}

/// Native channel values of a buffer, as the dump prints them: ints as i64, half/float as f32
/// bits (compared exactly; dumps print 9 significant digits, which round-trip).
fn values_of(dt: DataType, bytes: &[u8]) -> Vec<u64> {
    match dt {
        DataType::U8 => bytes.iter().map(|&b| b as u64).collect(),
        DataType::U16 => bytes
            .chunks_exact(2)
            .map(|c| u16::from_le_bytes([c[0], c[1]]) as u64)
            .collect(),
        DataType::Half => bytes
            .chunks_exact(2)
            .map(|c| half_to_f32(u16::from_le_bytes([c[0], c[1]])).to_bits() as u64)
            .collect(),
        DataType::F32 => bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]).to_bits() as u64)
            .collect(),
    }
}

fn json_values(dt: DataType, v: &Value) -> Vec<u64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| match dt {
            DataType::U8 | DataType::U16 => u(x),
            DataType::Half | DataType::F32 => (x.as_f64().unwrap() as f32).to_bits() as u64,
        })
        .collect()
}

fn res_of(v: &Value) -> Res {
    Res::new(i(&v[0]) as i8, i(&v[1]) as i8)
}

fn check_faces(c: &mut Check, r: &PtexReader, faces: &Value, full: bool) {
    let dt = r.info().data_type;
    let ps = r.pixel_size();
    for f in faces.as_array().unwrap() {
        let id = u(&f["id"]) as usize;
        let fi = r.face_infos()[id];
        if full {
            let fid = |s: &str| format!("face {id} {s}");
            c.eq(|| fid("res"), fi.res, res_of(&f["res"]));
            let adj: Vec<i64> = f["adjfaces"].as_array().unwrap().iter().map(i).collect();
            c.eq(
                || fid("adjfaces"),
                fi.adjfaces.map(|a| a as i64).to_vec(),
                adj,
            );
            let ae: Vec<u64> = f["adjedges"].as_array().unwrap().iter().map(u).collect();
            c.eq(
                || fid("adjedges"),
                (0..4).map(|e| fi.adjedge(e) as u64).collect(),
                ae,
            );
            c.eq(
                || fid("adjedges_byte"),
                fi.adjedges as u64,
                u(&f["adjedges_byte"]),
            );
            c.eq(|| fid("flags"), fi.flags as u64, u(&f["flags"]));
            c.eq(
                || fid("constant"),
                fi.is_constant(),
                f["constant"].as_bool().unwrap(),
            );
            c.eq(
                || fid("subface"),
                fi.is_subface(),
                f["subface"].as_bool().unwrap(),
            );
            c.eq(
                || fid("nbconstant"),
                fi.is_nb_constant(),
                f["nbconstant"].as_bool().unwrap(),
            );
            c.eq(
                || fid("hasedits"),
                fi.has_edits(),
                f["hasedits"].as_bool().unwrap(),
            );
            match r.face_storage(id) {
                Ok(st) => {
                    c.eq(
                        || fid("storage"),
                        st.kind.name(),
                        f["storage"].as_str().unwrap(),
                    );
                    if let Some(tr) = f.get("tileres") {
                        c.eq(|| fid("tileres"), st.tile_res, Some(res_of(tr)));
                        c.eq(|| fid("ntiles"), st.ntiles as u64, u(&f["ntiles"]));
                        let ct: Vec<usize> = f["constant_tiles"]
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|x| u(x) as usize)
                            .collect();
                        c.eq(|| fid("constant_tiles"), st.constant_tiles.clone(), ct);
                    }
                    // The decoded data must agree with the header-only storage query.
                    if let Ok(d) = r.face_data_at(id, fi.res) {
                        c.eq(|| fid("decoded storage"), d.storage(), st);
                    }
                }
                Err(e) => c.errs.push(format!("face {id} storage: {e}")),
            }
        }
        let tag = if full { "" } else { " (premultiplied)" };
        let fid = |s: &str| format!("face {id}{tag} {s}");
        c.eq(
            || fid("constval"),
            values_of(dt, r.constant_value(id)),
            json_values(dt, &f["constval"]),
        );
        match r.face_data(id) {
            Ok(data) => {
                c.eq(|| fid("data size"), data.len(), fi.res.size() * ps);
                c.eq(
                    || fid("crc32"),
                    crc32fast::hash(&data) as u64,
                    u(&f["crc32"]),
                );
                if let Some(t) = f.get("texels") {
                    c.eq(|| fid("texels"), values_of(dt, &data), json_values(dt, t));
                }
            }
            Err(e) => c.errs.push(format!("face {id}{tag} data: {e}")),
        }
        for red in f
            .get("reductions")
            .and_then(|v| v.as_array())
            .into_iter()
            .flatten()
        {
            let res = res_of(&red["res"]);
            let rid = |s: &str| format!("face {id}{tag} reduction {res:?} {s}");
            match r.face_data_at(id, res) {
                Ok(d) => {
                    c.eq(|| rid("res"), d.res(), res);
                    let data = d.to_vec(ps);
                    c.eq(
                        || rid("crc32"),
                        crc32fast::hash(&data) as u64,
                        u(&red["crc32"]),
                    );
                    if let Some(t) = red.get("texels") {
                        c.eq(|| rid("texels"), values_of(dt, &data), json_values(dt, t));
                    }
                }
                Err(e) => c
                    .errs
                    .push(format!("face {id}{tag} reduction {res:?}: {e}")),
            }
        }
    }
}

fn check_meta(c: &mut Check, r: &PtexReader, meta: &Value) {
    let list = meta.as_array().unwrap();
    c.eq(|| "meta count".into(), r.meta().len(), list.len());
    for (k, (m, e)) in list.iter().zip(r.meta()).enumerate() {
        let key = m["key"].as_str().unwrap();
        let mid = |s: &str| format!("meta {k} '{key}' {s}");
        c.eq(|| mid("key"), e.key.as_str(), key);
        c.eq(
            || mid("type"),
            e.value.data_type().name(),
            m["type"].as_str().unwrap(),
        );
        let raw = r.meta_raw(k).unwrap();
        c.eq(|| mid("size"), raw.len() as u64, u(&m["size"]));
        match &e.value {
            MetaValue::String(s) => c.eq(|| mid("value"), s.as_str(), m["value"].as_str().unwrap()),
            v => {
                c.eq(|| mid("crc32"), crc32fast::hash(raw) as u64, u(&m["crc32"]));
                let vals = m["values"].as_array().unwrap();
                c.eq(|| mid("count"), vals.len() as u64, u(&m["count"]));
                let ours: Vec<f64> = match v {
                    MetaValue::Int8(a) => a.iter().map(|&x| x as f64).collect(),
                    MetaValue::Int16(a) => a.iter().map(|&x| x as f64).collect(),
                    MetaValue::Int32(a) => a.iter().map(|&x| x as f64).collect(),
                    MetaValue::Float(a) => a.iter().map(|&x| x as f64).collect(),
                    MetaValue::Double(a) => a.clone(),
                    MetaValue::String(_) => unreachable!(),
                };
                let theirs: Vec<f64> = vals
                    .iter()
                    .map(|x| {
                        let f = x.as_f64().unwrap();
                        // Floats are printed with 9 digits: compare as f32.
                        if matches!(v, MetaValue::Float(_)) {
                            f as f32 as f64
                        } else {
                            f
                        }
                    })
                    .collect();
                c.eq(|| mid("values"), ours, theirs);
            }
        }
    }
}

fn check_file(ptx: &Path, dump: &Path) -> (usize, Vec<String>) {
    let d: Value = serde_json::from_str(&std::fs::read_to_string(dump).unwrap()).unwrap();
    let mut c = Check {
        errs: Vec::new(),
        n: 0,
    };
    let r = match PtexReader::open(ptx) {
        Ok(r) => r,
        Err(e) => return (0, vec![format!("open: {e}")]),
    };
    let h = r.header();
    let dh = &d["header"];
    for (name, ours) in [
        ("magic", h.magic as u64),
        ("version", h.version as u64),
        ("minorversion", h.minorversion as u64),
        ("meshtype", h.meshtype as u64),
        ("datatype", h.datatype as u64),
        ("nchannels", h.nchannels as u64),
        ("nlevels", h.nlevels as u64),
        ("nfaces", h.nfaces as u64),
        ("extheadersize", h.extheadersize as u64),
        ("faceinfosize", h.faceinfosize as u64),
        ("constdatasize", h.constdatasize as u64),
        ("levelinfosize", h.levelinfosize as u64),
        ("leveldatasize", h.leveldatasize),
        ("metadatazipsize", h.metadatazipsize as u64),
        ("metadatamemsize", h.metadatamemsize as u64),
    ] {
        c.eq(|| format!("header {name}"), ours, u(&dh[name]));
    }
    c.eq(
        || "header alphachan".into(),
        h.alphachan as i64,
        i(&dh["alphachan"]),
    );
    let x = r.ext_header();
    let dx = &d["extheader"];
    for (name, ours) in [
        ("ubordermode", x.ubordermode as u64),
        ("pad", x.pad as u64),
        ("vbordermode", x.vbordermode as u64),
        ("edgefiltermode", x.edgefiltermode as u64),
        ("lmdheaderzipsize", x.lmdheaderzipsize as u64),
        ("lmdheadermemsize", x.lmdheadermemsize as u64),
        ("lmddatasize", x.lmddatasize),
        ("editdatasize", x.editdatasize),
        ("editdatapos", x.editdatapos),
    ] {
        c.eq(|| format!("extheader {name}"), ours, u(&dx[name]));
    }
    let levels = d["levels"].as_array().unwrap();
    c.eq(|| "level count".into(), r.level_infos().len(), levels.len());
    for (l, (li, dl)) in r.level_infos().iter().zip(levels).enumerate() {
        c.eq(
            || format!("level {l} leveldatasize"),
            li.leveldatasize,
            u(&dl["leveldatasize"]),
        );
        c.eq(
            || format!("level {l} levelheadersize"),
            li.levelheadersize as u64,
            u(&dl["levelheadersize"]),
        );
        c.eq(
            || format!("level {l} nfaces"),
            li.nfaces as u64,
            u(&dl["nfaces"]),
        );
    }
    let info = r.info();
    let di = &d["info"];
    c.eq(
        || "info meshType".into(),
        info.mesh_type.name(),
        di["meshType"].as_str().unwrap(),
    );
    c.eq(
        || "info dataType".into(),
        info.data_type.name(),
        di["dataType"].as_str().unwrap(),
    );
    c.eq(
        || "info uBorderMode".into(),
        info.u_border_mode.name(),
        di["uBorderMode"].as_str().unwrap(),
    );
    c.eq(
        || "info vBorderMode".into(),
        info.v_border_mode.name(),
        di["vBorderMode"].as_str().unwrap(),
    );
    c.eq(
        || "info edgeFilterMode".into(),
        info.edge_filter_mode.name(),
        di["edgeFilterMode"].as_str().unwrap(),
    );
    c.eq(
        || "info alphaChannel".into(),
        info.alpha_channel.map_or(-1, |a| a as i64),
        i(&di["alphaChannel"]),
    );
    c.eq(
        || "info numChannels".into(),
        info.nchannels as u64,
        u(&di["numChannels"]),
    );
    c.eq(
        || "info numFaces".into(),
        info.nfaces as u64,
        u(&di["numFaces"]),
    );
    c.eq(
        || "info hasEdits".into(),
        info.has_edits,
        di["hasEdits"].as_bool().unwrap(),
    );
    c.eq(
        || "info hasMipMaps".into(),
        info.has_mipmaps,
        di["hasMipMaps"].as_bool().unwrap(),
    );
    check_meta(&mut c, &r, &d["metadata"]);
    c.eq(
        || "face count".into(),
        r.nfaces(),
        d["faces"].as_array().unwrap().len(),
    );
    check_faces(&mut c, &r, &d["faces"], true);
    if let Some(pm) = d.get("faces_premultiplied") {
        match PtexReader::open_with(ptx, ReadOptions { premultiply: true }) {
            Ok(rp) => check_faces(&mut c, &rp, pm, false),
            Err(e) => c.errs.push(format!("open premultiplied: {e}")),
        }
    }
    (c.n, c.errs)
}

#[test]
fn every_fixture_matches_its_reference_dump() {
    if fixtures::shared_fixtures("compares with the reference library's dumps").is_none() {
        return;
    }
    let files = fixtures::ptex_files(&[".ptx"]);
    let mut checked = 0;
    let mut total = 0;
    let mut report = String::new();
    for ptx in &files {
        let Some(dump) = dump_of(ptx) else { continue };
        checked += 1;
        let (n, errs) = check_file(ptx, &dump);
        total += n;
        if !errs.is_empty() {
            report.push_str(&format!(
                "\n{}: {} mismatches\n  {}",
                ptx.display(),
                errs.len(),
                errs.iter()
                    .take(12)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join("\n  ")
            ));
        }
    }
    println!("{checked} fixtures, {total} values compared");
    assert!(checked >= 24, "only {checked} fixtures with dumps found");
    assert!(total > 10_000, "only {total} values compared");
    assert!(report.is_empty(), "{report}");
}

/// The same data through the in-memory source and the parallel decoder.
#[test]
fn memory_source_and_parallel_read_agree_with_file_reads() {
    if fixtures::shared_fixtures("reads a reference fixture with edits").is_none() {
        return;
    }
    let ptx = fixtures::ptex_dir().join("generated/grid5_edits_rgb8.ptx");
    let r = PtexReader::open(&ptx).unwrap();
    let m = PtexReader::from_bytes(
        "mem.ptx",
        std::fs::read(&ptx).unwrap(),
        ReadOptions::default(),
    )
    .unwrap();
    let all = m.read_all_faces().unwrap();
    assert_eq!(all.len(), r.nfaces());
    for (f, d) in all.iter().enumerate() {
        assert_eq!(d, &r.face_data(f).unwrap(), "face {f}");
    }
    let n = std::sync::atomic::AtomicUsize::new(0);
    m.par_for_each_face(|f, d| {
        assert_eq!(d.to_vec(m.pixel_size()), all[f]);
        n.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(n.into_inner(), r.nfaces());
}

#[test]
fn reader_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<PtexReader>();
}

/// Each OIIO malformed fixture gives a one-line error naming its problem; `triangle.ptx`
/// there is a valid file identical to Disney's.
#[test]
fn malformed_fixtures_give_one_line_errors() {
    if fixtures::shared_fixtures("the malformed files are reference fixtures").is_none() {
        return;
    }
    let dir = fixtures::ptex_dir().join("malformed");
    let cases = [
        ("truncated-header.ptx", "too small"),
        ("bad-magic.ptx", "magic"),
        ("bad-levelinfo.ptx", "level info size"),
        ("bomb-metadata.ptx", "meta data"),
        ("bomb-leveldata.ptx", "level data"),
        ("bad-nfaces.ptx", "faces"),
    ];
    for (name, needle) in cases {
        let path = dir.join(name);
        let err = match PtexReader::open(&path) {
            Err(e) => e,
            Ok(r) => match r.read_all_faces() {
                Err(e) => e,
                Ok(_) => panic!("{name} read without error"),
            },
        };
        let msg = err.to_string();
        println!("{msg}");
        assert!(!msg.contains('\n'), "{name}: multi-line error {msg:?}");
        assert!(
            msg.contains(name),
            "{name}: error does not name the file: {msg}"
        );
        assert!(
            msg.contains(needle),
            "{name}: error {msg:?} lacks {needle:?}"
        );
        assert!(err.is_format(), "{name}: not a format error: {msg}");
    }
    let tri = PtexReader::open(dir.join("triangle.ptx")).unwrap();
    let disney =
        PtexReader::open(fixtures::ptex_dir().join("disney/triangle/triangle.ptx")).unwrap();
    assert_eq!(
        tri.read_all_faces().unwrap(),
        disney.read_all_faces().unwrap()
    );
}

/// OpenUSD's `_force_tris` file has non-square triangle faces (the reference crashes on its
/// reductions): it must be refused cleanly.
#[test]
fn non_square_triangle_faces_are_refused() {
    if fixtures::shared_fixtures("reads a reference triangle file").is_none() {
        return;
    }
    let p = fixtures::ptex_dir()
        .join("openusd/imaging__hdSt__testHdStPtexTetrahedron__tetrahedron_quads_force_tris.ptx");
    let msg = PtexReader::open(&p).err().expect("must fail").to_string();
    assert!(msg.contains("not square"), "{msg}");
    assert!(msg.contains("face "), "{msg}");
}

#[test]
fn usage_errors_are_reported_not_panicked() {
    if fixtures::shared_fixtures("reads reference cube and triangle files").is_none() {
        return;
    }
    let r = PtexReader::open(fixtures::ptex_dir().join("generated/cube_rgb8.ptx")).unwrap();
    assert!(r.face_data(6).is_err());
    assert!(r.face_data_at(0, Res::new(4, 3)).is_err()); // enlargement of an 8×8 face
    assert!(r.face_data_at(0, Res::new(-1, 0)).is_err());
    assert!(r.constant_value(99).is_empty());
    let t = PtexReader::open(fixtures::ptex_dir().join("disney/triangle/triangle.ptx")).unwrap();
    let fr = t.face_infos()[0].res;
    assert!(t.face_data_at(0, Res::new(fr.ulog2 - 1, fr.vlog2)).is_err());
}

/// Every request a face can make: its own res, each square reduction down to 1×1 (stored or
/// computed), one anisotropic one, and an enlargement (an error, but for a constant face).
fn requests(r: &PtexReader) -> Vec<(usize, Res)> {
    let mut reqs = Vec::new();
    for (f, fi) in r.face_infos().iter().enumerate() {
        let (u, v) = (fi.res.ulog2, fi.res.vlog2);
        for l in 0..=u.min(v) {
            reqs.push((f, Res::new(u - l, v - l)));
        }
        if u > 0 {
            reqs.push((f, Res::new(u - 1, v)));
        }
        reqs.push((f, Res::new(u + 1, v)));
    }
    reqs
}

/// [`PtexReader::face_data_many`] against `face_data_at` one request at a time, in the file's
/// order, reversed (runs read backwards still hold each block once) and with each request
/// twice: the same data, and an error where one request is bad.
fn check_batched(r: &PtexReader, name: &str) {
    let reqs = requests(r);
    let (ok, bad): (Vec<_>, Vec<_>) = reqs
        .iter()
        .partition(|&&(f, res)| r.face_data_at(f, res).is_ok());
    let want: Vec<_> = ok
        .iter()
        .map(|&&(f, res)| r.face_data_at(f, res).unwrap())
        .collect();
    let ok: Vec<(usize, Res)> = ok.into_iter().copied().collect();
    assert_eq!(r.face_data_many(&ok).unwrap(), want, "{name}");
    let rev: Vec<_> = ok.iter().rev().copied().collect();
    let mut want_rev = want.clone();
    want_rev.reverse();
    assert_eq!(r.face_data_many(&rev).unwrap(), want_rev, "{name} reversed");
    let twice: Vec<_> = ok.iter().flat_map(|&q| [q, q]).collect();
    let got = r.face_data_many(&twice).unwrap();
    assert!(
        got.chunks(2)
            .zip(&want)
            .all(|(g, w)| g[0] == *w && g[1] == *w),
        "{name} twice"
    );
    let all_constant = r.face_infos().iter().all(|fi| fi.is_constant());
    assert!(!bad.is_empty() || all_constant, "{name}: no bad request");
    for &&(f, res) in &bad {
        let e = r.face_data_many(&[ok[0], (f, res)]).unwrap_err();
        assert!(e.to_string().contains(&format!("face {f}")), "{name}: {e}");
    }
}

/// Batched reads give what single reads give on every reference fixture the reader accepts,
/// premultiplied or not (level 0 and stored reductions, constant, tiled and edited faces).
#[test]
fn batched_face_reads_match_single_reads() {
    if fixtures::shared_fixtures("reads every reference fixture").is_none() {
        return;
    }
    let mut checked = 0;
    for path in fixtures::ptex_files(&[".ptx"]) {
        for premultiply in [false, true] {
            let Ok(r) = PtexReader::open_with(&path, ReadOptions { premultiply }) else {
                continue;
            };
            if (0..r.nfaces()).any(|f| r.face_data(f).is_err()) {
                continue;
            }
            check_batched(&r, &path.display().to_string());
            checked += 1;
        }
    }
    assert!(checked >= 24, "only {checked} fixtures read");
}

/// The same on a file written here (no shared fixtures needed): mixed resolutions with stored
/// reductions, a constant face, and blocks small enough that many share one run.
#[test]
fn batched_face_reads_match_single_reads_on_a_written_file() {
    use ptex::format::{DataType, FaceInfo, MeshType};
    use ptex::write::{encode_ptex, FaceInput, TextureSpec};
    let mut spec = TextureSpec::new(MeshType::Quad, DataType::U8, 4);
    spec.alpha_channel = Some(3);
    spec.mipmaps = true;
    let sizes = [(4, 4), (2, 5), (6, 3), (3, 3), (5, 5), (2, 2)];
    let data: Vec<Vec<u8>> = (0..24)
        .map(|f| {
            let (u, v) = sizes[f % sizes.len()];
            let n = (1usize << u) * (1usize << v) * 4;
            (0..n).map(|k| ((k * 7 + f * 31) % 251) as u8).collect()
        })
        .collect();
    let faces: Vec<FaceInput> = (0..24)
        .map(|f| {
            let (u, v) = sizes[f % sizes.len()];
            let info = FaceInfo {
                res: Res::new(u, v),
                ..FaceInfo::default()
            };
            if f == 5 {
                FaceInput::constant(info, vec![9, 8, 7, 255])
            } else {
                FaceInput::texels(info, data[f].clone())
            }
        })
        .collect();
    let bytes = encode_ptex(&spec, &faces, &[]).unwrap();
    let file = std::env::temp_dir().join(format!("ptex-batched-{}.ptx", std::process::id()));
    std::fs::write(&file, &bytes).unwrap();
    for premultiply in [false, true] {
        let r = PtexReader::open_with(&file, ReadOptions { premultiply }).unwrap();
        assert!(r.level_infos().len() > 2, "reductions stored");
        check_batched(&r, "written");
    }
    let _ = std::fs::remove_file(&file);
}
