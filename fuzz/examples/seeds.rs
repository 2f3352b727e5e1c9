//! Writes the seed corpora `fuzz/seeds/<target>/` from the fixtures and from the project's own
//! generators (the .ptx writer, `synth`'s example cube, testkit's model writers, `export
//! --faces`, the converter itself), so every target starts from valid inputs of each kind it
//! reads and libFuzzer mutates from there. Deterministic: running it again rewrites the same
//! files.
//!
//! ```sh
//! cd fuzz && cargo run --release --example seeds [TARGET...]   # default: every target
//! ```
//! (a plain build, no sanitizer flags). The seeds are then minimised with `cargo fuzz cmin`
//! where that keeps the coverage (fuzz/README.md).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use flate2::{write::ZlibEncoder, Compression as Zlib};
use mesh::{Mesh, Topology};
use ptex::format::{
    BorderMode, DataType, EdgeFilterMode, Encoding, ExtHeader, FaceDataHeader, FaceInfo, Header,
    MeshType, MetaEntry, MetaValue, Res, EDIT_FACE_DATA, EDIT_META_DATA, EXT_HEADER_SIZE,
    HEADER_SIZE,
};
use ptex::write::{encode_ptex, FaceInput, TextureSpec};
use ptexpack::settings::{ColorSpace, Compression, OutputFormat, Runtime, Settings};
use ptexpack_fuzz::pack;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn seeds(target: &str) -> PathBuf {
    let d = root().join("fuzz/seeds").join(target);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn put(dir: &Path, name: &str, bytes: &[u8]) {
    std::fs::write(dir.join(name), bytes).unwrap();
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ptexpack-seeds-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The shared fixtures beside the checkout (`../shared/fixtures`), if present.
fn shared() -> Option<PathBuf> {
    Some(testkit::fixtures::shared_dir()).filter(|p| p.is_dir())
}

fn zlib(data: &[u8]) -> Vec<u8> {
    let mut e = ZlibEncoder::new(Vec::new(), Zlib::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

/// A texel pattern that compresses (smooth) but is not constant.
fn smooth(f: usize, i: usize, j: usize, c: usize) -> f32 {
    let x = (i as f32 * 0.37 + j as f32 * 0.11 + f as f32 * 0.7 + c as f32 * 1.3).sin();
    0.5 + 0.45 * x
}

fn texels(dt: DataType, nch: usize, f: usize, res: Res) -> Vec<u8> {
    let mut out = Vec::new();
    for j in 0..res.v() {
        for i in 0..res.u() {
            for c in 0..nch {
                let x = smooth(f, i, j, c);
                match dt {
                    DataType::U8 => out.push((x * 255.0) as u8),
                    DataType::U16 => out.extend_from_slice(&((x * 65535.0) as u16).to_le_bytes()),
                    DataType::Half => {
                        out.extend_from_slice(&ptex::utils::f32_to_half(x).to_le_bytes())
                    }
                    DataType::F32 => out.extend_from_slice(&x.to_le_bytes()),
                }
            }
        }
    }
    out
}

/// A .ptx of `mesh`'s quad-mesh faces (or triangle faces) at `res(f)`.
fn ptx(mesh: &Mesh, spec: &TextureSpec, res: &dyn Fn(usize) -> Res, meta: &[MetaEntry]) -> Vec<u8> {
    let topo = match spec.mesh_type {
        MeshType::Quad => Topology::quad(mesh),
        MeshType::Triangle => Topology::triangle(mesh),
    }
    .unwrap();
    let inputs: Vec<FaceInput> = topo
        .faces
        .iter()
        .enumerate()
        .map(|(f, face)| {
            let mut info = face.info;
            info.res = res(f);
            if f % 5 == 4 {
                // Every fifth face constant.
                let px = texels(spec.data_type, spec.nchannels, f, Res::new(0, 0));
                FaceInput::constant(info, px)
            } else {
                FaceInput::texels(info, texels(spec.data_type, spec.nchannels, f, info.res))
            }
        })
        .collect();
    let mut m = mesh.ptex_meta();
    m.extend_from_slice(meta);
    encode_ptex(spec, &inputs, &m).unwrap()
}

fn example_mesh() -> Mesh {
    ptexpack::input::synth::example_cube().unwrap().0
}

fn tri_mesh() -> Mesh {
    Mesh::from_polygons(
        vec![
            [0., 0., 0.],
            [1., 0., 0.],
            [1., 1., 0.],
            [0., 1., 0.],
            [0.5, 0.5, 1.],
        ],
        &[vec![0, 1, 4], vec![1, 2, 4], vec![2, 3, 4], vec![3, 0, 4]],
    )
    .unwrap()
}

/// A square with a pentagon and a triangle beside it: subfaces in a quad mesh.
fn mixed_mesh() -> Mesh {
    Mesh::from_polygons(
        vec![
            [0., 0., 0.],
            [1., 0., 0.],
            [1., 1., 0.],
            [0., 1., 0.],
            [2., 0., 0.],
            [2.2, 1., 0.],
            [1.5, 1.8, 0.],
            [0.5, 1.8, 0.],
        ],
        &[vec![0, 1, 2, 3], vec![1, 4, 5, 6, 2], vec![3, 2, 6, 7]],
    )
    .unwrap()
}

/// Appends a face edit (face 1 at a new resolution, zipped), a constant face edit (face 2) and
/// a meta data edit to a written file, and records them in the extended header (§14).
fn with_edits(mut file: Vec<u8>, ps: usize, nch: usize) -> Vec<u8> {
    let mut hb = [0u8; HEADER_SIZE];
    hb.copy_from_slice(&file[..HEADER_SIZE]);
    let header = Header::decode(&hb);
    assert_eq!(header.datatype, 0, "u8 only");
    let mut eb = [0u8; EXT_HEADER_SIZE];
    eb.copy_from_slice(&file[HEADER_SIZE..HEADER_SIZE + EXT_HEADER_SIZE]);
    let mut ext = ExtHeader::decode(&eb);
    let mut records = Vec::new();

    // Face 1: new data at 4x2, planar channels, zipped.
    let res = Res::new(2, 1);
    let inter = texels(DataType::U8, nch, 99, res);
    let n = res.size();
    let mut planar = vec![0u8; inter.len()];
    for t in 0..n {
        for c in 0..nch {
            planar[c * n + t] = inter[t * nch + c];
        }
    }
    let block = zlib(&planar);
    let fi = FaceInfo {
        res,
        adjfaces: [-1, -1, -1, -1],
        ..Default::default()
    };
    let mut body = Vec::new();
    body.extend_from_slice(&1u32.to_le_bytes());
    body.extend_from_slice(&fi.encode());
    body.extend_from_slice(
        &FaceDataHeader::new(block.len() as u32, Encoding::Zipped)
            .0
            .to_le_bytes(),
    );
    body.extend_from_slice(&inter[..ps]);
    body.extend_from_slice(&block);
    records.push(EDIT_FACE_DATA);
    records.extend_from_slice(&(body.len() as u32).to_le_bytes());
    records.extend_from_slice(&body);

    // Face 2: constant.
    let fc = FaceInfo {
        res: Res::new(3, 3),
        flags: ptex::format::face_flags::CONSTANT,
        adjfaces: [-1, -1, -1, -1],
        ..Default::default()
    };
    let mut body = Vec::new();
    body.extend_from_slice(&2u32.to_le_bytes());
    body.extend_from_slice(&fc.encode());
    body.extend_from_slice(&0u32.to_le_bytes());
    body.extend_from_slice(&vec![200u8; ps]);
    records.push(EDIT_FACE_DATA);
    records.extend_from_slice(&(body.len() as u32).to_le_bytes());
    records.extend_from_slice(&body);

    // Meta: replace "note", add "edited".
    let mut meta = Vec::new();
    for (key, t, data) in [
        ("note", 0u8, b"edited\0".to_vec()),
        ("edited", 3u8, 7i32.to_le_bytes().to_vec()),
    ] {
        meta.push(key.len() as u8 + 1);
        meta.extend_from_slice(key.as_bytes());
        meta.push(0);
        meta.push(t);
        meta.extend_from_slice(&(data.len() as u32).to_le_bytes());
        meta.extend_from_slice(&data);
    }
    let z = zlib(&meta);
    let mut body = Vec::new();
    body.extend_from_slice(&(z.len() as u32).to_le_bytes());
    body.extend_from_slice(&(meta.len() as u32).to_le_bytes());
    body.extend_from_slice(&z);
    records.push(EDIT_META_DATA);
    records.extend_from_slice(&(body.len() as u32).to_le_bytes());
    records.extend_from_slice(&body);

    ext.editdatapos = file.len() as u64;
    ext.editdatasize = records.len() as u64;
    file[HEADER_SIZE..HEADER_SIZE + EXT_HEADER_SIZE].copy_from_slice(&ext.encode());
    file.extend_from_slice(&records);
    file
}

fn ptx_seeds() {
    let d = seeds("ptx_read");
    if let Some(fx) = shared() {
        for rel in [
            "ptex/malformed/bad-levelinfo.ptx",
            "ptex/malformed/bad-magic.ptx",
            "ptex/malformed/bad-nfaces.ptx",
            "ptex/malformed/bomb-leveldata.ptx",
            "ptex/malformed/bomb-metadata.ptx",
            "ptex/malformed/truncated-header.ptx",
            "ptex/disney/triangle/triangle.ptx",
            "ptex/disney/envcube/hdrenv.ptx",
            "ptex/generated/cube_rgb8.ptx",
            "ptex/generated/grid3_border_black_periodic_rgb8.ptx",
            "ptex/generated/house_subfaces_rgb8.ptx",
            "ptex/generated/wtest_test_u16.ptx",
        ] {
            let p = fx.join(rel);
            put(&d, &rel.replace('/', "_"), &std::fs::read(&p).unwrap());
        }
    }
    let cube = example_mesh();
    let small = |f: usize| Res::new((f % 3) as i8, (f % 2) as i8 + 1);
    let note = MetaEntry {
        key: "note".into(),
        value: MetaValue::String("seed".into()),
    };
    let rgb8 = TextureSpec::new(MeshType::Quad, DataType::U8, 3);
    put(
        &d,
        "cube_rgb8_small.ptx",
        &ptx(&cube, &rgb8, &small, std::slice::from_ref(&note)),
    );
    put(
        &d,
        "cube_rgb8_edits.ptx",
        &with_edits(ptx(&cube, &rgb8, &small, std::slice::from_ref(&note)), 3, 3),
    );
    // Tiled: one 512x256 grey face (2 tiles of 256x256 at the writer's 64 KiB tiles).
    let one = ptexpack::input::synth::grid_mesh(1).unwrap();
    let grey = TextureSpec::new(MeshType::Quad, DataType::U8, 1);
    put(
        &d,
        "tiled_grey8.ptx",
        &ptx(&one, &grey, &|_| Res::new(9, 8), &[]),
    );
    // Half RGBA with alpha, black/periodic borders, tanvec, every meta type incl. large.
    let mut half = TextureSpec::new(MeshType::Quad, DataType::Half, 4);
    half.alpha_channel = Some(3);
    half.u_border = BorderMode::Black;
    half.v_border = BorderMode::Periodic;
    half.edge_filter = EdgeFilterMode::TanVec;
    let meta = vec![
        note.clone(),
        MetaEntry {
            key: "i8".into(),
            value: MetaValue::Int8(vec![-1, 2]),
        },
        MetaEntry {
            key: "i16".into(),
            value: MetaValue::Int16(vec![-300, 7]),
        },
        MetaEntry {
            key: "f".into(),
            value: MetaValue::Float(vec![0.5, -2.0]),
        },
        MetaEntry {
            key: "bigdoubles".into(),
            value: MetaValue::Double((0..160).map(|i| i as f64 * 0.25).collect()),
        },
    ];
    put(
        &d,
        "mixed_half_rgba.ptx",
        &ptx(&mixed_mesh(), &half, &small, &meta),
    );
    // Triangles, float, no mip maps.
    let mut tri = TextureSpec::new(MeshType::Triangle, DataType::F32, 1);
    tri.mipmaps = false;
    put(
        &d,
        "tri_f32_nomip.ptx",
        &ptx(
            &tri_mesh(),
            &tri,
            &|f| Res::new((f % 3) as i8 + 1, (f % 3) as i8 + 1),
            &[],
        ),
    );
    let tri16 = TextureSpec::new(MeshType::Triangle, DataType::U16, 2);
    put(
        &d,
        "tri_u16.ptx",
        &ptx(&tri_mesh(), &tri16, &|_| Res::new(3, 3), &[]),
    );
}

/// A glTF JSON document with its binary buffer as a data URI: a node tree with a mirroring
/// matrix and a child, a triangle strip, a fan, a points primitive, and a sparse accessor.
fn gltf_json() -> Vec<u8> {
    let mut bin = Vec::new();
    for p in [
        [0f32, 0., 0.],
        [1., 0., 0.],
        [1., 1., 0.],
        [0., 1., 0.],
        [0.5, 0.5, 0.5],
    ] {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in [[0f32, 0.], [1., 0.], [1., 1.], [0., 1.], [0.5, 0.5]] {
        for c in t {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 3, 2] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    for i in [4u16, 0, 1, 2, 3, 0] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    // Sparse: vertex 4 moved.
    bin.extend_from_slice(&4u16.to_le_bytes());
    bin.extend_from_slice(&[0, 0]);
    for c in [0.5f32, 0.5, -0.5] {
        bin.extend_from_slice(&c.to_le_bytes());
    }
    let uri = format!("data:application/octet-stream;base64,{}", base64(&bin));
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,
"scenes":[{{"nodes":[0,2]}}],
"nodes":[{{"matrix":[-1,0,0,0, 0,1,0,0, 0,0,1,0, 2,0,0,1],"children":[1],"mesh":0}},
 {{"translation":[0,0,3],"rotation":[0,0,0.7071068,0.7071068],"scale":[1,2,1],"mesh":1}},
 {{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"indices":2,"mode":5,"material":0}},
  {{"attributes":{{"POSITION":0}},"indices":3,"mode":6}},
  {{"attributes":{{"POSITION":0}},"mode":0}}]}},
 {{"primitives":[{{"attributes":{{"POSITION":4}},"indices":3,"mode":4}}]}}],
"materials":[{{"name":"m","pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],
"textures":[{{"source":0,"sampler":0}}],"samplers":[{{"wrapS":33648,"wrapT":33071}}],
"images":[{{"uri":"tex.png"}}],
"accessors":[
 {{"bufferView":0,"componentType":5126,"count":5,"type":"VEC3","min":[0,0,0],"max":[1,1,0.5]}},
 {{"bufferView":1,"componentType":5126,"count":5,"type":"VEC2"}},
 {{"bufferView":2,"componentType":5123,"count":4,"type":"SCALAR"}},
 {{"bufferView":2,"byteOffset":8,"componentType":5123,"count":6,"type":"SCALAR"}},
 {{"bufferView":0,"componentType":5126,"count":5,"type":"VEC3","min":[0,0,-0.5],"max":[1,1,0.5],
   "sparse":{{"count":1,"indices":{{"bufferView":3,"componentType":5123}},"values":{{"bufferView":4}}}}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":60}},{{"buffer":0,"byteOffset":60,"byteLength":40}},
 {{"buffer":0,"byteOffset":100,"byteLength":20}},{{"buffer":0,"byteOffset":120,"byteLength":4}},
 {{"buffer":0,"byteOffset":124,"byteLength":12}}],
"buffers":[{{"byteLength":{},"uri":"{uri}"}}]}}"#,
        bin.len()
    )
    .into_bytes()
}

fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn png(w: u32, h: u32, channels: u8, sixteen: bool) -> Vec<u8> {
    use image::{ExtendedColorType as C, ImageEncoder};
    let mut data = Vec::new();
    for j in 0..h as usize {
        for i in 0..w as usize {
            for c in 0..channels as usize {
                let x = smooth(1, i, j, c);
                if sixteen {
                    data.extend_from_slice(&((x * 65535.0) as u16).to_be_bytes());
                } else {
                    data.push((x * 255.0) as u8);
                }
            }
        }
    }
    let color = match (channels, sixteen) {
        (1, false) => C::L8,
        (2, false) => C::La8,
        (3, false) => C::Rgb8,
        (4, false) => C::Rgba8,
        (1, true) => C::L16,
        (2, true) => C::La16,
        (3, true) => C::Rgb16,
        _ => C::Rgba16,
    };
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&data, w, h, color)
        .unwrap();
    out
}

fn glb_of(model: &testkit::model::Model, texture: Option<(&str, u32)>) -> Vec<u8> {
    let d = tmp("glb");
    let (pos, uv, tris) = model.triangulated(true);
    let p = d.join("m.glb");
    testkit::model::write_glb(&p, &pos, Some(&uv), &tris, texture);
    std::fs::read(p).unwrap()
}

fn mesh_seeds() {
    let d = seeds("mesh_load");
    if let Some(fx) = shared() {
        for rel in [
            "ptex/generated/cube.obj",
            "ptex/generated/house.obj",
            "ptex/generated/pyramid.obj",
            "meshes/opensubdiv/bilinear_nonquads0.obj",
            "meshes/opensubdiv/catmark_nonman_verts.obj",
            "meshes/opensubdiv/catmark_nonman_bareverts.obj",
            "meshes/opensubdiv/catmark_val2_nonman.obj",
            "meshes/opensubdiv/catmark_fan.obj",
            "meshes/opensubdiv/catmark_flap.obj",
            "meshes/opensubdiv/catmark_toroidal_tet.obj",
        ] {
            put(
                &d,
                &rel.replace('/', "_"),
                &std::fs::read(fx.join(rel)).unwrap(),
            );
        }
    }
    put(
        &d,
        "example_cube.obj",
        mesh::obj::to_obj_text(&example_mesh(), "seed").as_bytes(),
    );
    put(&d, "grid.glb", &glb_of(&testkit::model::grid(3), None));
    put(
        &d,
        "sphere.glb",
        &glb_of(&testkit::model::uv_sphere(6, 4), None),
    );
    put(&d, "tree.gltf", &gltf_json());
    // OBJ statements the loader filters: groups, materials, normals, negative indices, w.
    put(
        &d,
        "statements.obj",
        b"mtllib a.mtl\no one\ng g1\nv 0 0 0\nv 1 0 0 1\nv 1 1 0\nv 0 1 0 2\nvt 0 0\nvt 1 0\nvn 0 0 1\n\
          usemtl red\ns 1\nf 1/1/1 2/2/1 3//1 4\ng g2\nf -4 -2 -1\nl 1 2\np 3\n",
    );
}

fn bake_seeds() {
    let d = seeds("bake_model");
    let tex = png(8, 8, 3, false);
    let texa = png(4, 8, 4, false);
    let grid = testkit::model::grid(2);
    let mtl = b"newmtl paint\nmap_Kd -clamp on tex.png\n".to_vec();
    let obj = grid.obj(Some("paint.mtl"));
    let head_density: &[u8] = &[0, 0, 1, 0];
    let head_fixed: &[u8] = &[2, 0, 3, 1];
    put(
        &d,
        "obj_mtl_png",
        &pack(
            head_density,
            &[
                ("grid.obj", obj.as_bytes()),
                ("paint.mtl", &mtl),
                ("tex.png", &tex),
            ],
        ),
    );
    put(
        &d,
        "obj_rgba_fixed",
        &pack(
            head_fixed,
            &[
                ("grid.obj", obj.as_bytes()),
                ("paint.mtl", b"newmtl paint\nmap_Kd tex.png\n"),
                ("tex.png", &texa),
            ],
        ),
    );
    // A pentagon (subfaces) and a polygon without a material.
    let poly = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1.5 1 0\nv 0.5 1.6 0\nv -0.5 1 0\nv 2 0 0\nv 2 1 0\n\
                vt 0 0\nvt 1 0\nvt 1 1\nvt 0.5 1\nvt 0 1\nusemtl paint\nf 1/1 2/2 3/3 4/4 5/5\nf 2/1 6/2 7/3 3/4\n";
    put(
        &d,
        "obj_pentagon",
        &pack(
            &[3, 0, 2, 0],
            &[
                ("p.obj", poly.as_bytes()),
                ("m.mtl", &mtl),
                ("tex.png", &tex),
            ],
        ),
    );
    put(
        &d,
        "glb_uri",
        &pack(
            head_density,
            &[
                ("grid.glb", &glb_of(&grid, Some(("tex.png", 10497)))),
                ("tex.png", &texa),
            ],
        ),
    );
    put(
        &d,
        "gltf_data_uri",
        &pack(
            &[1, 0, 0, 1],
            &[("tree.gltf", &gltf_json()), ("tex.png", &tex)],
        ),
    );
}

/// The example cube at small resolutions, and its faces exported.
fn small_cube(dir: &Path, spec: &TextureSpec) -> (PathBuf, PathBuf) {
    let mesh = example_mesh();
    let res = |f: usize| Res::new((f % 3) as i8, (f % 2) as i8 + 1);
    let p = dir.join("cube.ptx");
    std::fs::write(&p, ptx(&mesh, spec, &res, &[])).unwrap();
    let o = dir.join("cube.obj");
    std::fs::write(&o, mesh::obj::to_obj_text(&mesh, "seed")).unwrap();
    (p, o)
}

fn dir_files(dir: &Path, prefix: &str, out: &mut Vec<(String, Vec<u8>)>) {
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    for p in names {
        let name = format!("{prefix}{}", p.file_name().unwrap().to_string_lossy());
        if p.is_file() {
            out.push((name, std::fs::read(&p).unwrap()));
        }
    }
}

fn bundle(head: &[u8], files: &[(String, Vec<u8>)]) -> Vec<u8> {
    let refs: Vec<(&str, &[u8])> = files
        .iter()
        .map(|(n, d)| (n.as_str(), d.as_slice()))
        .collect();
    pack(head, &refs)
}

fn faces_seeds() {
    let d = seeds("faces_dir");
    let specs = [
        ("rgb8", TextureSpec::new(MeshType::Quad, DataType::U8, 3)),
        ("u16_rgba", {
            let mut s = TextureSpec::new(MeshType::Quad, DataType::U16, 4);
            s.alpha_channel = Some(3);
            s
        }),
        (
            "half_grey",
            TextureSpec::new(MeshType::Quad, DataType::Half, 1),
        ),
        (
            "f32_rgb",
            TextureSpec::new(MeshType::Quad, DataType::F32, 3),
        ),
    ];
    for (name, spec) in specs {
        let t = tmp("faces");
        let (p, o) = small_cube(&t, &spec);
        ptexpack::input::faces_export::export(&p, &t.join("faces")).unwrap();
        let mut files = vec![("cube.obj".to_string(), std::fs::read(&o).unwrap())];
        dir_files(&t.join("faces"), "faces/", &mut files);
        put(&d, name, &bundle(b"", &files));
    }
    // Triangle mesh (faces.json says so) from a glb.
    let t = tmp("faces_tri");
    let mut spec = TextureSpec::new(MeshType::Triangle, DataType::U8, 1);
    spec.mipmaps = false;
    let p = t.join("tri.ptx");
    std::fs::write(&p, ptx(&tri_mesh(), &spec, &|_| Res::new(1, 1), &[])).unwrap();
    ptexpack::input::faces_export::export(&p, &t.join("faces")).unwrap();
    let m = tri_mesh();
    let tris: Vec<[u32; 3]> = m.polygons().map(|p| [p[0], p[1], p[2]]).collect();
    let uv = vec![[0.0f32, 0.0]; m.vertex_count()];
    let g = t.join("tri.glb");
    testkit::model::write_glb(&g, m.positions(), Some(&uv), &tris, None);
    let mut files = vec![("tri.glb".to_string(), std::fs::read(&g).unwrap())];
    dir_files(&t.join("faces"), "faces/", &mut files);
    put(&d, "tri_glb", &bundle(b"", &files));
}

fn views_json(n: usize, w: u32) -> String {
    let views: Vec<String> = (0..n)
        .map(|i| {
            let a = i as f64 * 1.3;
            format!(
                r#"{{"camera":{{"position":[{},{},{}],"target":[0,0,0],"up":[0,1,0],"fov_y_deg":{},"near":0.1,"far":100}},"width":{w},"height":{}}}"#,
                3.0 * a.cos(),
                1.0 + i as f64 * 0.2,
                3.0 * a.sin(),
                30.0 + 10.0 * i as f64,
                w / 2 + 1
            )
        })
        .collect();
    format!("{{\"views\":[{}]}}\n", views.join(","))
}

fn views_seeds() {
    let d = seeds("views_json");
    put(&d, "one.json", views_json(1, 64).as_bytes());
    put(&d, "three.json", views_json(3, 32).as_bytes());
    put(
        &d,
        "inside.json",
        br#"{"views":[{"camera":{"position":[0,0,0.1],"target":[0,0,-1],"up":[0,0,1],"fov_y_deg":179,"near":0.001,"far":1e6},"width":16,"height":128}]}"#,
    );
    put(&d, "bad.json", br#"{"views":[{"camera":{"position":[0,0,4],"target":[0,0,4],"up":[0,1,0],"fov_y_deg":0,"near":1,"far":0.5},"width":0,"height":1,"extra":1}]}"#);
}

fn convert_to(
    ptx: &Path,
    obj: &Path,
    out: &Path,
    runtimes: &[Runtime],
    f: impl Fn(&mut Settings),
) -> Vec<(String, Vec<u8>)> {
    let mut s = Settings::new(
        Some(obj.to_path_buf()),
        ptx.to_path_buf(),
        out.to_path_buf(),
    );
    s.runtimes = runtimes.to_vec();
    f(&mut s);
    ptexpack::convert(&s).unwrap();
    let mut files = Vec::new();
    dir_files(out, "", &mut files);
    files
}

fn outdir_seeds() {
    let d = seeds("verify_outdir");
    let t = tmp("outdir");
    let (p, o) = small_cube(&t, &TextureSpec::new(MeshType::Quad, DataType::U8, 3));
    let all = Runtime::ALL;
    put(
        &d,
        "every_runtime",
        &bundle(b"", &convert_to(&p, &o, &t.join("o1"), &all, |_| {})),
    );
    put(
        &d,
        "zstd",
        &bundle(
            b"",
            &convert_to(
                &p,
                &o,
                &t.join("o2"),
                &[Runtime::Discard, Runtime::Naive],
                |s| s.zstd = Some(3),
            ),
        ),
    );
    put(
        &d,
        "bc7",
        &bundle(
            b"",
            &convert_to(
                &p,
                &o,
                &t.join("o3"),
                &[Runtime::Traverse, Runtime::TraverseCorners],
                |s| s.compress = Compression::Bc7,
            ),
        ),
    );
    // The banded runtime with BC7 and zstd, and with sRGB and two mip levels (the same
    // seeds were written by `ptexpack convert` from this cube).
    put(
        &d,
        "banded_bc7_zstd",
        &bundle(
            b"",
            &convert_to(
                &p,
                &o,
                &t.join("o4"),
                &[Runtime::Banded, Runtime::Atlas],
                |s| {
                    s.compress = Compression::Bc7;
                    s.zstd = Some(1);
                },
            ),
        ),
    );
    put(
        &d,
        "banded_srgb_mips2",
        &bundle(
            b"",
            &convert_to(
                &p,
                &o,
                &t.join("o5"),
                &[Runtime::Banded, Runtime::Bordered],
                |s| {
                    s.color_space = ColorSpace::Srgb;
                    s.mip_levels = Some(2);
                },
            ),
        ),
    );
    // The page layout (`--layout pages`): every runtime's page tables and page arrays.
    put(
        &d,
        "pages_every_runtime",
        &bundle(
            b"",
            &convert_to(&p, &o, &t.join("o6"), &all, |s| {
                s.layout = format::Layout::Pages;
            }),
        ),
    );
    put(
        &d,
        "pages_zstd_srgb_mips2",
        &bundle(
            b"",
            &convert_to(
                &p,
                &o,
                &t.join("o7"),
                &[Runtime::Discard, Runtime::Naive, Runtime::Bordered],
                |s| {
                    s.layout = format::Layout::Pages;
                    s.zstd = Some(2);
                    s.color_space = ColorSpace::Srgb;
                    s.mip_levels = Some(2);
                },
            ),
        ),
    );
    let g = tmp("outdir_grey");
    let (p, o) = small_cube(&g, &TextureSpec::new(MeshType::Quad, DataType::Half, 1));
    put(
        &d,
        "grey_half",
        &bundle(
            b"",
            &convert_to(
                &p,
                &o,
                &g.join("o"),
                &[Runtime::Bordered, Runtime::DiscardPlain],
                |_| {},
            ),
        ),
    );
}

fn convert_seeds() {
    let d = seeds("convert");
    let t = tmp("convert");
    let (p, o) = small_cube(&t, &TextureSpec::new(MeshType::Quad, DataType::U8, 3));
    ptexpack::input::faces_export::export(&p, &t.join("faces")).unwrap();
    let mut files = vec![
        ("cube.ptx".to_string(), std::fs::read(&p).unwrap()),
        ("cube.obj".to_string(), std::fs::read(&o).unwrap()),
        ("VIEWS.json".to_string(), views_json(2, 16).into_bytes()),
    ];
    let ptx_only = files[..1].to_vec();
    put(&d, "meta_mesh_default", &bundle(b"", &ptx_only));
    // Heads: field order of `Opts` in fuzz_targets/convert.rs.
    let every: &[u8] = &[
        0xff, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 3, 1,
    ];
    put(&d, "every_runtime", &bundle(every, &files));
    let views_png: &[u8] = &[0x05, 3, 0, 2, 1, 0, 1, 0, 0, 0, 0, 1, 1, 0, 1, 2, 3, 1];
    put(&d, "views_png", &bundle(views_png, &files));
    let bc: &[u8] = &[0x03, 0, 4, 0, 0, 1, 0, 2, 2, 1, 2, 1, 1, 0, 0, 0, 0, 0, 1];
    put(&d, "bc7_zstd_stream", &bundle(bc, &files));
    dir_files(&t.join("faces"), "faces/", &mut files);
    let faces: &[u8] = &[0x22, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 1, 1, 1];
    put(&d, "faces", &bundle(faces, &files));
    // The page layout (`--layout pages`, the last field) with each kind of input and output:
    // every runtime, incremental; mips, zstd, sRGB, a report and a 4 KiB streaming budget;
    // PNG with views; per-face images.
    let pages_every: &[u8] = &[
        0xff, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 3, 1, 1,
    ];
    put(&d, "pages_every_runtime", &bundle(pages_every, &files));
    let pages_stream: &[u8] = &[
        0x41, 0, 0, 3, 0, 1, 0, 2, 0, 0, 0, 2, 1, 0, 0, 0, 0, 1, 5, 0, 0, 1,
    ];
    put(&d, "pages_mips_zstd_stream", &bundle(pages_stream, &files));
    let pages_png: &[u8] = &[
        0x05, 3, 0, 2, 1, 0, 1, 0, 0, 0, 0, 1, 1, 0, 1, 2, 3, 1, 0, 0, 0, 1,
    ];
    put(&d, "pages_views_png", &bundle(pages_png, &files));
    let pages_faces: &[u8] = &[
        0x22, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 1,
    ];
    put(&d, "pages_faces", &bundle(pages_faces, &files));
    // The class layout streamed through a cache of a few faces (a 32 KiB budget) and again.
    let stream_cache: &[u8] = &[
        0x1f, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 33, 1, 1,
    ];
    put(&d, "stream_cache", &bundle(stream_cache, &files[..3]));
    let _ = OutputFormat::Png;
}

/// `seeds [TARGET...]`: the seeds of the targets named (default: all).
fn main() {
    let writers: [(&str, fn()); 7] = [
        ("ptx_read", ptx_seeds),
        ("mesh_load", mesh_seeds),
        ("bake_model", bake_seeds),
        ("faces_dir", faces_seeds),
        ("views_json", views_seeds),
        ("verify_outdir", outdir_seeds),
        ("convert", convert_seeds),
    ];
    let named: Vec<String> = std::env::args().skip(1).collect();
    for (t, write) in writers {
        if !named.is_empty() && !named.iter().any(|n| n == t) {
            continue;
        }
        write();
        let dir = root().join("fuzz/seeds").join(t);
        let (n, bytes) = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().metadata().unwrap().len())
            .fold((0, 0), |(n, b), l| (n + 1, b + l));
        println!("{t}: {n} seeds, {bytes} bytes");
    }
}
