//! Mesh input, OBJ: positions and polygons, parsed by `tobj` without triangulation (N-gons
//! kept), polygons in file order.
//!
//! Two things about `tobj` shape this code:
//! * it splits the file into models at `o`, `g` and `usemtl` lines and renumbers the vertices of
//!   each model in order of first use, so vertices shared between groups would come apart and
//!   error messages could not name the file's vertex numbers;
//! * it reads texture coordinates and normals, which the topology does not need.
//!
//! So the text handed to `tobj` is the file without its grouping, material, line, texture
//! coordinate and normal statements, preceded by one point `f i` for every vertex i of the
//! file: that makes tobj's numbering the file's (vertex i of the file is index i − 1 here,
//! unused vertices included), and all polygons one model in file order. The points are removed
//! again afterwards.

use std::path::Path;

use super::{
    ImageSource, Material, Mesh, MeshError, MeshErrorKind, TextureRef, TexturedMesh, Wrap,
};

/// Statements that do not describe positions or polygons (or that would split the model).
const DROPPED: [&str; 9] = ["o", "g", "s", "usemtl", "mtllib", "l", "vt", "vn", "vp"];

/// Loads an OBJ file. See [`parse_obj`].
pub fn load_obj(path: impl AsRef<Path>) -> Result<Mesh, MeshError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path)
        .map_err(|e| MeshError::from(MeshErrorKind::Io(e)).with_path(Some(path)))?;
    parse_obj(&bytes)
        .map(|m| m.with_source(path))
        .map_err(|e| e.with_path(Some(path)))
}

/// The 1-based line of each polygon (`f` line) of the OBJ file `path`, in polygon order;
/// `None` when it is not an `.obj` or cannot be read. For error messages only.
pub fn face_lines(path: &Path) -> Option<Vec<usize>> {
    let obj = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
    if !obj {
        return None;
    }
    let bytes = std::fs::read(path).ok()?;
    let text = String::from_utf8_lossy(&bytes);
    Some(
        text.lines()
            .enumerate()
            .filter(|(_, l)| l.split_whitespace().next() == Some("f"))
            .map(|(i, _)| i + 1)
            .collect(),
    )
}

/// Parses OBJ text: `v` positions (with an optional `w`, divided out) and `f` polygons
/// (`v`, `v/vt`, `v//vn`, `v/vt/vn`, negative = relative indices). Vertex i of the file
/// (1-based in OBJ) is vertex i − 1 of the mesh; every `f` line is one polygon, in file order,
/// whatever its group or material. Non-UTF-8 bytes (in comments or names) are tolerated.
pub fn parse_obj(bytes: &[u8]) -> Result<Mesh, MeshError> {
    let text = String::from_utf8_lossy(bytes);
    check_lines(&text)?;
    let kept = text.lines().filter(|line| {
        let first = line.split_whitespace().next().unwrap_or("");
        !DROPPED.contains(&first)
    });
    let nverts = text
        .lines()
        .filter(|l| l.split_whitespace().next() == Some("v"))
        .count();

    let mut input = String::with_capacity(text.len() + nverts * 8);
    for i in 1..=nverts {
        input.push_str("f ");
        input.push_str(&i.to_string());
        input.push('\n');
    }
    for line in kept {
        input.push_str(line);
        input.push('\n');
    }

    let options = tobj::LoadOptions {
        triangulate: false,
        single_index: false,
        ignore_points: false,
        ignore_lines: false,
    };
    let no_materials = |_: &Path| -> tobj::MTLLoadResult { Ok((Vec::new(), Default::default())) };
    // tobj is trusted not to panic on this (filtered) input; the guard keeps a bad file from
    // taking the process down should it do so anyway.
    let parsed = std::panic::catch_unwind(|| {
        tobj::load_obj_buf(&mut input.as_bytes(), &options, no_materials)
    })
    .map_err(|_| MeshError::from(MeshErrorKind::ObjParserFailed))?;
    let (models, _) = parsed.map_err(|e| MeshError::from(MeshErrorKind::Obj(e)))?;

    let content = |msg: &str| MeshError::from(MeshErrorKind::ObjContent(msg.to_string()));
    let Some(model) = models.into_iter().next() else {
        return Mesh::new(Vec::new(), Vec::new(), Vec::new());
    };
    let m = model.mesh;
    if m.positions.len() != nverts * 3 {
        return Err(content("vertex numbering could not be preserved"));
    }
    let positions: Vec<[f32; 3]> = m
        .positions
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    // All triangles (possible only without vertices, hence without the points) leaves the
    // arities empty.
    let arities: Vec<u32> = if m.face_arities.is_empty() {
        vec![3; m.indices.len() / 3]
    } else {
        m.face_arities
    };
    // The points come first: arity 1, vertex i.
    let (Some(points), Some(point_indices)) = (arities.get(..nverts), m.indices.get(..nverts))
    else {
        return Err(content("vertex numbering could not be preserved"));
    };
    if points.iter().any(|&a| a != 1)
        || point_indices
            .iter()
            .enumerate()
            .any(|(i, &v)| v as usize != i)
    {
        return Err(content("vertex numbering could not be preserved"));
    }
    Mesh::new(
        positions,
        arities[nverts..].to_vec(),
        m.indices[nverts..].to_vec(),
    )
}

