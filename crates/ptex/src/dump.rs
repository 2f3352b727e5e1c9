//! Describing a .ptx file (`ptexpack info`): a readable summary and a JSON dump in the schema
//! of the reference dumps (fixtures' `*.dump.json`).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use rayon::prelude::*;
use serde_json::{json, Map, Value};

use crate::format::{DataType, FaceInfo, MeshType, MetaValue, Res};
use crate::read::PtexReader;
use crate::PtexError;

/// What `dump_json` includes.
#[derive(Debug, Clone, Copy)]
pub struct DumpOptions {
    /// Include `texels` arrays for face data of at most this many texels (None: no arrays).
    pub texel_limit: Option<usize>,
}

/// A number as the reference dumps print it: integers as integers, floats with 9 significant
/// digits (which round-trips every f32).
fn num(dt: DataType, bytes: &[u8]) -> Value {
    match dt {
        DataType::U8 => json!(bytes[0]),
        DataType::U16 => json!(u16::from_le_bytes([bytes[0], bytes[1]])),
        DataType::Half | DataType::F32 => float9(crate::utils::value_to_f32(dt, bytes) as f64),
    }
}

fn float9(x: f64) -> Value {
    if !x.is_finite() {
        return Value::String(format!("{x}"));
    }
    let short: f64 = format!("{x:.8e}").parse().unwrap_or(x);
    serde_json::Number::from_f64(short)
        .map(Value::Number)
        .unwrap_or(Value::Null)
}

fn values(dt: DataType, data: &[u8]) -> Value {
    Value::Array(data.chunks_exact(dt.size()).map(|c| num(dt, c)).collect())
}

fn res_json(r: Res) -> Value {
    json!([r.ulog2, r.vlog2])
}

/// The reductions the reference dumps list for a face: (u−k, v−k) for k = 1..min, then
/// (u−1, v) and (u, v−1) for quads.
pub fn dump_reductions(res: Res, quad: bool) -> Vec<Res> {
    let mut out = Vec::new();
    let kmax = res.ulog2.min(res.vlog2);
    for k in 1..=kmax {
        out.push(Res::new(res.ulog2 - k, res.vlog2 - k));
    }
    if quad {
        if res.ulog2 > 0 {
            out.push(Res::new(res.ulog2 - 1, res.vlog2));
        }
        if res.vlog2 > 0 {
            out.push(Res::new(res.ulog2, res.vlog2 - 1));
        }
    }
    out
}

fn meta_json(key: &str, v: &MetaValue, raw: Option<&[u8]>) -> Value {
    let bytes = raw.map(<[u8]>::to_vec).unwrap_or_else(|| v.to_bytes());
    let t = v.data_type();
    let mut m = Map::new();
    m.insert("key".into(), json!(key));
    m.insert("type".into(), json!(t.name()));
    match v {
        MetaValue::String(s) => {
            m.insert("value".into(), json!(s));
            m.insert("size".into(), json!(bytes.len()));
        }
        _ => {
            m.insert("count".into(), json!(bytes.len() / t.element_size()));
            m.insert("size".into(), json!(bytes.len()));
            m.insert("crc32".into(), json!(crc32fast::hash(&bytes)));
            let vals: Vec<Value> = match v {
                MetaValue::Int8(a) => a.iter().map(|&x| json!(x)).collect(),
                MetaValue::Int16(a) => a.iter().map(|&x| json!(x)).collect(),
                MetaValue::Int32(a) => a.iter().map(|&x| json!(x)).collect(),
                MetaValue::Float(a) => a.iter().map(|&x| float9(x as f64)).collect(),
                MetaValue::Double(a) => a.iter().map(|&x| json!(x)).collect(),
                MetaValue::String(_) => Vec::new(),
            };
            m.insert("values".into(), Value::Array(vals));
        }
    }
    Value::Object(m)
}

/// Per-face data part of the dump (shared by `faces` and `faces_premultiplied`).
fn face_data_json(
    r: &PtexReader,
    f: usize,
    opts: DumpOptions,
    m: &mut Map<String, Value>,
) -> Result<(), PtexError> {
    let pf = r.pixel_format();
    let dt = pf.data_type;
    let info = r.face_infos()[f];
    m.insert("constval".into(), values(dt, r.constant_value(f)));
    let full = r.face_data(f)?;
    m.insert("crc32".into(), json!(crc32fast::hash(&full)));
    let wants = |n: usize| opts.texel_limit.is_some_and(|l| n <= l);
    if wants(info.res.size()) {
        m.insert("texels".into(), values(dt, &full));
    }
    drop(full);
    let quad = r.info().mesh_type == MeshType::Quad;
    let mut reds = Vec::new();
    for res in dump_reductions(info.res, quad) {
        let data = r.face_data_at(f, res)?.to_vec(pf.pixel_size());
        let mut rm = Map::new();
        rm.insert("res".into(), res_json(res));
        rm.insert("crc32".into(), json!(crc32fast::hash(&data)));
        if wants(res.size()) {
            rm.insert("texels".into(), values(dt, &data));
        }
        reds.push(Value::Object(rm));
    }
    if !reds.is_empty() {
        m.insert("reductions".into(), Value::Array(reds));
    }
    Ok(())
}

