//! Mesh input, glTF 2.0 (.gltf / .glb) through the `gltf` crate: triangle primitives become
//! 3-gons of one [`Mesh`] (in a quad-mesh Ptex file each becomes 3 subfaces).
//!
//! What is read, in this order:
//! * the default scene, else the first scene: its nodes depth-first (children in order), every
//!   node with a mesh contributing all of that mesh's primitives in order, positions transformed
//!   to world space by the node's global transform (a mesh instanced twice appears twice; a
//!   mirroring transform reverses the winding so that faces stay counter-clockwise outside);
//! * a file without scenes: every mesh in document order, untransformed.
//!
//! Primitives in `TRIANGLES`, `TRIANGLE_STRIP` and `TRIANGLE_FAN` mode are read; points and
//! lines have no surface and are skipped (counted in [`GltfImport::skipped_primitives`]).
//! glTF splits vertices wherever an attribute other than the position differs (UV seams, hard
//! normals), and primitives never share vertices; [`GltfOptions::weld`] (default on) merges
//! vertices with bit-identical world positions so that the topology sees one connected surface.
//! Triangles with fewer than 3 distinct vertices after welding (strip restarts) are dropped
//! and counted.

use std::collections::HashMap;
use std::path::Path;

use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::mesh::Mode;

use super::{ImageSource, Material, Mesh, MeshError, MeshErrorKind, TextureRef, Wrap};

/// How a glTF file becomes one mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GltfOptions {
    /// Merge vertices with identical positions (after transforms). Default true.
    pub weld: bool,
    /// Apply the node transforms of the scene. Default true.
    pub transforms: bool,
}

impl Default for GltfOptions {
    fn default() -> Self {
        Self {
            weld: true,
            transforms: true,
        }
    }
}

/// A loaded glTF mesh and what loading it did.
#[derive(Debug, Clone)]
pub struct GltfImport {
    /// Per-corner `TEXCOORD_0` (glTF's convention: v = 0 is the image's top row) and per
    /// triangle its material, an index into [`GltfImport::materials`].
    pub mesh: Mesh,
    /// The document's materials in order, then (where some primitive has none) the glTF
    /// default material, which has no texture.
    pub materials: Vec<super::Material>,
    /// The document's `extensionsUsed` (bake refuses `KHR_texture_transform`, which it does not
    /// apply).
    pub extensions_used: Vec<String>,
    /// Triangle primitives read (instances counted separately).
    pub primitives: usize,
    /// Point and line primitives skipped.
    pub skipped_primitives: usize,
    /// Triangles dropped because they had fewer than 3 distinct vertices.
    pub dropped_triangles: usize,
}

/// Loads a .gltf or .glb file; external buffers are resolved relative to its folder.
pub fn load_gltf(path: impl AsRef<Path>, options: &GltfOptions) -> Result<GltfImport, MeshError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path)
        .map_err(|e| MeshError::from(MeshErrorKind::Io(e)).with_path(Some(path)))?;
    let mut import =
        parse_gltf(&bytes, path.parent(), options).map_err(|e| e.with_path(Some(path)))?;
    import.mesh.source = Some(path.to_path_buf());
    Ok(import)
}

/// Parses glTF JSON or GLB bytes. `base` is the folder for relative buffer URIs (`None`: only
/// the GLB blob and `data:` URIs can be used).
pub fn parse_gltf(
    bytes: &[u8],
    base: Option<&Path>,
    options: &GltfOptions,
) -> Result<GltfImport, MeshError> {
    precheck(bytes).map_err(content)?;
    // The gltf crate has a few panicking paths on malformed input (checked for below where
    // known); the guard keeps any other one from taking the process down.
    std::panic::catch_unwind(|| parse_checked(bytes, base, options))
        .unwrap_or_else(|_| Err(content("the glTF parser failed on malformed input")))
}