/// Loads an OBJ file with what `bake` needs beyond [`load_obj`]: per-corner `vt` texture
/// coordinates (OBJ convention, v = 0 at the image's bottom row) and per polygon its `usemtl`
/// material, the materials read from the `mtllib` files (relative to the OBJ's folder) by
/// `tobj`, their `map_Kd` relative to the MTL file's folder. Polygons before any `usemtl` get a
/// material without a texture. Errors name the OBJ line, or the MTL file.
pub fn load_obj_textured(path: impl AsRef<Path>) -> Result<TexturedMesh, MeshError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path)
        .map_err(|e| MeshError::from(MeshErrorKind::Io(e)).with_path(Some(path)))?;
    let with_path = |e: MeshError| e.with_path(Some(path));
    let mesh = parse_obj(&bytes).map_err(with_path)?.with_source(path);
    let text = String::from_utf8_lossy(&bytes);
    let dir = path.parent().unwrap_or(Path::new(""));
    let line_err = |line: usize, msg: String| {
        MeshError::from(MeshErrorKind::ObjLine {
            line: line + 1,
            msg,
        })
        .with_path(Some(path))
    };

    // Materials of every mtllib, in order; names map to the first one of that name.
    let mut materials: Vec<Material> = Vec::new();
    let mut by_name: std::collections::HashMap<String, u32> = Default::default();
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("mtllib") {
            continue;
        }
        let rest = line.trim_start()["mtllib".len()..].trim();
        let rest = rest.split('#').next().unwrap_or("").trim();
        if rest.is_empty() {
            return Err(line_err(i, "mtllib names no file".into()));
        }
        let mtl_path = dir.join(rest);
        let mats = load_mtl(&mtl_path)?;
        let mtl_dir = mtl_path.parent().unwrap_or(Path::new("")).to_path_buf();
        for m in mats {
            let base_color = match &m.diffuse_texture {
                None => None,
                Some(spec) => Some(map_kd(spec, &mtl_dir).map_err(|msg| {
                    MeshError::from(MeshErrorKind::Mtl(format!(
                        "material {:?}: map_Kd {spec:?}: {msg}",
                        m.name
                    )))
                    .with_path(Some(&mtl_path))
                })?),
            };
            by_name
                .entry(m.name.clone())
                .or_insert(materials.len() as u32);
            materials.push(Material {
                name: format!("material {:?} of {}", m.name, mtl_path.display()),
                base_color,
            });
        }
    }
    let no_material = materials.len() as u32;
    let mut used_none = false;

    let total_vt = text
        .lines()
        .filter(|l| l.split_whitespace().next() == Some("vt"))
        .count() as i64;
    let mut vts: Vec<[f32; 2]> = Vec::new();
    let mut uvs: Vec<Option<[f32; 2]>> = Vec::with_capacity(mesh.face_vertex_indices().len());
    let mut poly_mats: Vec<u32> = Vec::with_capacity(mesh.polygon_count());
    let mut current: Option<u32> = None;
    let mut pending: Vec<(usize, i64)> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("vt") => {
                let mut c = [0.0f32; 2];
                for (k, ck) in c.iter_mut().enumerate() {
                    let w = words.next().unwrap_or(if k == 1 { "0" } else { "" });
                    *ck = match w.parse::<f32>() {
                        Ok(x) if x.is_finite() => x,
                        _ => {
                            return Err(line_err(
                                i,
                                format!("texture coordinate {w:?} is not a finite number"),
                            ))
                        }
                    };
                }
                vts.push(c);
            }
            Some("usemtl") => {
                let name = words.next().unwrap_or("");
                current = Some(*by_name.get(name).ok_or_else(|| {
                    line_err(
                        i,
                        format!("usemtl {name:?}: no such material in the mtllib files"),
                    )
                })?);
            }
            Some("f") => {
                for r in words.take_while(|w| !w.starts_with('#')) {
                    let vt = r.split('/').nth(1).unwrap_or("");
                    if vt.is_empty() {
                        uvs.push(None);
                        continue;
                    }
                    let k: i64 = vt.parse().map_err(|_| {
                        line_err(i, format!("face vertex {r:?}: {vt:?} is not a vt number"))
                    })?;
                    let resolved = if k < 0 { vts.len() as i64 + k + 1 } else { k };
                    if resolved < 1 || resolved > total_vt {
                        return Err(line_err(
                            i,
                            format!("face vertex {r:?}: vt index {k} is out of bounds (the file has {total_vt} vt)"),
                        ));
                    }
                    // A vt defined further down is filled in at the end.
                    match vts.get(resolved as usize - 1) {
                        Some(&t) => uvs.push(Some(t)),
                        None => {
                            pending.push((uvs.len(), resolved - 1));
                            uvs.push(None);
                        }
                    }
                }
                poly_mats.push(current.unwrap_or_else(|| {
                    used_none = true;
                    no_material
                }));
            }
            _ => {}
        }
    }
    for (corner, vt) in pending {
        uvs[corner] = vts.get(vt as usize).copied();
    }
    if used_none {
        materials.push(Material {
            name: "no material (the polygons before the first usemtl)".into(),
            base_color: None,
        });
    }
    let mesh = mesh
        .with_corner_uvs(uvs)
        .and_then(|m| m.with_polygon_materials(poly_mats))
        .map_err(with_path)?;
    Ok(TexturedMesh {
        mesh,
        materials,
        v_up: true,
    })
}