fn face_json(r: &PtexReader, f: usize, opts: DumpOptions) -> Result<Value, PtexError> {
    let info: FaceInfo = r.face_infos()[f];
    let mut m = Map::new();
    m.insert("id".into(), json!(f));
    m.insert("res".into(), res_json(info.res));
    m.insert("adjfaces".into(), json!(info.adjfaces));
    let adjedges: Vec<usize> = (0..4).map(|e| info.adjedge(e)).collect();
    m.insert("adjedges".into(), json!(adjedges));
    m.insert("adjedges_byte".into(), json!(info.adjedges));
    m.insert("flags".into(), json!(info.flags));
    m.insert("constant".into(), json!(info.is_constant()));
    m.insert("subface".into(), json!(info.is_subface()));
    m.insert("nbconstant".into(), json!(info.is_nb_constant()));
    m.insert("hasedits".into(), json!(info.has_edits()));
    let st = r.face_storage(f)?;
    m.insert("storage".into(), json!(st.kind.name()));
    if let Some(tr) = st.tile_res {
        m.insert("tileres".into(), res_json(tr));
        m.insert("ntiles".into(), json!(st.ntiles));
        m.insert("constant_tiles".into(), json!(st.constant_tiles));
    }
    face_data_json(r, f, opts, &mut m)?;
    Ok(Value::Object(m))
}

/// The whole-file dump in the reference schema. `premult` is the same file opened with
/// premultiply = true; it adds `faces_premultiplied` for files with alpha.
pub fn dump_json(
    r: &PtexReader,
    premult: Option<&PtexReader>,
    opts: DumpOptions,
) -> Result<Value, PtexError> {
    let h = r.header();
    let e = r.ext_header();
    let info = r.info();
    let mut root = Map::new();
    root.insert(
        "file".into(),
        json!(r
            .path()
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()),
    );
    root.insert(
        "library".into(),
        json!(concat!("ptexpack ", env!("CARGO_PKG_VERSION"))),
    );
    root.insert(
        "header".into(),
        json!({
            "magic": h.magic, "version": h.version, "minorversion": h.minorversion,
            "meshtype": h.meshtype, "datatype": h.datatype, "alphachan": h.alphachan,
            "nchannels": h.nchannels, "nlevels": h.nlevels, "nfaces": h.nfaces,
            "extheadersize": h.extheadersize, "faceinfosize": h.faceinfosize,
            "constdatasize": h.constdatasize, "levelinfosize": h.levelinfosize,
            "leveldatasize": h.leveldatasize, "metadatazipsize": h.metadatazipsize,
            "metadatamemsize": h.metadatamemsize,
        }),
    );
    root.insert(
        "extheader".into(),
        json!({
            "ubordermode": e.ubordermode, "pad": e.pad, "vbordermode": e.vbordermode,
            "edgefiltermode": e.edgefiltermode, "lmdheaderzipsize": e.lmdheaderzipsize,
            "lmdheadermemsize": e.lmdheadermemsize, "lmddatasize": e.lmddatasize,
            "editdatasize": e.editdatasize, "editdatapos": e.editdatapos,
        }),
    );
    let levels: Vec<Value> = r
        .level_infos()
        .iter()
        .map(|l| {
            json!({"leveldatasize": l.leveldatasize, "levelheadersize": l.levelheadersize,
                   "nfaces": l.nfaces})
        })
        .collect();
    root.insert("levels".into(), Value::Array(levels));
    root.insert(
        "info".into(),
        json!({
            "meshType": info.mesh_type.name(), "dataType": info.data_type.name(),
            "uBorderMode": info.u_border_mode.name(), "vBorderMode": info.v_border_mode.name(),
            "edgeFilterMode": info.edge_filter_mode.name(),
            "alphaChannel": info.alpha_channel.map(|a| a as i64).unwrap_or(-1),
            "numChannels": info.nchannels, "numFaces": info.nfaces,
            "hasEdits": info.has_edits, "hasMipMaps": info.has_mipmaps,
        }),
    );
    let meta: Vec<Value> = r
        .meta()
        .iter()
        .enumerate()
        .map(|(i, m)| meta_json(&m.key, &m.value, r.meta_raw(i)))
        .collect();
    root.insert("metadata".into(), Value::Array(meta));
    let faces = (0..info.nfaces)
        .into_par_iter()
        .map(|f| face_json(r, f, opts))
        .collect::<Result<Vec<_>, _>>()?;
    root.insert("faces".into(), Value::Array(faces));
    if let (Some(p), Some(_)) = (premult, info.alpha_channel) {
        let faces = (0..info.nfaces)
            .into_par_iter()
            .map(|f| {
                let mut m = Map::new();
                m.insert("id".into(), json!(f));
                face_data_json(p, f, opts, &mut m).map(|_| Value::Object(m))
            })
            .collect::<Result<Vec<_>, _>>()?;
        root.insert("faces_premultiplied".into(), Value::Array(faces));
    }
    Ok(Value::Object(root))
}