/// Refuses what the `gltf` crate would panic on rather than report, naming the field: a GLB
/// header that declares a length under its own 12 bytes (the GLB reader subtracts the header
/// size unchecked), a primitive whose `POSITION` accessor index is past the accessor list
/// (gltf-json 1.4's validation indexes it unchecked to look at its `min` and `max`), and a
/// material's base colour image with a `bufferView` but no `mimeType`, or with neither a
/// `bufferView` nor a `uri` (gltf 1.4's `Image::source` unwraps both; the glTF spec requires
/// them, but its validation does not check). Anything else malformed is left to `gltf`, which
/// reports it. For every reader of glTF bytes in the workspace (the verifier's `mesh.glb` too).
pub fn precheck(bytes: &[u8]) -> Result<(), String> {
    let le32 = |o: usize| {
        bytes
            .get(o..o + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let json = if bytes.starts_with(b"glTF") {
        if le32(8).is_none_or(|n| n < 12) {
            return Err("the GLB header is truncated or declares a length under 12 bytes".into());
        }
        // The JSON chunk comes first; a malformed one is gltf's to report.
        match (le32(12), bytes.get(16..20)) {
            (Some(n), Some(b"JSON")) => match bytes.get(20..20usize.saturating_add(n)) {
                Some(j) => j,
                None => return Ok(()),
            },
            _ => return Ok(()),
        }
    } else {
        bytes
    };
    // Parsed as gltf-json parses it: typed, unknown fields skipped unread (so bytes that are
    // not UTF-8 there pass here as they pass there), only what the check needs kept. Where
    // this does not parse, gltf does not either and reports why.
    use serde::de::IgnoredAny;
    #[derive(serde::Deserialize)]
    struct Doc {
        #[serde(default)]
        accessors: Vec<IgnoredAny>,
        #[serde(default)]
        meshes: Vec<Mesh>,
        #[serde(default)]
        materials: Vec<Material>,
        #[serde(default)]
        textures: Vec<Texture>,
        #[serde(default)]
        images: Vec<Image>,
    }
    #[derive(serde::Deserialize)]
    struct Material {
        #[serde(default, rename = "pbrMetallicRoughness")]
        pbr: Option<Pbr>,
    }
    #[derive(serde::Deserialize)]
    struct Pbr {
        #[serde(default, rename = "baseColorTexture")]
        base_color: Option<TextureRef>,
    }
    #[derive(serde::Deserialize)]
    struct TextureRef {
        #[serde(default)]
        index: serde_json::Value,
    }
    #[derive(serde::Deserialize)]
    struct Texture {
        #[serde(default)]
        source: serde_json::Value,
    }
    #[derive(serde::Deserialize)]
    struct Image {
        #[serde(default, rename = "bufferView")]
        view: Option<IgnoredAny>,
        #[serde(default, rename = "mimeType")]
        mime_type: Option<IgnoredAny>,
        #[serde(default)]
        uri: Option<IgnoredAny>,
    }
    #[derive(serde::Deserialize)]
    struct Mesh {
        #[serde(default)]
        primitives: Vec<Primitive>,
    }
    #[derive(serde::Deserialize)]
    struct Primitive {
        #[serde(default)]
        attributes: std::collections::BTreeMap<String, serde_json::Value>,
    }
    let Ok(doc) = serde_json::from_slice::<Doc>(json) else {
        return Ok(());
    };
    let accessors = doc.accessors.len();
    for (m, mesh) in doc.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let index = prim.attributes.get("POSITION").and_then(|i| i.as_u64());
            if let Some(i) = index.filter(|&i| i >= accessors as u64) {
                return Err(format!(
                    "meshes[{m}].primitives[{p}].attributes.POSITION is accessor {i}, but the \
                     file has {accessors} accessors"
                ));
            }
        }
    }
    // Indices past their lists are gltf's validation to report.
    let index = |v: &serde_json::Value| v.as_u64().and_then(|i| usize::try_from(i).ok());
    for (m, material) in doc.materials.iter().enumerate() {
        let Some(t) = material.pbr.as_ref().and_then(|p| p.base_color.as_ref()) else {
            continue;
        };
        let Some(i) = index(&t.index)
            .and_then(|t| doc.textures.get(t))
            .and_then(|t| index(&t.source))
        else {
            continue;
        };
        let Some(image) = doc.images.get(i) else {
            continue;
        };
        let what = match (&image.view, &image.mime_type, &image.uri) {
            (Some(_), None, _) => "has a bufferView but no mimeType",
            (None, _, None) => "has neither a uri nor a bufferView",
            _ => continue,
        };
        return Err(format!(
            "materials[{m}]'s base colour texture is images[{i}], which {what}"
        ));
    }
    Ok(())
}

fn content(msg: impl Into<String>) -> MeshError {
    MeshErrorKind::GltfContent(msg.into()).into()
}

type Mat4 = [[f64; 4]; 4]; // column-major, m[col][row]

const IDENTITY: Mat4 = [
    [1., 0., 0., 0.],
    [0., 1., 0., 0.],
    [0., 0., 1., 0.],
    [0., 0., 0., 1.],
];

fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut m = [[0.0; 4]; 4];
    for (c, col) in m.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    m
}

