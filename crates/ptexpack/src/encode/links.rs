//! Boundary links between faces: which part of each face edge coincides with which part of a
//! neighbour's edge (whole edges between faces of one kind; halves at quad ↔ subface
//! T-junctions, ptex-format §15.2), the vertex groups (every face corner, and every
//! T-junction midpoint, that is one point of the surface), and the diagonal face at regular
//! valence-4 corners. Everything later that reaches across an edge or a vertex asks here, so
//! the rules of §3.2 and §15.2 live in one place.

use crate::input::faceset::Face;

/// Part `[t0, t1]` of a face edge (edge parameter t runs from the edge's start corner) that
/// coincides with the neighbour's edge `edge` at parameter `s0 → s1` (always reversed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub t0: f32,
    pub t1: f32,
    pub face: u32,
    pub edge: u8,
    pub s0: f32,
    pub s1: f32,
}

impl Segment {
    pub fn len(&self) -> f32 {
        self.t1 - self.t0
    }
    /// Neighbour parameter at own parameter `t`.
    #[inline]
    pub fn map(&self, t: f32) -> f32 {
        self.s0 + per_own_unit((t - self.t0) * (self.s1 - self.s0), self.t1 - self.t0)
    }
    /// Neighbour uv units per own uv unit across the edge (2 from a quad into a subface).
    #[inline]
    pub fn scale(&self) -> f32 {
        per_own_unit((self.s1 - self.s0).abs(), self.t1 - self.t0)
    }
}

/// x / len, without the division where the segment is a whole edge (len 1: x / 1 is x,
/// exactly): every ghost cell maps its box through its segment, and the divisions were on
/// its chain of dependent ones.
#[inline(always)]
fn per_own_unit(x: f32, len: f32) -> f32 {
    if len == 1.0 {
        x
    } else {
        x / len
    }
}

/// One point of the surface where face corners meet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Group {
    /// (face, corner), ascending.
    pub members: Vec<(u32, u8)>,
    /// For a T-junction midpoint: the main face and its edge whose midpoint this is.
    pub t_junction: Option<(u32, u8)>,
}

/// Where a diagonal lookup goes: the face across a regular valence-4 corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Diagonal {
    pub face: u32,
    /// The diagonal face's corner at the shared vertex.
    pub corner: u8,
    /// Quarter turns from this face's frame to the diagonal face's.
    pub rot: u8,
}

#[derive(Debug, Clone)]
pub struct Links {
    /// Per face and edge, the linked parts in ascending t.
    pub segments: Vec<[Vec<Segment>; 4]>,
    /// Per face corner, its group.
    pub corner_group: Vec<[u32; 4]>,
    /// Per face edge split at a T-junction, the group of its midpoint.
    pub mid_group: Vec<[Option<u32>; 4]>,
    pub groups: Vec<Group>,
    pub diagonals: Vec<[Option<Diagonal>; 4]>,
}

struct UnionFind(Vec<u32>);

impl UnionFind {
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[x as usize];
            self.0[x as usize] = self.0[p as usize];
            x = p;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            // Smaller root wins: the result does not depend on the order of unions.
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            self.0[hi as usize] = lo;
        }
    }
}

/// §3.2: quarter turns from a face's frame into the neighbour's when crossing edge `e` into
/// the neighbour's edge `e2`.
pub fn rotation(e: usize, e2: usize) -> u8 {
    ((e2 + 6 - e) % 4) as u8
}

