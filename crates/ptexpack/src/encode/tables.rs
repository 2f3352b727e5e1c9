//! The per-face tables, built from the record types of [`format::manifest`], which own
//! the byte layout the manifest lists: `faces` (class and slice of every face), `traverse`
//! (§4.3: own class and slice, per edge the neighbour, rotation, its class and slice, and the
//! subface-half flags), `corners` (the diagonal face at regular valence-4 corners, for the
//! corner variant only) and `naive_rects` (each face's rectangle in the naive atlas pages).

use format::manifest::{
    decode_records, encode_records, CornerLink, CornersRecord, FaceRecord, FieldEntry, NaiveRect,
    Record, TraverseEdge, TraverseRecord,
};

use super::links::{rotation, Links};
use crate::input::faceset::{Face, FaceSet};
use crate::plan::Plan;

// The flags live with the records they are stored in; re-exported for the encoder's users.
pub use format::manifest::{edge_flags, face_flags};

/// One field of a table record (the manifest's [`FieldEntry`]).
pub type Field = FieldEntry;

/// A table as the encoder hands it to the writer: its records' bytes and their layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// File stem (`NAME.bin`).
    pub name: String,
    pub record_size: u32,
    pub records: u32,
    pub fields: Vec<Field>,
    pub bytes: Vec<u8>,
}

impl Table {
    /// The table of `records`, named and laid out as `R` says.
    pub fn of<R: Record>(records: &[R]) -> Self {
        Self {
            name: R::TABLE.to_string(),
            record_size: R::SIZE as u32,
            records: records.len() as u32,
            fields: R::fields(),
            bytes: encode_records(records),
        }
    }

    /// The records, when this is `R`'s table (name, layout and length agree); `None`
    /// otherwise — reading another table's bytes as `R` would give wrong values, not an error.
    pub fn records<R: Record>(&self) -> Option<Vec<R>> {
        let ours = self.name == R::TABLE
            && self.record_size as usize == R::SIZE
            && self.fields == R::fields()
            && self.bytes.len() as u64 == self.records as u64 * R::SIZE as u64;
        if !ours {
            return None;
        }
        decode_records(&self.bytes)
    }

    /// The bytes of record `i`, if there is one.
    pub fn record(&self, i: usize) -> Option<&[u8]> {
        let r = self.record_size as usize;
        self.bytes
            .get(i.checked_mul(r)?..i.checked_add(1)?.checked_mul(r)?)
    }
}

/// A face's [`face_flags`].
pub(super) fn face_flags_of(face: &Face) -> u8 {
    let mut flags = 0;
    if face.is_subface() {
        flags |= face_flags::SUBFACE;
    }
    if face.constant {
        flags |= face_flags::CONSTANT;
    }
    flags
}

/// The `faces` table ([`FaceRecord`]): per face its class and slice, planned size, flags.
pub fn faces_table(set: &FaceSet, plan: &Plan) -> Table {
    let records: Vec<FaceRecord> = plan
        .faces
        .iter()
        .zip(&set.faces)
        .map(|(p, face)| FaceRecord {
            class: p.class,
            slice: p.slice,
            ulog2: p.res.ulog2 as u8,
            vlog2: p.res.vlog2 as u8,
            flags: face_flags_of(face),
        })
        .collect();
    Table::of(&records)
}

/// The `traverse` table ([`TraverseRecord`], §4.3): per face its own class and slice, per
/// edge the neighbour, its class and slice, the rotation k = (e′ − e + 2) mod 4 and the
/// subface-half flags ([`edge_flags`]).
pub fn traverse_table(set: &FaceSet, plan: &Plan, links: &Links) -> Table {
    let records: Vec<TraverseRecord> = plan
        .faces
        .iter()
        .enumerate()
        .map(|(f, p)| {
            let face = &set.faces[f];
            let edges = [0, 1, 2, 3].map(|e| {
                let g = face.info.adjfaces[e];
                if g < 0 || g as usize >= plan.faces.len() {
                    return TraverseEdge::BORDER;
                }
                let q = &plan.faces[g as usize];
                let gs = set.faces[g as usize].is_subface();
                let flags = if !face.is_subface() && gs {
                    edge_flags::SUBFACE_HALF
                } else if face.is_subface() && !gs {
                    // From the links: which half of the neighbour's edge this one is.
                    match links.segments[f][e].first() {
                        Some(s) if s.s0 == 0.5 => edge_flags::FIRST_HALF_OF_NEIGHBOUR,
                        _ => edge_flags::SECOND_HALF_OF_NEIGHBOUR,
                    }
                } else {
                    0
                };
                TraverseEdge {
                    face: g,
                    class: q.class as u16,
                    rot: rotation(e, face.info.adjedge(e)),
                    flags,
                    slice: q.slice,
                }
            });
            TraverseRecord {
                class: p.class,
                slice: p.slice,
                edges,
            }
        })
        .collect();
    Table::of(&records)
}

/// The `corners` table ([`CornersRecord`]), for the corner variant only: per face and corner
/// the diagonal face at a regular valence-4 vertex, the rotation into its frame, its corner
/// at the vertex, its class and slice.
pub fn corners_table(set: &FaceSet, plan: &Plan, links: &Links) -> Table {
    let _ = set;
    let records: Vec<CornersRecord> = (0..plan.faces.len())
        .map(|f| CornersRecord {
            corners: [0, 1, 2, 3].map(|c| match links.diagonals[f][c] {
                Some(d) => {
                    let q = &plan.faces[d.face as usize];
                    CornerLink {
                        face: d.face as i32,
                        class: q.class as u16,
                        rot: d.rot,
                        corner: d.corner,
                        slice: q.slice,
                    }
                }
                None => CornerLink::NONE,
            }),
        })
        .collect();
    Table::of(&records)
}

/// A face's place in the naive atlas (the `naive_rects` record).
pub type Rect = NaiveRect;

/// The `naive_rects` table ([`NaiveRect`]): each face's rectangle in the naive atlas pages.
pub fn rects_table(rects: &[Rect]) -> Table {
    Table::of(rects)
}

/// Shelf-packs the planned faces (power-of-two sizes, tallest first, [`super::pages::shelves`])
/// edge to edge into square pages; returns the page size and each face's rectangle (in face
/// order).
pub fn pack_pages(plan: &Plan) -> (usize, Vec<Rect>) {
    let dims: Vec<(usize, usize)> = plan.faces.iter().map(|p| (p.res.u(), p.res.v())).collect();
    let area: usize = dims.iter().map(|(w, h)| w * h).sum();
    let largest = dims.iter().map(|&(w, h)| w.max(h)).max().unwrap_or(1);
    let side = ((area as f64).sqrt().ceil() as usize).next_power_of_two();
    let p = side.clamp(largest, largest.max(4096));
    let order = super::pages::tallest_first(&dims);
    let (slots, _, _) = super::pages::shelves(&dims, &order, p, p)
        .expect("every face fits a page: p is at least the largest side");
    let rects = slots
        .iter()
        .zip(&dims)
        .map(|(s, &(w, h))| Rect {
            page: s.layer,
            x: s.x,
            y: s.y,
            w: w as u32,
            h: h as u32,
        })
        .collect();
    (p, rects)
}