fn det3(m: &Mat4) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2])
        - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2])
        + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2])
}

fn parse_checked(
    bytes: &[u8],
    base: Option<&Path>,
    options: &GltfOptions,
) -> Result<GltfImport, MeshError> {
    let gltf_err = |e| MeshError::from(MeshErrorKind::Gltf(e));
    let ::gltf::Gltf { document, blob } = ::gltf::Gltf::from_slice(bytes).map_err(gltf_err)?;
    let buffers = ::gltf::import_buffers(&document, base, blob).map_err(gltf_err)?;

    // (mesh, transform) in output order.
    let mut instances: Vec<(::gltf::Mesh, Mat4)> = Vec::new();
    match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => {
            let mut seen = vec![false; document.nodes().len()];
            let mut stack: Vec<(::gltf::Node, Mat4)> = scene
                .nodes()
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
                .map(|n| (n, IDENTITY))
                .collect();
            while let Some((node, parent)) = stack.pop() {
                let Some(s) = seen.get_mut(node.index()) else {
                    return Err(content(format!("node {} does not exist", node.index())));
                };
                if std::mem::replace(s, true) {
                    return Err(content(format!(
                        "node {} is reached twice: the node hierarchy is not a tree",
                        node.index()
                    )));
                }
                let local = node.transform().matrix().map(|c| c.map(f64::from));
                let world = if options.transforms {
                    mul(&parent, &local)
                } else {
                    IDENTITY
                };
                if let Some(mesh) = node.mesh() {
                    instances.push((mesh, world));
                }
                stack.extend(
                    node.children()
                        .collect::<Vec<_>>()
                        .into_iter()
                        .rev()
                        .map(|c| (c, world)),
                );
            }
        }
        None => instances.extend(document.meshes().map(|m| (m, IDENTITY))),
    }

    let mut positions: Vec<[f32; 3]> = Vec::new();
    let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
    // Without welding, primitives of one instance that share a POSITION accessor share its
    // vertices: (instance, accessor) → mesh vertex of each accessor element.
    let mut shared: HashMap<(usize, usize), Vec<u32>> = HashMap::new();
    let mut triangles: Vec<u32> = Vec::new();
    let mut corner_uvs: Vec<Option<[f32; 2]>> = Vec::new();
    let mut tri_materials: Vec<u32> = Vec::new();
    let default_material = document.materials().len() as u32;
    let mut import = GltfImport {
        materials: Vec::new(),
        extensions_used: document.extensions_used().map(str::to_string).collect(),
        mesh: Mesh::default(),
        primitives: 0,
        skipped_primitives: 0,
        dropped_triangles: 0,
    };

    for (instance, (mesh, m)) in instances.iter().enumerate() {
        let flip = det3(m) < 0.0;
        for prim in mesh.primitives() {
            let at = |msg: &str| {
                content(format!(
                    "mesh {}, primitive {}: {msg}",
                    mesh.index(),
                    prim.index()
                ))
            };
            match prim.mode() {
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => {}
                _ => {
                    import.skipped_primitives += 1;
                    continue;
                }
            }
            let pos_acc = prim
                .get(&::gltf::Semantic::Positions)
                .ok_or_else(|| at("no POSITION attribute"))?;
            if pos_acc.data_type() != DataType::F32 || pos_acc.dimensions() != Dimensions::Vec3 {
                return Err(at("POSITION is not a float VEC3 accessor"));
            }
            check_accessor(&pos_acc, 12, &buffers).map_err(|m| at(&m))?;
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.0.as_slice()));
            let local: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| at("POSITION data lies outside its buffer"))?
                .collect();
            if local.len() != pos_acc.count() {
                return Err(at("POSITION data lies outside its buffer"));
            }
            let indices: Vec<u32> = match prim.indices() {
                Some(acc) => {
                    if !matches!(
                        acc.data_type(),
                        DataType::U8 | DataType::U16 | DataType::U32
                    ) || acc.dimensions() != Dimensions::Scalar
                    {
                        return Err(at("the index accessor is not an unsigned integer SCALAR"));
                    }
                    check_accessor(&acc, acc.size(), &buffers).map_err(|m| at(&m))?;
                    let idx: Vec<u32> = reader
                        .read_indices()
                        .ok_or_else(|| at("index data lies outside its buffer"))?
                        .into_u32()
                        .collect();
                    if idx.len() != acc.count() {
                        return Err(at("index data lies outside its buffer"));
                    }
                    idx
                }
                None => {
                    (0..u32::try_from(local.len()).map_err(|_| at("too many vertices"))?).collect()
                }
            };
            let uvs: Option<Vec<[f32; 2]>> = match prim.get(&::gltf::Semantic::TexCoords(0)) {
                None => None,
                Some(acc) => {
                    let size = match acc.data_type() {
                        DataType::F32 => 4,
                        DataType::U16 => 2,
                        DataType::U8 => 1,
                        _ => 0,
                    };
                    if size == 0 || acc.dimensions() != Dimensions::Vec2 {
                        return Err(at("TEXCOORD_0 is not a float or normalized VEC2 accessor"));
                    }
                    check_accessor(&acc, 2 * size, &buffers).map_err(|m| at(&m))?;
                    let uv: Vec<[f32; 2]> = reader
                        .read_tex_coords(0)
                        .ok_or_else(|| at("TEXCOORD_0 data lies outside its buffer"))?
                        .into_f32()
                        .collect();
                    if uv.len() != local.len() {
                        return Err(at(&format!(
                            "TEXCOORD_0 has {} elements, POSITION {}",
                            uv.len(),
                            local.len()
                        )));
                    }
                    if let Some(i) = uv.iter().position(|t| !t.iter().all(|c| c.is_finite())) {
                        return Err(at(&format!("vertex {i} has a non-finite TEXCOORD_0")));
                    }
                    Some(uv)
                }
            };
            let material = prim
                .material()
                .index()
                .map_or(default_material, |i| i as u32);
            import.primitives += 1;

            // Local vertex → mesh vertex.
            let map = match shared.get(&(instance, pos_acc.index())) {
                Some(map) if !options.weld => map.clone(),
                _ => {
                    let mut map = Vec::with_capacity(local.len());
                    for (i, p) in local.iter().enumerate() {
                        let w = transform(m, *p);
                        if !w.iter().all(|c| c.is_finite()) {
                            return Err(at(&format!("vertex {i} has a non-finite position {w:?}")));
                        }
                        let next =
                            u32::try_from(positions.len()).map_err(|_| at("too many vertices"))?;
                        let id = if options.weld {
                            // -0.0 and 0.0 are the same point.
                            let key = w.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
                            *weld.entry(key).or_insert(next)
                        } else {
                            next
                        };
                        if id == next {
                            positions.push(w);
                        }
                        map.push(id);
                    }
                    if !options.weld {
                        shared.insert((instance, pos_acc.index()), map.clone());
                    }
                    map
                }
            };

            let tri_count = match prim.mode() {
                Mode::Triangles => indices.len() / 3,
                _ => indices.len().saturating_sub(2),
            };
            for t in 0..tri_count {
                let [a, b, c] = match prim.mode() {
                    Mode::Triangles => [indices[3 * t], indices[3 * t + 1], indices[3 * t + 2]],
                    Mode::TriangleStrip if t % 2 == 0 => {
                        [indices[t], indices[t + 1], indices[t + 2]]
                    }
                    Mode::TriangleStrip => [indices[t + 1], indices[t], indices[t + 2]],
                    _ => [indices[0], indices[t + 1], indices[t + 2]],
                };
                let get = |i: u32| {
                    map.get(i as usize).copied().ok_or_else(|| {
                        at(&format!(
                            "triangle {t}: vertex index {i} is out of range ({} vertices)",
                            map.len()
                        ))
                    })
                };
                let (la, mut lb, mut lc) = (a, b, c);
                let (a, mut b, mut c) = (get(a)?, get(b)?, get(c)?);
                if flip {
                    std::mem::swap(&mut b, &mut c);
                    std::mem::swap(&mut lb, &mut lc);
                }
                if a == b || b == c || c == a {
                    import.dropped_triangles += 1;
                    continue;
                }
                triangles.extend([a, b, c]);
                // In range: `get` checked the local indices against `map`, which is as long as
                // the POSITION accessor, and so the TEXCOORD_0 one.
                let uv = |l: u32| uvs.as_ref().and_then(|u| u.get(l as usize).copied());
                corner_uvs.extend([uv(la), uv(lb), uv(lc)]);
                tri_materials.push(material);
            }
        }
    }
    let counts = vec![3u32; triangles.len() / 3];
    import.mesh = Mesh::new(positions, counts, triangles)?
        .with_corner_uvs(corner_uvs)?
        .with_polygon_materials(tri_materials.clone())?;
    import.materials = document
        .materials()
        .map(|m| material(&m, &buffers, base))
        .collect::<Result<_, _>>()?;
    if tri_materials.contains(&default_material) {
        import.materials.push(Material {
            name: "glTF default material".into(),
            base_color: None,
        });
    }
    Ok(import)
}