fn bytes_human(n: u64) -> String {
    const UNITS: [&str; 4] = ["B", "KiB", "MiB", "GiB"];
    let mut x = n as f64;
    let mut u = 0;
    while x >= 1024.0 && u + 1 < UNITS.len() {
        x /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{x:.1} {}", UNITS[u])
    }
}

/// A readable multi-line summary of a .ptx file: type, channels, faces, resolution histogram,
/// levels, meta keys, memory.
pub fn summary(r: &PtexReader, file_size: u64) -> String {
    let h = r.header();
    let info = r.info();
    let pf = r.pixel_format();
    let faces = r.face_infos();
    let mut s = String::new();
    let name = r.path().display();
    let _ = writeln!(
        s,
        "{name}: Ptex {}.{}, {} mesh, {} faces, {} x {} channel{}{}",
        h.version,
        h.minorversion,
        info.mesh_type.name(),
        info.nfaces,
        info.data_type.name(),
        info.nchannels,
        if info.nchannels == 1 { "" } else { "s" },
        match info.alpha_channel {
            Some(a) => format!(" (alpha = channel {a})"),
            None => String::new(),
        }
    );
    let _ = writeln!(
        s,
        "  borders: u {}, v {}; edge filter: {}; edits: {}",
        info.u_border_mode.name(),
        info.v_border_mode.name(),
        info.edge_filter_mode.name(),
        if info.has_edits { "yes" } else { "no" }
    );
    let counts = |flag: fn(&FaceInfo) -> bool| faces.iter().filter(|f| flag(f)).count();
    let _ = writeln!(
        s,
        "  faces: {} constant ({} nbconstant), {} subfaces, {} tiled",
        counts(FaceInfo::is_constant),
        counts(FaceInfo::is_nb_constant),
        counts(FaceInfo::is_subface),
        (0..faces.len())
            .filter(|&f| r.face_storage(f).is_ok_and(|st| st.tile_res.is_some()))
            .count()
    );
    let mut hist: BTreeMap<(i8, i8), usize> = BTreeMap::new();
    for f in faces {
        *hist.entry((f.res.ulog2, f.res.vlog2)).or_default() += 1;
    }
    let _ = writeln!(s, "  resolutions:");
    for ((u, v), n) in &hist {
        let _ = writeln!(s, "    {:>5} x {:<5} {n:>7}", 1u64 << u, 1u64 << v);
    }
    let lv: Vec<String> = r
        .level_infos()
        .iter()
        .map(|l| l.nfaces.to_string())
        .collect();
    let _ = writeln!(
        s,
        "  levels: {} (faces per level: {}); level data {}",
        lv.len(),
        lv.join("/"),
        bytes_human(h.leveldatasize)
    );
    let full: u64 = faces
        .iter()
        .map(|f| f.res.size() as u64 * pf.pixel_size() as u64)
        .sum();
    let _ = writeln!(
        s,
        "  memory: {} of full-res texels, {} on disk ({:.1}:1)",
        bytes_human(full),
        bytes_human(file_size),
        full as f64 / file_size.max(1) as f64
    );
    if r.meta().is_empty() {
        let _ = writeln!(s, "  meta data: none");
    } else {
        let _ = writeln!(s, "  meta data:");
        for m in r.meta() {
            let desc = match &m.value {
                MetaValue::String(v) => {
                    let short: String = v.chars().take(48).collect();
                    let more = if short.len() < v.len() { "..." } else { "" };
                    format!("string {short:?}{more}")
                }
                v => {
                    let t = v.data_type();
                    format!("{} x {}", t.name(), v.to_bytes().len() / t.element_size())
                }
            };
            let _ = writeln!(s, "    {:<24} {desc}", m.key);
        }
    }
    s
}