/// The materials of one MTL file, through `tobj::load_mtl_buf`. tobj 4.0.5 unwraps a colour
/// (`Ka`, `Kd`, `Ks`, `Ke`) of fewer than three numbers, so those lines are refused here first,
/// by line; what tobj reports itself names the file only.
fn load_mtl(path: &Path) -> Result<Vec<tobj::Material>, MeshError> {
    let at_file = |kind: MeshErrorKind| MeshError::from(kind).with_path(Some(path));
    let bytes = std::fs::read(path).map_err(|e| at_file(MeshErrorKind::Io(e)))?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        at_file(MeshErrorKind::Mtl(format!(
            "not UTF-8 text (byte {})",
            e.valid_up_to()
        )))
    })?;
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if let Some(key @ ("Ka" | "Kd" | "Ks" | "Ke")) = words.next() {
            let n = words.take(3).count();
            if n < 3 {
                return Err(at_file(MeshErrorKind::MtlLine {
                    line: i + 1,
                    msg: format!("{key} has {n} of the 3 numbers a colour needs"),
                }));
            }
        }
    }
    // Guarded like the OBJ parser: tobj is trusted not to panic on what passed the check above.
    let (mats, _) = std::panic::catch_unwind(|| tobj::load_mtl_buf(&mut text.as_bytes()))
        .map_err(|_| {
            at_file(MeshErrorKind::Mtl(
                "the parser failed on malformed input".into(),
            ))
        })?
        .map_err(|e| at_file(MeshErrorKind::Mtl(e.to_string())))?;
    Ok(mats)
}