/// A material's `baseColorTexture`: where its image is, the sampler's wrap modes (glTF's
/// default: repeat). The image is sRGB-encoded, as glTF defines base colour.
fn material(
    m: &::gltf::Material,
    buffers: &[::gltf::buffer::Data],
    base: Option<&Path>,
) -> Result<Material, MeshError> {
    use ::gltf::texture::WrappingMode;
    let name = m
        .index()
        .map_or("default".to_string(), |i| format!("material {i}"));
    let Some(info) = m.pbr_metallic_roughness().base_color_texture() else {
        return Ok(Material {
            name,
            base_color: None,
        });
    };
    let tex = info.texture();
    let wrap = |w: WrappingMode| match w {
        WrappingMode::ClampToEdge => Wrap::Clamp,
        WrappingMode::MirroredRepeat => Wrap::Mirror,
        WrappingMode::Repeat => Wrap::Repeat,
    };
    let sampler = tex.sampler();
    let image = match tex.source().source() {
        ::gltf::image::Source::View { view, .. } => {
            let data = buffers.get(view.buffer().index()).map(|d| d.0.as_slice());
            let bytes = view
                .offset()
                .checked_add(view.length())
                .and_then(|end| data.and_then(|d| d.get(view.offset()..end)))
                .ok_or_else(|| {
                    content(format!(
                        "{name}: the base colour image's buffer view {} reaches beyond its buffer",
                        view.index()
                    ))
                })?;
            ImageSource::Bytes {
                data: bytes.to_vec(),
                what: format!(
                    "image {} (buffer view {})",
                    tex.source().index(),
                    view.index()
                ),
            }
        }
        ::gltf::image::Source::Uri { uri, .. } => match uri.strip_prefix("data:") {
            Some(rest) => {
                let b64 = rest.split_once(";base64,").map(|(_, d)| d).ok_or_else(|| {
                    content(format!(
                        "{name}: the base colour image's data URI is not base64"
                    ))
                })?;
                let data = base64::decode(b64).map_err(|e| {
                    content(format!("{name}: the base colour image's data URI: {e}"))
                })?;
                ImageSource::Bytes {
                    data,
                    what: format!("image {} (data URI)", tex.source().index()),
                }
            }
            None => {
                let rel = Path::new(uri);
                ImageSource::File(match base {
                    Some(b) => b.join(rel),
                    None => rel.to_path_buf(),
                })
            }
        },
    };
    Ok(Material {
        name,
        base_color: Some(TextureRef {
            image,
            wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
            tex_coord: info.tex_coord(),
        }),
    })
}

