//! Output stage, **glb writer** (DESIGN.md §5 "mesh"): the Ptex faces as a binary glTF 2.0 that
//! an engine can draw, each vertex carrying its face-frame uv and its Ptex face id.
//!
//! Layout of every file:
//! * one scene → one node → one mesh → one triangle-list primitive (`mode` 4), no material
//!   (with the atlas runtime: one material whose `baseColorTexture` is the atlas as an
//!   embedded PNG through `TEXCOORD_1`, [`write_glb_with`]); `asset.generator` = [`WRITER`].
//! * per face, in the order given, unshared vertices: a quad face has 4, its corners at uv
//!   (0,0), (1,0), (1,1), (0,1), and the triangles (v0, v1, v2), (v0, v2, v3); a triangle-mesh
//!   face has 3 at uv (0,0), (1,0), (0,1) and the triangle (v0, v1, v2). Counter-clockwise
//!   when the corners are (they follow the polygon's own order).
//! * attributes, one tightly packed buffer view each, in this order in the BIN chunk:
//!   `POSITION` (FLOAT VEC3, with min/max), `NORMAL` (FLOAT VEC3, only with
//!   [`GlbOptions::normals`]), `TEXCOORD_0` (FLOAT VEC2, the face-frame uv), `TEXCOORD_1`
//!   (FLOAT VEC2, the atlas runtime's uv; only with it, and then every quad face is written as
//!   its two triangles' 6 vertices), `_FACEID` (FLOAT SCALAR, the Ptex face id), then the
//!   indices (UNSIGNED_INT SCALAR).
//!
//! `_FACEID` is FLOAT because glTF 2.0 forbids UNSIGNED_INT for vertex attributes (the Khronos
//! validator reports MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_UNSIGNED_INT as an error) and a
//! normalized or 16-bit integer would not reach the face counts of real assets. f32 holds every
//! integer up to 2^24 exactly, so ids up to [`MAX_FACE_ID`] are accepted; a shader reads it
//! as `u32(round(id))` (flat interpolation keeps it exact).

use serde_json::json;

use mesh::topology::Topology;
use ptex::format::MeshType;

use super::{OutputError, OutputErrorKind, WRITER};

/// The largest face id a FLOAT `_FACEID` holds exactly (2^24).
pub const MAX_FACE_ID: u32 = 1 << 24;

/// One Ptex face to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlbFace {
    /// The Ptex face id, written as `_FACEID` on each of its vertices (≤ [`MAX_FACE_ID`]).
    pub face_id: u32,
    /// Positions of the uv corners (0,0), (1,0), (1,1), (0,1) (as
    /// [`PtexFace::corners`](mesh::topology::PtexFace::corners)). A triangle face uses
    /// the first three: (0,0), (1,0), (0,1).
    pub corners: [[f32; 3]; 4],
    /// A triangle-mesh face (3 vertices, 1 triangle) rather than a quad face.
    pub triangle: bool,
    /// The atlas runtime's uv (0..1 of the atlas, t down its rows) of the quad's triangles'
    /// corners, (v0, v1, v2) then (v0, v2, v3): the face is then written as those 6 vertices
    /// with `TEXCOORD_1` (a chart border may split the quad along its diagonal). Every face
    /// has it, or none.
    pub atlas_uv: Option<[[f32; 2]; 6]>,
}

/// How [`write_glb`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GlbOptions {
    /// Also write `NORMAL`: the face's flat unit normal on its vertices (quad: the cross
    /// product of the diagonals; a face with no area gets (0, 0, 1), since glTF wants unit
    /// normals).
    pub normals: bool,
}

/// The faces of a topology, face id = index, as [`write_glb`] takes them.
pub fn faces_from_topology(topology: &Topology) -> Vec<GlbFace> {
    let triangle = topology.mesh_type == MeshType::Triangle;
    topology
        .faces
        .iter()
        .enumerate()
        .map(|(i, f)| GlbFace {
            face_id: i as u32,
            corners: f.corners,
            triangle,
            atlas_uv: None,
        })
        .collect()
}

const GLB_MAGIC: u32 = 0x4654_6C67; // "glTF"
const GLB_VERSION: u32 = 2;
const CHUNK_JSON: u32 = 0x4E4F_534A; // "JSON"
const CHUNK_BIN: u32 = 0x004E_4942; // "BIN\0"
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const TRIANGLES: u32 = 4;