/// A `map_Kd` value: options, then the file name (which may hold spaces). `-clamp on` clamps
/// lookups; options that move or scale the image on the surface are refused rather than
/// ignored, other options (which do not change the colour read) are skipped.
fn map_kd(spec: &str, dir: &Path) -> Result<TextureRef, String> {
    let words: Vec<&str> = spec.split_whitespace().collect();
    let mut wrap = Wrap::Repeat;
    let mut i = 0;
    while i < words.len() && words[i].starts_with('-') {
        let opt = words[i];
        let arg = |n: usize| words.get(i + n).copied().unwrap_or("");
        match opt {
            "-clamp" => {
                wrap = match arg(1) {
                    "on" => Wrap::Clamp,
                    "off" => Wrap::Repeat,
                    a => return Err(format!("-clamp {a:?}: expected on or off")),
                };
                i += 2;
            }
            "-blendu" | "-blendv" | "-bm" | "-boost" | "-texres" | "-imfchan" | "-type" | "-cc" => {
                i += 2
            }
            "-mm" => i += 3,
            "-o" | "-s" | "-t" => {
                return Err(format!(
                    "the option {opt} (moving or scaling the image) is not supported"
                ))
            }
            _ => return Err(format!("unknown option {opt}")),
        }
    }
    let name = words.get(i..).map(|w| w.join(" ")).unwrap_or_default();
    if name.is_empty() {
        return Err("no file name".into());
    }
    Ok(TextureRef {
        image: ImageSource::File(dir.join(name)),
        wrap: [wrap, wrap],
        tex_coord: 0,
    })
}

/// What `tobj` cannot say: the line. Every `f` line's vertex references must be integers
/// that name a vertex of the file (absolute: 1..=the file's vertex count; relative: −1 is
/// the latest `v` so far), and a polygon needs three of them. `tobj` would refuse the same
/// files, without a line number.
fn check_lines(text: &str) -> Result<(), MeshError> {
    let total = text
        .lines()
        .filter(|l| l.split_whitespace().next() == Some("v"))
        .count() as i64;
    let mut seen = 0i64;
    let mut polygon = 0usize;
    for (i, line) in text.lines().enumerate() {
        let err = |msg: String| Err(MeshError::from(MeshErrorKind::ObjLine { line: i + 1, msg }));
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => seen += 1,
            Some("f") => {
                let refs: Vec<&str> = words.take_while(|w| !w.starts_with('#')).collect();
                if refs.len() < 3 {
                    return err(format!(
                        "polygon {polygon} has {} vertices; a polygon needs at least 3",
                        refs.len()
                    ));
                }
                for r in refs {
                    let v = r.split('/').next().unwrap_or("");
                    let Ok(k) = v.parse::<i64>() else {
                        return err(format!(
                            "polygon {polygon}: face vertex {r:?} is not a vertex number"
                        ));
                    };
                    let resolved = if k < 0 { seen + k + 1 } else { k };
                    if resolved < 1 || resolved > total {
                        return err(format!(
                            "polygon {polygon}: vertex index {k} is out of bounds (the file has \
                             {total} vertices{})",
                            if k < 0 {
                                format!(", {seen} of them before this line")
                            } else {
                                String::new()
                            }
                        ));
                    }
                }
                polygon += 1;
            }
            _ => {}
        }
    }
    Ok(())
}

/// OBJ text of a polygon mesh with per-corner `vt` giving the Ptex face frame of quads.
pub fn to_obj_text(mesh: &Mesh, comment: &str) -> String {
    let mut s = format!("# {comment}\n");
    for p in mesh.positions() {
        s.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    s.push_str("vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n");
    for poly in mesh.polygons() {
        s.push('f');
        for (k, &v) in poly.iter().enumerate() {
            if poly.len() == 4 {
                s.push_str(&format!(" {}/{}", v + 1, k + 1));
            } else {
                s.push_str(&format!(" {}", v + 1));
            }
        }
        s.push('\n');
    }
    s
}