/// The gltf crate's accessor reader computes `offset + stride * (count - 1) + size` and the
/// view's `offset + length` unchecked, and asserts (in debug builds) that the stride holds an
/// element: check all of it first.
/// Sparse accessors are not supported.
fn check_accessor(
    acc: &::gltf::Accessor,
    elem: usize,
    buffers: &[::gltf::buffer::Data],
) -> Result<(), String> {
    let a = acc.index();
    if acc.sparse().is_some() {
        return Err(format!(
            "accessor {a} is sparse, which is not supported here"
        ));
    }
    let view = acc
        .view()
        .ok_or_else(|| format!("accessor {a} has no buffer view"))?;
    let stride = view.stride().unwrap_or(elem);
    if acc.count() == 0 || stride < elem {
        return Err(format!(
            "accessor {a} has count 0 or a stride under its element size"
        ));
    }
    let end = (acc.count() - 1)
        .checked_mul(stride)
        .and_then(|n| n.checked_add(acc.offset()))
        .and_then(|n| n.checked_add(elem));
    if end.is_none_or(|end| end > view.length()) {
        return Err(format!("accessor {a} reaches beyond its buffer view"));
    }
    let buffer_len = buffers.get(view.buffer().index()).map_or(0, |d| d.0.len());
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|end| end > buffer_len) {
        return Err(format!(
            "buffer view {} reaches beyond its buffer",
            view.index()
        ));
    }
    Ok(())
}

fn transform(m: &Mat4, p: [f32; 3]) -> [f32; 3] {
    let [x, y, z] = p.map(f64::from);
    let mut out = [0.0f32; 3];
    for (r, o) in out.iter_mut().enumerate() {
        *o = (m[0][r] * x + m[1][r] * y + m[2][r] * z + m[3][r]) as f32;
    }
    out
}