impl Links {
    #[allow(clippy::needless_range_loop, clippy::redundant_closure_call)]
    pub fn build(faces: &[Face]) -> Self {
        let n = faces.len();
        let adj = |f: usize, e: usize| -> Option<(usize, usize)> {
            let g = faces[f].info.adjfaces[e];
            (g >= 0 && (g as usize) < n).then(|| (g as usize, faces[f].info.adjedge(e)))
        };
        let sub = |f: usize| faces[f].is_subface();
        let mut segments: Vec<[Vec<Segment>; 4]> = (0..n).map(|_| Default::default()).collect();
        // Corner ids 4f + c; T-junction midpoints get ids after them.
        let mut uf = UnionFind((0..4 * n as u32).collect());
        let cid = |f: usize, c: usize| (4 * f + c % 4) as u32;
        let mut mids: Vec<(usize, usize, u32)> = Vec::new();
        let seg = |t0, t1, face: usize, edge: usize, s0, s1| Segment {
            t0,
            t1,
            face: face as u32,
            edge: edge as u8,
            s0,
            s1,
        };
        for f in 0..n {
            for e in 0..4 {
                let Some((g, e2)) = adj(f, e) else { continue };
                match (sub(f), sub(g)) {
                    (false, true) => {
                        // Quad edge e met by two subfaces: the primary g (named by the quad)
                        // covers the first half, the one across g's edge (e2+3)%4 the second.
                        if adj(g, e2) != Some((f, e)) {
                            continue;
                        }
                        segments[f][e].push(seg(0.0, 0.5, g, e2, 1.0, 0.0));
                        segments[g][e2].push(seg(0.0, 1.0, f, e, 0.5, 0.0));
                        uf.union(cid(f, e), cid(g, e2 + 1));
                        let mid = uf.0.len() as u32;
                        uf.0.push(mid);
                        uf.union(mid, cid(g, e2));
                        mids.push((f, e, mid));
                        let ne = (e2 + 3) % 4;
                        if let Some((g2, a2)) = adj(g, ne) {
                            let e3 = (a2 + 3) % 4;
                            if sub(g2) && adj(g2, e3).map(|x| x.0) == Some(f) {
                                segments[f][e].push(seg(0.5, 1.0, g2, e3, 1.0, 0.0));
                                segments[g2][e3].push(seg(0.0, 1.0, f, e, 1.0, 0.5));
                                uf.union(cid(f, e + 1), cid(g2, e3));
                                uf.union(mid, cid(g2, e3 + 1));
                            }
                        }
                    }
                    (true, false) => {} // linked from the quad's side
                    _ => {
                        // A whole edge, linked once from its lower (face, edge) end.
                        if adj(g, e2) != Some((f, e)) || (g, e2) < (f, e) {
                            continue;
                        }
                        segments[f][e].push(seg(0.0, 1.0, g, e2, 1.0, 0.0));
                        if (g, e2) != (f, e) {
                            segments[g][e2].push(seg(0.0, 1.0, f, e, 1.0, 0.0));
                        }
                        uf.union(cid(f, e), cid(g, e2 + 1));
                        uf.union(cid(f, e + 1), cid(g, e2));
                    }
                }
            }
        }
        for s in segments.iter_mut().flatten() {
            s.sort_by(|a, b| a.t0.total_cmp(&b.t0));
        }

        // Groups numbered in order of first appearance: deterministic.
        let total = uf.0.len();
        let mut label = vec![u32::MAX; total];
        let mut groups: Vec<Group> = Vec::new();
        let mut corner_group = vec![[0u32; 4]; n];
        for f in 0..n {
            for c in 0..4 {
                let r = uf.find(cid(f, c)) as usize;
                if label[r] == u32::MAX {
                    label[r] = groups.len() as u32;
                    groups.push(Group {
                        members: Vec::new(),
                        t_junction: None,
                    });
                }
                corner_group[f][c] = label[r];
                groups[label[r] as usize].members.push((f as u32, c as u8));
            }
        }
        let mut mid_group = vec![[None; 4]; n];
        for &(f, e, mid) in &mids {
            let r = uf.find(mid) as usize;
            if label[r] == u32::MAX {
                label[r] = groups.len() as u32;
                groups.push(Group {
                    members: Vec::new(),
                    t_junction: None,
                });
            }
            mid_group[f][e] = Some(label[r]);
            groups[label[r] as usize].t_junction = Some((f as u32, e as u8));
        }

        // Diagonals: a clockwise walk that comes back in exactly four regular steps.
        let step = |f: usize, c: usize| -> Option<(usize, usize, u8)> {
            let (g, e2) = adj(f, c)?;
            if sub(g) != sub(f) || adj(g, e2) != Some((f, c)) {
                return None;
            }
            Some((g, (e2 + 1) % 4, rotation(c, e2)))
        };
        let diagonals = (0..n)
            .map(|f| {
                let mut d = [None; 4];
                for (c, dc) in d.iter_mut().enumerate() {
                    let walk = || -> Option<Diagonal> {
                        let (g1, c1, k1) = step(f, c)?;
                        let (g2, c2, k2) = step(g1, c1)?;
                        let (g3, c3, _) = step(g2, c2)?;
                        let (g4, c4, _) = step(g3, c3)?;
                        ((g4, c4) == (f, c)).then_some(Diagonal {
                            face: g2 as u32,
                            corner: c2 as u8,
                            rot: (k1 + k2) % 4,
                        })
                    };
                    *dc = walk();
                }
                d
            })
            .collect();
        Self {
            segments,
            corner_group,
            mid_group,
            groups,
            diagonals,
        }
    }
}

/// Edge parameter and outward depth of uv point (u, v) relative to edge `e` (§3.2 frame):
/// t runs from the edge's start corner, depth > 0 beyond the edge.
pub fn to_edge(e: usize, u: f32, v: f32) -> (f32, f32) {
    match e {
        0 => (u, -v),
        1 => (v, u - 1.0),
        2 => (1.0 - u, v - 1.0),
        _ => (1.0 - v, -u),
    }
}

/// Inverse of [`to_edge`].
pub fn from_edge(e: usize, t: f32, d: f32) -> (f32, f32) {
    match e {
        0 => (t, -d),
        1 => (1.0 + d, t),
        2 => (1.0 - t, 1.0 + d),
        _ => (-d, 1.0 - t),
    }
}

/// uv of corner `c`.
pub fn corner_uv(c: usize) -> (f32, f32) {
    [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)][c % 4]
}
