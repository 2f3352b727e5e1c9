//! The table records against their listed layouts (what the manifest says a reader finds
//! where), short input, and the plain file names a manifest may use.

use format::manifest::{
    decode_records, encode_records, plain_name, CornerLink, CornersRecord, FaceRecord, FieldType,
    NaiveRect, Record, TraverseEdge, TraverseRecord,
};

/// Field `name` of `record`, read through the listed layout alone.
fn by_layout<R: Record>(record: &[u8], name: &str) -> i64 {
    let f = R::fields()
        .into_iter()
        .find(|f| f.name == name)
        .expect("the record lists the field");
    let o = f.offset as usize;
    let b = &record[o..];
    match f.ty {
        FieldType::U8 => b[0] as i64,
        FieldType::U16 => u16::from_le_bytes([b[0], b[1]]) as i64,
        FieldType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64,
        FieldType::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64,
    }
}

/// The layout tiles the record exactly; write gives SIZE bytes that read takes back; and
/// each named value sits where the layout says (`want`: field name → value).
fn agree<R: Record + PartialEq + std::fmt::Debug>(r: R, want: &[(String, i64)]) {
    let fields = R::fields();
    let mut end = 0;
    for f in &fields {
        assert_eq!(f.offset, end, "{}: {} not packed", R::TABLE, f.name);
        end += f.ty.size();
    }
    assert_eq!(end as usize, R::SIZE, "{}", R::TABLE);
    let bytes = encode_records(std::slice::from_ref(&r));
    assert_eq!(bytes.len(), R::SIZE, "{}", R::TABLE);
    assert_eq!(R::read(&bytes), r, "{}", R::TABLE);
    for (name, v) in want {
        assert_eq!(by_layout::<R>(&bytes, name), *v, "{}: {name}", R::TABLE);
    }
    // Every listed field but the padding is named in `want`.
    let named = fields.iter().filter(|f| f.name != "pad").count();
    assert_eq!(named, want.len(), "{}", R::TABLE);
}

fn s(name: &str, v: i64) -> (String, i64) {
    (name.to_string(), v)
}

#[test]
fn record_layouts_agree_with_write_and_read() {
    agree(
        FaceRecord {
            class: 70_000,
            slice: 3,
            ulog2: 4,
            vlog2: 5,
            flags: 2,
        },
        &[
            s("class", 70_000),
            s("slice", 3),
            s("ulog2", 4),
            s("vlog2", 5),
            s("flags", 2),
        ],
    );
    let edge = |e: i64| TraverseEdge {
        face: if e == 2 { -1 } else { 100 + e as i32 },
        class: 200 + e as u16,
        rot: e as u8,
        flags: 1 << e,
        slice: 300_000 + e as u32,
    };
    let mut want = vec![s("class", 7), s("slice", 8)];
    for e in 0..4 {
        want.push(s(
            &format!("edge{e}.face"),
            if e == 2 { -1 } else { 100 + e },
        ));
        want.push(s(&format!("edge{e}.class"), 200 + e));
        want.push(s(&format!("edge{e}.rot"), e));
        want.push(s(&format!("edge{e}.flags"), 1 << e));
        want.push(s(&format!("edge{e}.slice"), 300_000 + e));
    }
    agree(
        TraverseRecord {
            class: 7,
            slice: 8,
            edges: [edge(0), edge(1), edge(2), edge(3)],
        },
        &want,
    );
    let link = |c: i64| CornerLink {
        face: if c == 1 { -1 } else { 10 + c as i32 },
        class: 20 + c as u16,
        rot: c as u8,
        corner: 3 - c as u8,
        slice: 40 + c as u32,
    };
    let mut want = Vec::new();
    for c in 0..4 {
        want.push(s(
            &format!("corner{c}.face"),
            if c == 1 { -1 } else { 10 + c },
        ));
        want.push(s(&format!("corner{c}.class"), 20 + c));
        want.push(s(&format!("corner{c}.rot"), c));
        want.push(s(&format!("corner{c}.corner"), 3 - c));
        want.push(s(&format!("corner{c}.slice"), 40 + c));
    }
    agree(
        CornersRecord {
            corners: [link(0), link(1), link(2), link(3)],
        },
        &want,
    );
    agree(
        NaiveRect {
            page: 1,
            x: 2,
            y: 3,
            w: 4,
            h: 5,
        },
        &[s("page", 1), s("x", 2), s("y", 3), s("w", 4), s("h", 5)],
    );
}

#[test]
fn short_bytes_read_as_zeros_without_panic() {
    assert_eq!(
        TraverseRecord::read(&[1, 0, 0]),
        TraverseRecord {
            class: 0,
            slice: 0,
            edges: [TraverseEdge::default(); 4],
        }
    );
    assert!(decode_records::<NaiveRect>(&[0; 21]).is_none());
    assert_eq!(
        decode_records::<NaiveRect>(&[0; 40]).map(|v| v.len()),
        Some(2)
    );
}

#[test]
fn plain_names_only() {
    for ok in ["faces.bin", "cube.ptx", "a b.obj", "..x"] {
        assert!(plain_name(ok), "{ok}");
    }
    for bad in ["", ".", "..", "../x", "/etc/passwd", "a/b", "a\\b", "a\0b"] {
        assert!(!plain_name(bad), "{bad:?}");
    }
}
