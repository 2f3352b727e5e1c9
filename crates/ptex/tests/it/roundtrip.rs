//! Round trip through the project's reader and writer: every fixture the reader accepts is
//! read, written again and read back; face info, meta data, full-resolution data and the
//! reductions must survive (crc32 equal), and files without edits keep their level structure.

use ptex::dump::dump_reductions;
use ptex::format::{face_flags, MeshType};
use ptex::write::{encode_ptex, FaceInput, TextureSpec};
use ptex::{PtexReader, ReadOptions};
use testkit::fixtures;

/// Re-encodes what `r` returns. Constant faces go in as constants (with their logical res),
/// everything else as full-resolution texels.
fn rewrite(r: &PtexReader) -> Vec<u8> {
    let info = r.info();
    let spec = TextureSpec {
        mesh_type: info.mesh_type,
        data_type: info.data_type,
        nchannels: info.nchannels,
        alpha_channel: info.alpha_channel,
        u_border: info.u_border_mode,
        v_border: info.v_border_mode,
        edge_filter: info.edge_filter_mode,
        mipmaps: r.level_infos().len() > 1,
    };
    let faces: Vec<FaceInput> = (0..info.nfaces)
        .map(|f| {
            let fi = r.face_infos()[f];
            if fi.is_constant() {
                FaceInput::constant(fi, r.constant_value(f).to_vec())
            } else {
                FaceInput::texels(fi, r.face_data(f).unwrap())
            }
        })
        .collect();
    encode_ptex(&spec, &faces, r.meta()).unwrap()
}

#[test]
fn every_readable_fixture_survives_write_and_read() {
    if fixtures::shared_fixtures("round-trips every reference fixture").is_none() {
        return;
    }
    let mut checked = 0;
    let mut refused = Vec::new();
    let mut failures = Vec::new();
    for path in fixtures::ptex_files(&[".ptx"]) {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let Ok(a) = PtexReader::open(&path) else {
            refused.push(name);
            continue;
        };
        let readable = (0..a.nfaces()).all(|f| a.face_data(f).is_ok());
        if !readable {
            refused.push(name);
            continue;
        }
        let bytes = rewrite(&a);
        let b =
            PtexReader::from_bytes(format!("{name} (rewritten)"), bytes, ReadOptions::default())
                .unwrap();
        let mut fail = |what: String| failures.push(format!("{name}: {what}"));
        let edited = a.info().has_edits;
        // Key order is layout (small items, then large ones, then edits), not content.
        let sorted = |r: &PtexReader| {
            let mut m = r.meta().to_vec();
            m.sort_by(|x, y| x.key.cmp(&y.key));
            m
        };
        if sorted(&a) != sorted(&b) {
            fail("meta data differs".into());
        }
        // OpenUSD's `_force_quads` file holds triangle data under a quad header: its stored
        // reductions were made by the triangle rule, a quad writer's are 2×2 boxes.
        let stored_by_other_rule = name.contains("force_quads");
        if !edited {
            let la: Vec<u32> = a.level_infos().iter().map(|l| l.nfaces).collect();
            let lb: Vec<u32> = b.level_infos().iter().map(|l| l.nfaces).collect();
            if la != lb {
                fail(format!("level structure {la:?} became {lb:?}"));
            }
        }
        let quad = a.info().mesh_type == MeshType::Quad;
        for f in 0..a.nfaces() {
            let (fa, fb) = (a.face_infos()[f], b.face_infos()[f]);
            // hasedits is a reader flag; nbconstant is not recomputed by incremental edits, so
            // an edited file's stored flag may be stale where the writer's is fresh.
            let mut mask = !face_flags::HAS_EDITS;
            if edited {
                mask &= !face_flags::NB_CONSTANT;
            }
            if fa.res != fb.res || fa.adjfaces != fb.adjfaces || fa.adjedges != fb.adjedges {
                fail(format!("face {f}: face info {fa:?} became {fb:?}"));
            }
            if fa.flags & mask != fb.flags & mask {
                fail(format!("face {f}: flags {} became {}", fa.flags, fb.flags));
            }
            // An edit record carries the average its own writer computed.
            if !fa.has_edits() && a.constant_value(f) != b.constant_value(f) {
                fail(format!("face {f}: constant value differs"));
            }
            let crc = |r: &PtexReader| crc32fast::hash(&r.face_data(f).unwrap());
            if crc(&a) != crc(&b) {
                fail(format!("face {f}: full-res data differs"));
            }
            // An edited face's reductions are reader-computed in the original (two halvings
            // per level) and stored in the rewrite (one 2×2 box): not comparable.
            if fa.has_edits() || stored_by_other_rule {
                continue;
            }
            let ps = a.pixel_size();
            for res in dump_reductions(fa.res, quad) {
                let ra = a.face_data_at(f, res).unwrap().to_vec(ps);
                let rb = b.face_data_at(f, res).unwrap().to_vec(ps);
                if crc32fast::hash(&ra) != crc32fast::hash(&rb) {
                    fail(format!("face {f}: reduction {res} differs"));
                }
            }
        }
        checked += 1;
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Everything but the six malformed files and OpenUSD's non-square triangle file reads.
    assert!(
        checked >= 25,
        "only {checked} fixtures round-tripped; refused: {refused:?}"
    );
    assert_eq!(refused.len(), 7, "refused: {refused:?}");
}
