//! The per-face tables, as little-endian records whose layout ([`Field`]s) goes into the
//! manifest: `faces` (class and slice of every face), `traverse` (§4.3: own class and slice,
//! per edge the neighbour, rotation, its class and slice, and the subface-half flags),
//! `corners` (the diagonal face at regular valence-4 corners, for the corner variant only)
//! and `naive_rects` (each face's rectangle in the naive atlas pages).

use super::links::{rotation, Links};
use crate::faceset::FaceSet;
use crate::plan::Plan;

/// One field of a table record.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Field {
    pub name: String,
    /// "u8", "u16", "u32", "i32".
    #[serde(rename = "type")]
    pub ty: &'static str,
    /// Byte offset in the record.
    pub offset: u32,
}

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
    /// The record of face `i`.
    pub fn record(&self, i: usize) -> &[u8] {
        let r = self.record_size as usize;
        &self.bytes[i * r..(i + 1) * r]
    }
    /// Field `name` of record `i`, widened to i64.
    pub fn get(&self, i: usize, name: &str) -> Option<i64> {
        let f = self.fields.iter().find(|f| f.name == name)?;
        let r = self.record(i);
        let o = f.offset as usize;
        Some(match f.ty {
            "u8" => r[o] as i64,
            "u16" => u16::from_le_bytes([r[o], r[o + 1]]) as i64,
            "u32" => u32::from_le_bytes([r[o], r[o + 1], r[o + 2], r[o + 3]]) as i64,
            _ => i32::from_le_bytes([r[o], r[o + 1], r[o + 2], r[o + 3]]) as i64,
        })
    }
}

/// Builds records field by field, keeping the layout beside the bytes.
struct Builder {
    fields: Vec<Field>,
    bytes: Vec<u8>,
    record: Vec<u8>,
    first: bool,
}

impl Builder {
    fn new() -> Self {
        Self {
            fields: Vec::new(),
            bytes: Vec::new(),
            record: Vec::new(),
            first: true,
        }
    }
    fn put(&mut self, name: &str, ty: &'static str, b: &[u8]) {
        if self.first {
            self.fields.push(Field {
                name: name.to_string(),
                ty,
                offset: self.record.len() as u32,
            });
        }
        self.record.extend_from_slice(b);
    }
    fn u8(&mut self, name: &str, v: u8) {
        self.put(name, "u8", &[v]);
    }
    fn u16(&mut self, name: &str, v: u16) {
        self.put(name, "u16", &v.to_le_bytes());
    }
    fn u32(&mut self, name: &str, v: u32) {
        self.put(name, "u32", &v.to_le_bytes());
    }
    fn i32(&mut self, name: &str, v: i32) {
        self.put(name, "i32", &v.to_le_bytes());
    }
    fn end(&mut self) {
        self.first = false;
        self.bytes.append(&mut self.record);
    }
    fn finish(self, name: &str, records: usize) -> Table {
        let record_size = self.bytes.len().checked_div(records).unwrap_or(0) as u32;
        Table {
            name: name.to_string(),
            record_size,
            records: records as u32,
            fields: self.fields,
            bytes: self.bytes,
        }
    }
}

/// Face flags in the `faces` table.
pub mod face_flags {
    pub const SUBFACE: u8 = 1;
    pub const CONSTANT: u8 = 2;
}

/// Edge flags in the `traverse` table.
pub mod edge_flags {
    /// The neighbour is a subface covering the first half of this (main-face) edge, from the
    /// edge's start corner; the second half's subface is the neighbour's neighbour across its
    /// edge (adjedge + 3) % 4. Across the edge, neighbour uv units are twice this face's.
    pub const SUBFACE_HALF: u8 = 1;
    /// This subface's edge is the first half of the (main) neighbour's edge (from the
    /// neighbour edge's start corner); neighbour uv units are half this face's.
    pub const FIRST_HALF_OF_NEIGHBOUR: u8 = 2;
    /// ... the second half.
    pub const SECOND_HALF_OF_NEIGHBOUR: u8 = 4;
}

/// 12 bytes per face: class u32, slice u32, ulog2 u8, vlog2 u8, flags u8, pad u8.
pub fn faces_table(set: &FaceSet, plan: &Plan) -> Table {
    let mut b = Builder::new();
    for (f, p) in plan.faces.iter().enumerate() {
        let face = &set.faces[f];
        b.u32("class", p.class);
        b.u32("slice", p.slice);
        b.u8("ulog2", p.res.ulog2 as u8);
        b.u8("vlog2", p.res.vlog2 as u8);
        let mut fl = 0;
        if face.is_subface() {
            fl |= face_flags::SUBFACE;
        }
        if face.constant {
            fl |= face_flags::CONSTANT;
        }
        b.u8("flags", fl);
        b.u8("pad", 0);
        b.end();
    }
    b.finish("faces", plan.faces.len())
}