const QUAD_UV: [[f32; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
const TRIANGLE_UV: [[f32; 2]; 3] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];

/// Encodes `faces` as a complete .glb file (layout in the module documentation). Errors: no
/// faces, a face id above [`MAX_FACE_ID`], a non-finite position (JSON min/max cannot hold
/// it), or more than 4 GiB of data; the error names the face index in `faces`.
pub fn write_glb(faces: &[GlbFace], options: &GlbOptions) -> Result<Vec<u8>, OutputError> {
    write_glb_with(faces, options, None)
}

/// As [`write_glb`]; with `preview` (a PNG, sRGB: the atlas runtime's texture), the
/// primitive gets a standard material whose `baseColorTexture` is that image, embedded, read
/// through `TEXCOORD_1`, so the file opens textured in any glTF viewer.
pub fn write_glb_with(
    faces: &[GlbFace],
    options: &GlbOptions,
    preview: Option<&[u8]>,
) -> Result<Vec<u8>, OutputError> {
    let bad = |msg: String| -> OutputError { OutputErrorKind::InvalidMesh(msg).into() };
    if faces.is_empty() {
        return Err(bad("no faces to write".into()));
    }
    let atlas = faces[0].atlas_uv.is_some();
    let mut vertex_count = 0u64;
    let mut index_count = 0u64;
    for (i, f) in faces.iter().enumerate() {
        if f.atlas_uv.is_some() != atlas || (atlas && f.triangle) {
            return Err(bad(format!(
                "face {i}: atlas uvs on some quad faces only (all or none, quads only)"
            )));
        }
        if f.face_id > MAX_FACE_ID {
            return Err(bad(format!(
                "face {i}: face id {} is above {MAX_FACE_ID}, the largest a FLOAT _FACEID holds exactly",
                f.face_id
            )));
        }
        let n = corner_count(f);
        if let Some(c) = f.corners[..n].iter().flatten().find(|c| !c.is_finite()) {
            return Err(bad(format!("face {i} (id {}): position {c}", f.face_id)));
        }
        vertex_count += if atlas { 6 } else { n as u64 };
        index_count += if f.triangle { 3 } else { 6 };
    }

    // Checked before anything is built: the .glb length field is u32, and so are the indices.
    // Header, chunk headers and the JSON (a few KiB) need room too.
    let vertex_bytes = if options.normals { 36 } else { 24 } + if atlas { 8 } else { 0 };
    let bin_len = vertex_count * vertex_bytes + index_count * 4;
    if bin_len > u32::MAX as u64 - (1 << 20) {
        return Err(bad(format!(
            "{bin_len} bytes of geometry; a .glb holds less than 4 GiB"
        )));
    }

    // Attribute data, one stream each.
    let mut positions = Vec::with_capacity(vertex_count as usize * 12);
    let mut normals = Vec::new();
    let mut uvs = Vec::with_capacity(vertex_count as usize * 8);
    let mut atlas_uvs = Vec::new();
    let mut ids = Vec::with_capacity(vertex_count as usize * 4);
    let mut indices = Vec::with_capacity(index_count as usize * 4);
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    let mut base = 0u32;
    for f in faces {
        let normal = face_normal(f);
        let face_uv: &[[f32; 2]] = if f.triangle { &TRIANGLE_UV } else { &QUAD_UV };
        // With atlas uvs, the two triangles' corners (0, 1, 2, 0, 2, 3) unshared.
        let order: &[usize] = match (&f.atlas_uv, f.triangle) {
            (Some(_), _) => &[0, 1, 2, 0, 2, 3],
            (None, true) => &[0, 1, 2],
            (None, false) => &[0, 1, 2, 3],
        };
        if let Some(a) = &f.atlas_uv {
            for c in a.iter().flatten() {
                atlas_uvs.extend_from_slice(&c.to_le_bytes());
            }
        }
        for (p, uv) in order.iter().map(|&k| (&f.corners[k], &face_uv[k])) {
            for a in 0..3 {
                positions.extend_from_slice(&p[a].to_le_bytes());
                min[a] = min[a].min(p[a]);
                max[a] = max[a].max(p[a]);
            }
            if options.normals {
                for c in normal {
                    normals.extend_from_slice(&c.to_le_bytes());
                }
            }
            for c in uv {
                uvs.extend_from_slice(&c.to_le_bytes());
            }
            ids.extend_from_slice(&(f.face_id as f32).to_le_bytes());
        }
        let tris: &[u32] = match (atlas, f.triangle) {
            (true, _) => &[0, 1, 2, 3, 4, 5],
            (false, true) => &[0, 1, 2],
            (false, false) => &[0, 1, 2, 0, 2, 3],
        };
        for &t in tris {
            indices.extend_from_slice(&(base + t).to_le_bytes());
        }
        base += order.len() as u32;
    }

    // BIN chunk: the streams back to back; every element is 4-byte, so each view is aligned.
    let mut streams: Vec<(&str, &[u8], &str)> = vec![("POSITION", &positions, "VEC3")];
    if options.normals {
        streams.push(("NORMAL", &normals, "VEC3"));
    }
    streams.push(("TEXCOORD_0", &uvs, "VEC2"));
    if atlas {
        streams.push(("TEXCOORD_1", &atlas_uvs, "VEC2"));
    }
    streams.push(("_FACEID", &ids, "SCALAR"));
    debug_assert_eq!(
        streams.iter().map(|s| s.1.len() as u64).sum::<u64>() + indices.len() as u64,
        bin_len
    );

    let mut buffer_views = Vec::new();
    let mut accessors = Vec::new();
    let mut attributes = serde_json::Map::new();
    let mut bin = Vec::with_capacity(bin_len as usize);
    for (i, (name, data, ty)) in streams.iter().enumerate() {
        buffer_views.push(json!({
            "buffer": 0,
            "byteOffset": bin.len(),
            "byteLength": data.len(),
            "target": ARRAY_BUFFER,
        }));
        let mut accessor = json!({
            "bufferView": i,
            "componentType": FLOAT,
            "count": vertex_count,
            "type": ty,
        });
        if *name == "POSITION" {
            // Required by glTF for POSITION. Widened to f64 first: serde_json writes an f32 as
            // its shortest f32 text ("0.1"), which a validator reading doubles sees as a value
            // the data does not hold; the f64 text of the same number matches exactly.
            accessor["min"] = json!(min.map(f64::from));
            accessor["max"] = json!(max.map(f64::from));
        }
        accessors.push(accessor);
        attributes.insert(name.to_string(), json!(i));
        bin.extend_from_slice(data);
    }
    buffer_views.push(json!({
        "buffer": 0,
        "byteOffset": bin.len(),
        "byteLength": indices.len(),
        "target": ELEMENT_ARRAY_BUFFER,
    }));
    accessors.push(json!({
        "bufferView": streams.len(),
        "componentType": UNSIGNED_INT,
        "count": index_count,
        "type": "SCALAR",
    }));
    bin.extend_from_slice(&indices);
    let preview = preview.filter(|_| atlas);
    if let Some(png) = preview {
        // The image's view starts 4-byte aligned (the indices are 4-byte words).
        buffer_views.push(json!({
            "buffer": 0,
            "byteOffset": bin.len(),
            "byteLength": png.len(),
        }));
        bin.extend_from_slice(png);
    }

    let mut doc = json!({
        "asset": { "version": "2.0", "generator": WRITER },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{
            "name": "ptex faces",
            "primitives": [{
                "attributes": attributes,
                "indices": streams.len(),
                "mode": TRIANGLES,
            }],
            "extras": {
                "_FACEID": "Ptex face id per vertex, FLOAT holding an exact integer",
                "TEXCOORD_0": "face-frame uv: (0,0), (1,0), (1,1), (0,1) at the face corners",
                "TEXCOORD_1": "the atlas runtime's uv (with --runtime atlas only)",
            },
        }],
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": buffer_views,
        "accessors": accessors,
    });
    if preview.is_some() {
        const LINEAR: u32 = 9729;
        const LINEAR_MIPMAP_LINEAR: u32 = 9987;
        const CLAMP_TO_EDGE: u32 = 33071;
        doc["images"] = json!([{ "bufferView": streams.len() + 1, "mimeType": "image/png" }]);
        doc["samplers"] = json!([{
            "magFilter": LINEAR, "minFilter": LINEAR_MIPMAP_LINEAR,
            "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE,
        }]);
        doc["textures"] = json!([{ "source": 0, "sampler": 0 }]);
        doc["materials"] = json!([{
            "name": "atlas preview",
            "pbrMetallicRoughness": {
                "baseColorTexture": { "index": 0, "texCoord": 1 },
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0,
            },
        }]);
        doc["meshes"][0]["primitives"][0]["material"] = json!(0);
    }
    // serde_json's map is ordered by key, so the text is deterministic.
    let mut json_bytes = serde_json::to_vec(&doc).map_err(|e| bad(format!("JSON: {e}")))?;

    // JSON padded with spaces, BIN with zeros, both to 4 bytes (glTF 2.0 GLB chunks).
    json_bytes.resize(json_bytes.len().next_multiple_of(4), b' ');
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let total32 = u32::try_from(total)
        .map_err(|_| bad(format!("{total} bytes; a .glb holds less than 4 GiB")))?;
    let mut out = Vec::with_capacity(total);
    for v in [GLB_MAGIC, GLB_VERSION, total32] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
    out.extend_from_slice(&bin);
    Ok(out)
}

fn corner_count(f: &GlbFace) -> usize {
    if f.triangle {
        3
    } else {
        4
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f64; 3] {
    [
        a[0] as f64 - b[0] as f64,
        a[1] as f64 - b[1] as f64,
        a[2] as f64 - b[2] as f64,
    ]
}

/// Flat unit normal; (0, 0, 1) where the face has no area.
fn face_normal(f: &GlbFace) -> [f32; 3] {
    let c = &f.corners;
    let (a, b) = if f.triangle {
        (sub(c[1], c[0]), sub(c[2], c[0]))
    } else {
        (sub(c[2], c[0]), sub(c[3], c[1]))
    };
    let n = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if !(len > 0.0 && len.is_finite()) {
        return [0.0, 0.0, 1.0];
    }
    [
        (n[0] / len) as f32,
        (n[1] / len) as f32,
        (n[2] / len) as f32,
    ]
}
