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

use super::{Mesh, MeshError, MeshErrorKind};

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
