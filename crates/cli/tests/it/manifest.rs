//! The on-disk contract (`output::manifest`, DESIGN §5) through the `ptexpack convert` binary:
//! the output does not depend on the working directory or on how the inputs were named; a
//! converted output reads back with `Manifest::read` and `read_table`, re-serializes to the
//! same bytes, and its tables agree with facts derived independently of the writer (record
//! counts, neighbours pointing back, rectangles inside their pages); hostile manifests and
//! tables give errors that name the file, never a panic.

use std::collections::HashSet;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use format::manifest::{
    encode_records, CornersRecord, FaceRecord, Manifest, ManifestError, NaiveRect, Record,
    TraverseRecord, MANIFEST_FILE,
};
use format::{ArrayKind, FieldType, InputRole, Runtime};
use sha2::{Digest, Sha256};
use testkit::fixtures;
use testkit::Scratch;

const ALL: &str = "discard,discard-plain,traverse,traverse-corners,bordered,naive";

fn root() -> PathBuf {
    testkit::fixtures::workspace_root()
}

/// Runs `ptexpack convert ARGS -q` in `cwd`; panics with its stderr on failure.
fn convert_in(cwd: &Path, args: &[&str]) {
    let o = crate::exe()
        .command()
        .current_dir(cwd)
        .arg("convert")
        .args(args)
        .arg("-q")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "convert {args:?} in {}: {}",
        cwd.display(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Every file of `dir` (flat) with its bytes, sorted by name.
fn dir_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

fn sha256(path: &Path) -> String {
    Sha256::digest(std::fs::read(path).unwrap())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The example cube converted with every runtime into `out`.
fn example_output(out: &Path) {
    let ex = root().join("fixtures/example");
    convert_in(
        &root(),
        &[
            ex.join("cube.obj").to_str().unwrap(),
            "--ptex",
            ex.join("cube.ptx").to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--runtime",
            ALL,
        ],
    );
}

#[test]
fn same_bytes_from_any_working_directory() {
    let base = Scratch::new("manifest-cwd");
    let ex = root().join("fixtures/example");
    let (mesh, ptx) = (ex.join("cube.obj"), ex.join("cube.ptx"));
    // Relative inputs from the checkout, absolute output.
    let a = base.join("a");
    convert_in(
        &root(),
        &[
            "fixtures/example/cube.obj",
            "--ptex",
            "fixtures/example/cube.ptx",
            "-o",
            a.to_str().unwrap(),
            "--runtime",
            ALL,
        ],
    );
    // Absolute inputs from elsewhere, relative output.
    convert_in(
        &base,
        &[
            mesh.to_str().unwrap(),
            "--ptex",
            ptx.to_str().unwrap(),
            "-o",
            "b",
            "--runtime",
            ALL,
        ],
    );
    // From the inputs' own directory, with `./` and a `..` detour.
    let c = base.join("c");
    convert_in(
        &ex,
        &[
            "../example/cube.obj",
            "--ptex",
            "./cube.ptx",
            "-o",
            c.to_str().unwrap(),
            "--runtime",
            ALL,
        ],
    );
    let first = dir_bytes(&a);
    assert!(first.len() > 10, "{} files", first.len());
    for other in [base.join("b"), c] {
        let got = dir_bytes(&other);
        let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
        assert_eq!(names(&got), names(&first), "{}", other.display());
        for ((name, x), (_, y)) in first.iter().zip(&got) {
            assert!(x == y, "{name} differs in {}", other.display());
        }
    }
    // The inputs are recorded by name and by the hash of their bytes.
    let m = Manifest::read(&a).unwrap();
    let p = m.input(InputRole::Ptex).unwrap();
    assert_eq!(
        (p.file.as_str(), p.sha256.clone()),
        ("cube.ptx", sha256(&ptx))
    );
    let q = m.input(InputRole::Mesh).unwrap();
    assert_eq!(
        (q.file.as_str(), q.sha256.clone()),
        ("cube.obj", sha256(&mesh))
    );
    assert_eq!(m.inputs.len(), 2);
}

/// Reads every table of the output in `dir` and checks it against facts the writer does not
/// share: one record per face, classes and slices that cover the arrays exactly, neighbours
/// across edges and diagonals that point back, naive rectangles inside their pages. Returns
/// (edges checked, diagonals checked).
fn check_output(dir: &Path, quad: bool) -> (usize, usize) {
    let m = Manifest::read(dir).unwrap_or_else(|e| panic!("{e}"));
    // Re-serialized, the manifest is the file byte for byte: nothing is lost or reordered.
    let text = std::fs::read_to_string(dir.join(MANIFEST_FILE)).unwrap();
    assert!(m.to_json() == text, "{}: to_json differs", dir.display());

    /// The records, which re-encode to the file's bytes.
    fn table<R: Record>(m: &Manifest, dir: &Path) -> Vec<R> {
        let v: Vec<R> = m.read_table(dir).unwrap_or_else(|e| panic!("{e}"));
        let file = &m.table(R::TABLE).unwrap().file;
        assert!(
            encode_records(&v) == std::fs::read(dir.join(file)).unwrap(),
            "{file}"
        );
        v
    }
    let n = m.faces as usize;
    let faces: Vec<FaceRecord> = table(&m, dir);
    assert_eq!(faces.len(), n);
    let mut slots = HashSet::new();
    for (f, r) in faces.iter().enumerate() {
        let c = &m.classes[r.class as usize];
        assert!(r.slice < c.slices, "face {f}: slice {}", r.slice);
        assert_eq!(
            (r.ulog2 as u32, r.vlog2 as u32),
            (c.ulog2, c.vlog2),
            "face {f}"
        );
        assert!(
            slots.insert((r.class, r.slice)),
            "face {f}: slot taken twice"
        );
    }
    // Each class array has one layer per slice.
    for a in m.arrays.iter().filter(|a| a.kind == ArrayKind::Cell) {
        let c = &m.classes[a.class.unwrap() as usize];
        assert_eq!(a.layers, c.slices, "{}", a.name);
        assert_eq!(
            (a.width, a.height),
            (1 << c.ulog2, 1 << c.vlog2),
            "{}",
            a.name
        );
    }

    let (mut edges, mut diags) = (0, 0);
    let tr: Vec<TraverseRecord> = table(&m, dir);
    assert_eq!(tr.len(), n);
    for (f, t) in tr.iter().enumerate() {
        assert_eq!((t.class, t.slice), (faces[f].class, faces[f].slice));
        for (e, x) in t.edges.iter().enumerate() {
            if x.face < 0 {
                continue;
            }
            let g = x.face as usize;
            assert_eq!((x.class as u32, x.slice), (faces[g].class, faces[g].slice));
            if quad {
                // k = (e' - e + 2) mod 4 names the neighbour's edge e'; across it, g's
                // neighbour is f, with the inverse rotation.
                let e2 = (e + x.rot as usize + 2) % 4;
                let back = tr[g].edges[e2];
                assert_eq!(back.face as usize, f, "face {f} edge {e}: {g} edge {e2}");
                assert_eq!((back.rot + x.rot) % 4, 0, "face {f} edge {e}");
                assert_eq!(x.flags, 0, "face {f} edge {e}: flags on a quad mesh");
                edges += 1;
            }
        }
    }
    let cr: Vec<CornersRecord> = table(&m, dir);
    assert_eq!(cr.len(), n);
    for (f, r) in cr.iter().enumerate() {
        for (c, d) in r.corners.iter().enumerate() {
            if d.face < 0 {
                continue;
            }
            let g = d.face as usize;
            assert_ne!(g, f);
            assert_eq!((d.class as u32, d.slice), (faces[g].class, faces[g].slice));
            let back = cr[g].corners[d.corner as usize];
            assert_eq!(
                (back.face as usize, back.corner as usize),
                (f, c),
                "face {f} corner {c}"
            );
            assert_eq!((back.rot + d.rot) % 4, 0, "face {f} corner {c}");
            diags += 1;
        }
    }

    let rects: Vec<NaiveRect> = table(&m, dir);
    assert_eq!(rects.len(), n);
    let page = m.naive_page_size.expect("naive page size");
    let pages = m
        .arrays
        .iter()
        .filter(|a| a.kind == ArrayKind::Page)
        .count() as u32;
    for (f, r) in rects.iter().enumerate() {
        assert!(r.page < pages, "face {f}: page {} of {pages}", r.page);
        assert!(r.x + r.w <= page && r.y + r.h <= page, "face {f}: {r:?}");
        assert_eq!(
            (r.w, r.h),
            (1 << faces[f].ulog2, 1 << faces[f].vlog2),
            "face {f}"
        );
    }
    for (f, a) in rects.iter().enumerate() {
        for b in &rects[f + 1..] {
            let apart = a.page != b.page
                || a.x + a.w <= b.x
                || b.x + b.w <= a.x
                || a.y + a.h <= b.y
                || b.y + b.h <= a.y;
            assert!(apart, "{a:?} and {b:?} overlap");
        }
    }
    (edges, diags)
}

#[test]
fn tables_read_back_and_agree_with_the_mesh() {
    let out = Scratch::new("manifest-tables-example");
    example_output(&out);
    let (e, d) = check_output(&out, true);
    // A closed cube: every edge has a neighbour; its corners are valence 3 (no diagonals).
    assert_eq!((e, d), (24, 0));

    // A larger quad mesh with regular valence-4 corners, where the shared fixtures are.
    let teapot = fixtures::ptex_dir().join("disney/teapot");
    if teapot.is_dir() {
        let out = Scratch::new("manifest-tables-teapot");
        convert_in(
            &root(),
            &[
                teapot.join("teapot.obj").to_str().unwrap(),
                "--ptex",
                teapot.join("teapot.ptx").to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--runtime",
                ALL,
            ],
        );
        let (e, d) = check_output(&out, true);
        eprintln!("teapot: {e} edges point back, {d} diagonals point back");
        assert!(e > 0 && d > 0);
    }
}

/// Copies the files of `from` into a fresh scratch directory.
fn copy_of(from: &Path, name: &str) -> Scratch {
    let to = Scratch::new(name);
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
    to
}

/// Runs `f` with panics caught: a panic fails the test with the case's name.
fn no_panic<T>(case: &str, f: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|_| panic!("{case}: panicked"))
}

/// The error must exist, name `file` and say `needle`.
fn fails<T: std::fmt::Debug>(case: &str, r: Result<T, ManifestError>, file: &Path, needle: &str) {
    let e = match r {
        Ok(v) => panic!("{case}: accepted: {v:?}"),
        Err(e) => e,
    };
    let msg = e.to_string();
    assert_eq!(e.path(), file, "{case}: {msg}");
    assert!(
        msg.contains(&file.display().to_string()),
        "{case}: {msg:?} does not name {}",
        file.display()
    );
    assert!(msg.contains(needle), "{case}: {msg:?} lacks {needle:?}");
    eprintln!("{case}: {msg}");
}

#[test]
fn hostile_manifests_and_tables_fail_naming_the_file() {
    let good = Scratch::new("manifest-hostile-good");
    example_output(&good);
    let text = std::fs::read_to_string(good.join(MANIFEST_FILE)).unwrap();
    let base = Manifest::read(&good).unwrap();

    // The manifest's text replaced.
    let text_cases: Vec<(&str, String, &str)> = vec![
        ("truncated", text[..text.len() / 2].to_string(), "EOF"),
        ("empty", String::new(), "EOF"),
        ("not an object", "[1, 2]".into(), "not a JSON object"),
        ("trailing bytes", format!("{text}}}"), "trailing"),
        (
            "wrong format",
            text.replace("\"ptexpack-manifest\"", "\"ptexpack-manifesto\""),
            "format",
        ),
        (
            "newer version",
            text.replace("\"version\": 1\n}", "\"version\": 2\n}"),
            "version 2",
        ),
        (
            "a count as a string",
            text.replace("\"faces\": 6,", "\"faces\": \"six\","),
            "faces",
        ),
        (
            "a field missing",
            text.replace("\"mesh_file\": \"mesh.glb\",", ""),
            "mesh_file",
        ),
        // The closed vocabularies are types: a value outside one fails where it stands.
        (
            "an unknown field type",
            text.replacen("\"type\": \"u32\"", "\"type\": \"u64\"", 1),
            "tables[0].fields[0].type: unknown variant `u64`",
        ),
        (
            "an unknown coverage",
            text.replace("\"coverage\": \"alpha\"", "\"coverage\": \"beta\""),
            "coverage: unknown variant `beta`",
        ),
        (
            "an unknown array kind",
            text.replacen("\"kind\": \"corner\"", "\"kind\": \"corners\"", 1),
            "kind: unknown variant `corners`",
        ),
        (
            "an unknown runtime",
            text.replacen("\"runtime\": \"discard\"", "\"runtime\": \"fancy\"", 1),
            "unknown variant `fancy`",
        ),
        (
            "big-endian tables",
            text.replacen("\"endianness\": \"little\"", "\"endianness\": \"big\"", 1),
            "endianness: unknown variant `big`",
        ),
    ];
    for (case, t, needle) in text_cases {
        assert_ne!(t, text, "{case}: the edit took");
        let dir = copy_of(&good, "hostile-text");
        std::fs::write(dir.join(MANIFEST_FILE), t).unwrap();
        let path = dir.join(MANIFEST_FILE);
        fails(case, no_panic(case, || Manifest::read(&dir)), &path, needle);
    }

    // The manifest edited as a value, then written as the converter would.
    type Edit = Box<dyn Fn(&mut Manifest)>;
    let edits: Vec<(&str, Edit, &str)> = vec![
        (
            "runtime lists a missing array",
            Box::new(|m| m.runtimes[0].arrays.push("nowhere_c0_1x1".into())),
            "not in arrays",
        ),
        (
            "runtime lists a missing table",
            Box::new(|m| m.runtimes[0].tables.push("nowhere".into())),
            "not in tables",
        ),
        (
            "duplicate array",
            Box::new(|m| {
                let a = m.arrays[0].clone();
                m.arrays.push(a);
            }),
            "twice",
        ),
        (
            "class out of range",
            Box::new(|m| m.arrays[0].class = Some(99)),
            "out of range",
        ),
        (
            "class index not its position",
            Box::new(|m| m.classes[1].index = 0),
            "index",
        ),
        (
            "a table file outside the directory",
            Box::new(|m| m.tables[0].file = "../faces.bin".into()),
            "plain file name",
        ),
        (
            "an input recorded with its directory",
            Box::new(|m| m.inputs[0].file = "fixtures/example/cube.ptx".into()),
            "plain file name",
        ),
        (
            "a field past the record",
            Box::new(|m| m.tables[0].fields[0].offset = 100),
            "past",
        ),
        (
            "payload not records x size",
            Box::new(|m| m.tables[0].records += 1),
            "payload_bytes",
        ),
        (
            "memory of a runtime not listed",
            Box::new(|m| {
                m.memory[0].runtime = Runtime::ALL
                    .into_iter()
                    .find(|r| m.runtime(*r).is_none())
                    .expect("a runtime not converted for")
            }),
            "not in runtimes",
        ),
        (
            "slices not the face count",
            Box::new(|m| m.faces += 1),
            "slices",
        ),
    ];
    for (case, edit, needle) in edits {
        let dir = copy_of(&good, "hostile-edit");
        let mut m = base.clone();
        edit(&mut m);
        assert_ne!(m, base, "{case}: the edit took");
        std::fs::write(dir.join(MANIFEST_FILE), m.to_json()).unwrap();
        let path = dir.join(MANIFEST_FILE);
        fails(case, no_panic(case, || Manifest::read(&dir)), &path, needle);
    }

    // Valid manifests whose tables do not read as the records: the layout names the manifest,
    // the length and a missing file name the table file.
    let dir = copy_of(&good, "hostile-layout");
    let mpath = dir.join(MANIFEST_FILE);
    let mut m = base.clone();
    let t = m.tables.iter_mut().find(|t| t.name == "faces").unwrap();
    let (a, b) = (t.fields[0].offset, t.fields[1].offset);
    (t.fields[0].offset, t.fields[1].offset) = (b, a);
    std::fs::write(&mpath, m.to_json()).unwrap();
    let m = Manifest::read(&dir).expect("a self-consistent layout is a valid manifest");
    let r = no_panic("swapped fields", || m.read_table::<FaceRecord>(&dir));
    fails("swapped fields", r, &mpath, "\"class\" u32 at 4");
    let mut m2 = base.clone();
    let t = m2.tables.iter_mut().find(|t| t.name == "traverse").unwrap();
    t.fields[1].ty = FieldType::I32;
    let r = no_panic("retyped field", || m2.read_table::<TraverseRecord>(&dir));
    fails("retyped field", r, &mpath, "\"slice\" i32");

    let dir = copy_of(&good, "hostile-bin");
    let mut faces = std::fs::read(dir.join("faces.bin")).unwrap();
    faces.push(0);
    std::fs::write(dir.join("faces.bin"), &faces).unwrap();
    let traverse = std::fs::read(dir.join("traverse.bin")).unwrap();
    std::fs::write(dir.join("traverse.bin"), &traverse[..traverse.len() - 1]).unwrap();
    std::fs::remove_file(dir.join("corners.bin")).unwrap();
    let m = Manifest::read(&dir).unwrap();
    let r = no_panic("long .bin", || m.read_table::<FaceRecord>(&dir));
    fails("long .bin", r, &dir.join("faces.bin"), "73 bytes");
    let r = no_panic("short .bin", || m.read_table::<TraverseRecord>(&dir));
    fails("short .bin", r, &dir.join("traverse.bin"), "56 bytes");
    let r = no_panic("missing .bin", || m.read_table::<CornersRecord>(&dir));
    fails("missing .bin", r, &dir.join("corners.bin"), "cannot open");
    let mut m3 = m.clone();
    m3.tables.retain(|t| t.name != "naive_rects");
    let r = no_panic("unlisted table", || m3.read_table::<NaiveRect>(&dir));
    fails("unlisted table", r, &dir.join(MANIFEST_FILE), "naive_rects");

    // No manifest, or a directory in its place.
    let dir = Scratch::new("manifest-hostile-none");
    let path = dir.join(MANIFEST_FILE);
    fails("no manifest", Manifest::read(&dir), &path, "cannot open");
    std::fs::create_dir(&path).unwrap();
    let r = no_panic("a directory", || Manifest::read(&dir));
    fails("a directory", r, &path, "cannot read");

    // Every prefix and many byte flips of a real manifest: an error or a manifest, never a
    // panic (and a prefix is never accepted).
    let bytes = text.as_bytes();
    let path = Path::new("prefix/manifest.json");
    for n in (0..bytes.len()).step_by(7) {
        let r = no_panic(&format!("prefix {n}"), || {
            Manifest::parse(&bytes[..n], path)
        });
        assert!(r.is_err(), "prefix {n} accepted");
    }
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let (mut ok, mut err) = (0, 0);
    for i in 0..3000 {
        let mut b = bytes.to_vec();
        for _ in 0..1 + next() % 3 {
            let at = (next() % b.len() as u64) as usize;
            b[at] = match next() % 4 {
                0 => b'"',
                1 => b'9',
                2 => b'-',
                _ => next() as u8,
            };
        }
        match no_panic(&format!("flip {i}"), || Manifest::parse(&b, path)) {
            Ok(_) => ok += 1,
            Err(e) => {
                assert_eq!(e.path(), path);
                err += 1;
            }
        }
    }
    eprintln!("byte flips: {err} refused, {ok} still valid");
    assert!(err > 0);
}