/// 56 bytes per face: class u32, slice u32, then per edge e (12 bytes at 8 + 12e): neighbour
/// face i32 (−1: mesh border), its class u16, rotation k = (e′ − e + 2) mod 4 u8, flags u8
/// ([`edge_flags`]), its slice u32.
pub fn traverse_table(set: &FaceSet, plan: &Plan, links: &Links) -> Table {
    let mut b = Builder::new();
    for (f, p) in plan.faces.iter().enumerate() {
        let face = &set.faces[f];
        b.u32("class", p.class);
        b.u32("slice", p.slice);
        for e in 0..4 {
            let g = face.info.adjfaces[e];
            let valid = g >= 0 && (g as usize) < plan.faces.len();
            let (class, slice, rot, mut flags) = if valid {
                let q = &plan.faces[g as usize];
                (
                    q.class as u16,
                    q.slice,
                    rotation(e, face.info.adjedge(e)),
                    0u8,
                )
            } else {
                (0, 0, 0, 0)
            };
            if valid {
                let gs = set.faces[g as usize].is_subface();
                if !face.is_subface() && gs {
                    flags |= edge_flags::SUBFACE_HALF;
                } else if face.is_subface() && !gs {
                    // From the links: which half of the neighbour's edge this one is.
                    flags |= match links.segments[f][e].first() {
                        Some(s) if s.s0 == 0.5 => edge_flags::FIRST_HALF_OF_NEIGHBOUR,
                        _ => edge_flags::SECOND_HALF_OF_NEIGHBOUR,
                    };
                }
            }
            b.i32(&format!("edge{e}.face"), if valid { g } else { -1 });
            b.u16(&format!("edge{e}.class"), class);
            b.u8(&format!("edge{e}.rot"), rot);
            b.u8(&format!("edge{e}.flags"), flags);
            b.u32(&format!("edge{e}.slice"), slice);
        }
        b.end();
    }
    b.finish("traverse", plan.faces.len())
}

/// 48 bytes per face, per corner c (12 bytes at 12c): diagonal face i32 (−1 unless the vertex
/// is regular valence 4), its class u16, rotation u8 (quarter turns from this frame to the
/// diagonal's), its corner at the vertex u8, its slice u32. A point p beyond corner c maps to
/// R_k(p − corner_uv(c)) + corner_uv(corner), R_k turning vectors (du, dv) → (−dv, du) k times.
pub fn corners_table(set: &FaceSet, plan: &Plan, links: &Links) -> Table {
    let _ = set;
    let mut b = Builder::new();
    for f in 0..plan.faces.len() {
        for c in 0..4 {
            let d = links.diagonals[f][c];
            let q = d.map(|d| plan.faces[d.face as usize]);
            b.i32(&format!("corner{c}.face"), d.map_or(-1, |d| d.face as i32));
            b.u16(&format!("corner{c}.class"), q.map_or(0, |q| q.class as u16));
            b.u8(&format!("corner{c}.rot"), d.map_or(0, |d| d.rot));
            b.u8(&format!("corner{c}.corner"), d.map_or(0, |d| d.corner));
            b.u32(&format!("corner{c}.slice"), q.map_or(0, |q| q.slice));
        }
        b.end();
    }
    b.finish("corners", plan.faces.len())
}

/// A face's place in the naive atlas.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rect {
    pub page: u32,
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

/// 20 bytes per face: page, x, y, w, h (u32 texels; y = 0 is the first row, v = 0).
pub fn rects_table(rects: &[Rect]) -> Table {
    let mut b = Builder::new();
    for r in rects {
        b.u32("page", r.page);
        b.u32("x", r.x);
        b.u32("y", r.y);
        b.u32("w", r.w);
        b.u32("h", r.h);
        b.end();
    }
    b.finish("naive_rects", rects.len())
}

/// Shelf-packs the planned faces (power-of-two sizes, tallest first) edge to edge into square
/// pages; returns the page size and each face's rectangle (in face order).
pub fn pack_pages(plan: &Plan) -> (usize, Vec<Rect>) {
    let dims: Vec<(usize, usize)> = plan.faces.iter().map(|p| (p.res.u(), p.res.v())).collect();
    let area: usize = dims.iter().map(|(w, h)| w * h).sum();
    let largest = dims.iter().map(|&(w, h)| w.max(h)).max().unwrap_or(1);
    let side = ((area as f64).sqrt().ceil() as usize).next_power_of_two();
    let p = side.clamp(largest, largest.max(4096));
    let mut order: Vec<usize> = (0..dims.len()).collect();
    order.sort_by(|&a, &b| (dims[b].1, dims[b].0, a).cmp(&(dims[a].1, dims[a].0, b)));
    let mut rects = vec![
        Rect {
            page: 0,
            x: 0,
            y: 0,
            w: 0,
            h: 0
        };
        dims.len()
    ];
    let (mut page, mut x, mut y, mut row_h) = (0u32, 0usize, 0usize, 0usize);
    for f in order {
        let (w, h) = dims[f];
        if x + w > p {
            x = 0;
            y += row_h;
            row_h = 0;
        }
        if y + h > p {
            page += 1;
            x = 0;
            y = 0;
            row_h = 0;
        }
        rects[f] = Rect {
            page,
            x: x as u32,
            y: y as u32,
            w: w as u32,
            h: h as u32,
        };
        x += w;
        row_h = row_h.max(h);
    }
    (p, rects)
}
