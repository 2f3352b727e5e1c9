//! UV-mapped models written by the tests that bake and recover quads: a GLB writer (positions,
//! triangles, optional TEXCOORD_0, optional base colour texture by URI), an OBJ + MTL writer,
//! and the meshes themselves (quad grids, a lat-long sphere, an icosphere).

use std::path::Path;

/// A GLB container around `json` and `bin`.
pub fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}

/// A one-primitive GLB: `positions` (with per-vertex `uvs`, glTF convention: v = 0 at the
/// image's top), `triangles`, and where `texture` is given a material whose baseColorTexture is
/// that URI with the sampler wrap mode `wrap` (10497 repeat, 33071 clamp).
pub fn write_glb(
    path: &Path,
    positions: &[[f32; 3]],
    uvs: Option<&[[f32; 2]]>,
    triangles: &[[u32; 3]],
    texture: Option<(&str, u32)>,
) {
    let mut bin = Vec::new();
    for p in positions {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    let pos_len = bin.len();
    if let Some(uvs) = uvs {
        assert_eq!(uvs.len(), positions.len());
        for t in uvs {
            for c in t {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    let uv_len = bin.len() - pos_len;
    for t in triangles {
        for i in t {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    let idx_len = bin.len() - pos_len - uv_len;
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let mut attributes = r#""POSITION": 0"#.to_string();
    let mut accessors = format!(
        r#"{{"bufferView": 0, "componentType": 5126, "count": {}, "type": "VEC3", "min": {lo:?}, "max": {hi:?}}}"#,
        positions.len()
    );
    let mut views = format!(r#"{{"buffer": 0, "byteOffset": 0, "byteLength": {pos_len}}}"#);
    let mut next = 1;
    if uvs.is_some() {
        attributes.push_str(r#", "TEXCOORD_0": 1"#);
        accessors.push_str(&format!(
            r#", {{"bufferView": 1, "componentType": 5126, "count": {}, "type": "VEC2"}}"#,
            positions.len()
        ));
        views.push_str(&format!(
            r#", {{"buffer": 0, "byteOffset": {pos_len}, "byteLength": {uv_len}}}"#
        ));
        next = 2;
    }
    accessors.push_str(&format!(
        r#", {{"bufferView": {next}, "componentType": 5125, "count": {}, "type": "SCALAR"}}"#,
        triangles.len() * 3
    ));
    views.push_str(&format!(
        r#", {{"buffer": 0, "byteOffset": {}, "byteLength": {idx_len}}}"#,
        pos_len + uv_len
    ));
    let (material, textures) = match texture {
        Some((uri, wrap)) => (
            r#", "material": 0"#.to_string(),
            format!(
                r#", "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}}],
                "textures": [{{"source": 0, "sampler": 0}}], "images": [{{"uri": "{uri}"}}],
                "samplers": [{{"wrapS": {wrap}, "wrapT": {wrap}}}]"#
            ),
        ),
        None => (String::new(), String::new()),
    };
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
        "nodes": [{{"mesh": 0}}],
        "meshes": [{{"primitives": [{{"attributes": {{{attributes}}}, "indices": {next}{material}}}]}}],
        "accessors": [{accessors}], "bufferViews": [{views}],
        "buffers": [{{"byteLength": {}}}]{textures}}}"#,
        bin.len()
    );
    std::fs::write(path, glb(&json, &bin)).expect("write glb");
}

/// Positions, texture coordinates (one per position) and triangles.
pub type Soup = (Vec<[f32; 3]>, Vec<[f32; 2]>, Vec<[u32; 3]>);

/// A polygon mesh with per-corner texture coordinates.
#[derive(Debug, Clone, Default)]
pub struct Model {
    pub positions: Vec<[f32; 3]>,
    pub polygons: Vec<Vec<u32>>,
    /// Per polygon, per corner: (u, v), OBJ convention (v = 0 at the image's bottom).
    pub uvs: Vec<Vec<[f32; 2]>>,
}

impl Model {
    /// OBJ text with `mtllib` / `usemtl` naming `material` (when given) and a `vt` per corner.
    pub fn obj(&self, mtllib: Option<&str>) -> String {
        let mut s = String::new();
        if let Some(m) = mtllib {
            s.push_str(&format!("mtllib {m}\nusemtl paint\n"));
        }
        for p in &self.positions {
            s.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
        }
        let mut n = 0;
        for (poly, uv) in self.polygons.iter().zip(&self.uvs) {
            for t in uv {
                s.push_str(&format!("vt {} {}\n", t[0], t[1]));
            }
            s.push('f');
            for &v in poly {
                n += 1;
                s.push_str(&format!(" {}/{n}", v + 1));
            }
            s.push('\n');
        }
        s
    }

    /// Triangles for a GLB: each quad (a b c d) → (a b c)(a c d), or (a b d)(b c d) for odd
    /// polygons when `alternate`; other polygons fanned. Vertices are split per corner (each
    /// corner its own vertex with its uv, as exporters do at UV seams; the loader welds them),
    /// uv flipped to glTF's v-down convention.
    pub fn triangulated(&self, alternate: bool) -> Soup {
        let (mut pos, mut uv, mut tris) = (Vec::new(), Vec::new(), Vec::new());
        for (i, (poly, puv)) in self.polygons.iter().zip(&self.uvs).enumerate() {
            let base = pos.len() as u32;
            for (&v, t) in poly.iter().zip(puv) {
                pos.push(self.positions[v as usize]);
                uv.push([t[0], 1.0 - t[1]]);
            }
            let n = poly.len() as u32;
            if n == 4 && alternate && i % 2 == 1 {
                tris.push([base, base + 1, base + 3]);
                tris.push([base + 1, base + 2, base + 3]);
            } else {
                for k in 1..n - 1 {
                    tris.push([base, base + k, base + k + 1]);
                }
            }
        }
        (pos, uv, tris)
    }
}

/// An n × n grid of quads over [0, 1]² in the z = 0 plane, uv = (x, y).
pub fn grid(n: usize) -> Model {
    let mut m = Model::default();
    for j in 0..=n {
        for i in 0..=n {
            m.positions
                .push([i as f32 / n as f32, j as f32 / n as f32, 0.0]);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            let q = [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
            m.uvs.push(
                q.iter()
                    .map(|&v| {
                        let p = m.positions[v as usize];
                        [p[0], p[1]]
                    })
                    .collect(),
            );
            m.polygons.push(q.to_vec());
        }
    }
    m
}

/// A unit lat-long sphere: `nlon` × `nlat` bands, quads except a triangle fan at each pole;
/// uv = (longitude / 2π, latitude from the south pole / π), the seam at longitude 0 with u = 0
/// and u = 1 on the same vertices; a pole corner takes the u of its triangle's middle.
pub fn uv_sphere(nlon: usize, nlat: usize) -> Model {
    use std::f64::consts::PI;
    let mut m = Model::default();
    m.positions.push([0.0, 0.0, -1.0]); // south pole
    for j in 1..nlat {
        let th = PI * j as f64 / nlat as f64 - PI / 2.0;
        for i in 0..nlon {
            let ph = 2.0 * PI * i as f64 / nlon as f64;
            m.positions.push([
                (th.cos() * ph.cos()) as f32,
                (th.cos() * ph.sin()) as f32,
                th.sin() as f32,
            ]);
        }
    }
    m.positions.push([0.0, 0.0, 1.0]); // north pole
    let north = (m.positions.len() - 1) as u32;
    let ring = |j: usize, i: usize| (1 + (j - 1) * nlon + i % nlon) as u32;
    let u = |i: usize| i as f32 / nlon as f32;
    let v = |j: usize| j as f32 / nlat as f32;
    for i in 0..nlon {
        m.polygons.push(vec![0, ring(1, i + 1), ring(1, i)]);
        m.uvs.push(vec![
            [(u(i) + u(i + 1)) / 2.0, 0.0],
            [u(i + 1), v(1)],
            [u(i), v(1)],
        ]);
    }
    for j in 1..nlat - 1 {
        for i in 0..nlon {
            m.polygons.push(vec![
                ring(j, i),
                ring(j, i + 1),
                ring(j + 1, i + 1),
                ring(j + 1, i),
            ]);
            m.uvs.push(vec![
                [u(i), v(j)],
                [u(i + 1), v(j)],
                [u(i + 1), v(j + 1)],
                [u(i), v(j + 1)],
            ]);
        }
    }
    for i in 0..nlon {
        m.polygons
            .push(vec![ring(nlat - 1, i), ring(nlat - 1, i + 1), north]);
        m.uvs.push(vec![
            [u(i), v(nlat - 1)],
            [u(i + 1), v(nlat - 1)],
            [(u(i) + u(i + 1)) / 2.0, 1.0],
        ]);
    }
    m
}

/// The icosahedron subdivided once (80 triangles) on the unit sphere, counter-clockwise seen
/// from outside; no texture coordinates.
pub fn icosphere() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1., t, 0.],
        [1., t, 0.],
        [-1., -t, 0.],
        [1., -t, 0.],
        [0., -1., t],
        [0., 1., t],
        [0., -1., -t],
        [0., 1., -t],
        [t, 0., -1.],
        [t, 0., 1.],
        [-t, 0., -1.],
        [-t, 0., 1.],
    ];
    let f: [[u32; 3]; 20] = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut mids = std::collections::HashMap::new();
    let mut mid = |a: u32, b: u32, v: &mut Vec<[f64; 3]>| -> u32 {
        *mids.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (p, q) = (v[a as usize], v[b as usize]);
            v.push([(p[0] + q[0]) / 2., (p[1] + q[1]) / 2., (p[2] + q[2]) / 2.]);
            (v.len() - 1) as u32
        })
    };
    let mut tris = Vec::new();
    for [a, b, c] in f {
        let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
        tris.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
    }
    let pos = v
        .iter()
        .map(|p| {
            let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            [(p[0] / l) as f32, (p[1] / l) as f32, (p[2] / l) as f32]
        })
        .collect();
    (pos, tris)
}
