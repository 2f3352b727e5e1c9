//! Pipeline stage **topology** (DESIGN.md §2, §3; ptex-format.md §15): polygons → Ptex faces
//! and their adjacency, plus the mesh statistics and problems that `ptexpack info` reports.
//!
//! * [`MeshAnalysis::new`] works on any [`Mesh`]: half-edges, boundary and non-manifold edges,
//!   degenerate polygons, vertex valences and classes, extraordinary vertices, components.
//! * [`Topology::build`] derives the Ptex faces. Quad mesh type: a quad is one face, an N-gon
//!   (N ≠ 4) N consecutive faces flagged subface, subface i being the quad
//!   (v_i, m(i,i+1), c, m(i−1,i)); adjacency follows ptex-format.md §15.2 exactly. Triangle mesh
//!   type: one face per triangle, 3 edges (§15.3). It refuses meshes whose edges cannot carry
//!   Ptex adjacency (non-manifold, inconsistently oriented) and polygons with fewer than 3
//!   distinct vertices. A polygon that repeats a vertex but keeps 3 distinct ones (a collapsed
//!   edge, `f 4 3 5 5`, or a self-touching polygon) is kept as it is — so Ptex face ids stay
//!   those of the polygon list — with no neighbour across a collapsed edge, and reported (or
//!   refused, see [`DegeneratePolicy`]).
//!
//! All of it is O(n) in the number of polygon corners (hash maps keyed by vertex pairs).

use std::collections::HashMap;
use std::fmt;

use ptex::format::{face_flags, FaceInfo, MeshType};

use super::error::list;
use super::{BadEdge, BadEdgeKind, Mesh, MeshError, MeshErrorKind};

const NONE: u32 = u32::MAX;

/// What [`Topology::build`] does with a polygon that repeats a vertex but still has 3 distinct
/// ones ([`Degeneracy::CollapsedEdge`], [`Degeneracy::RepeatedVertex`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DegeneratePolicy {
    /// Keep the polygon as it is, so Ptex face ids do not change; a collapsed edge has no
    /// neighbour. Reported in [`Topology::kept_degenerate`].
    #[default]
    Keep,
    /// Refuse the mesh.
    Reject,
}

/// Options of [`Topology::build`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopologyOptions {
    /// Quad: N-gons become subfaces. Triangle: every polygon must be a triangle, one face each.
    pub mesh_type: MeshType,
    pub degenerate: DegeneratePolicy,
}

impl Default for TopologyOptions {
    fn default() -> Self {
        Self {
            mesh_type: MeshType::Quad,
            degenerate: DegeneratePolicy::Keep,
        }
    }
}

/// The class of a vertex, as INDEX.md of the OpenSubdiv fixtures defines them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VertexKind {
    /// Referenced by no polygon.
    Unused,
    /// Manifold, its polygons form one closed fan.
    Interior,
    /// Manifold, its polygons form one open fan (it lies on the mesh border).
    Boundary,
    /// On a non-manifold edge, or its polygons form more than one fan (e.g. a bow-tie).
    NonManifold,
}

/// Counts that describe a mesh. Polygon kinds count the polygons as given (a quad with a
/// collapsed edge is a quad); edges, valences and vertex classes skip collapsed edges.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MeshStats {
    pub vertices: usize,
    pub unused_vertices: usize,
    pub polygons: usize,
    pub quads: usize,
    pub triangles: usize,
    /// Polygons with more than 4 vertices.
    pub others: usize,
    /// (N, count) for every N > 4 present, ascending.
    pub ngon_sizes: Vec<(usize, usize)>,
    /// Ptex faces of a quad-mesh file: quads + Σ N over the other polygons.
    pub ptex_faces: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges used by exactly one polygon.
    pub boundary_edges: usize,
    /// Edges used by more than two polygons.
    pub over_used_edges: usize,
    /// Edges used by exactly two polygons in the same direction.
    pub same_direction_edges: usize,
    /// Directed edges (half-edges) that occur more than once.
    pub repeated_half_edges: usize,
    /// Polygons that repeat a vertex (see [`Degeneracy`]).
    pub degenerate_polygons: usize,
    pub non_manifold_vertices: usize,
    /// Interior vertices with valence ≠ 4.
    pub extraordinary_interior: usize,
    /// Boundary vertices with valence not in {2, 3}.
    pub extraordinary_boundary: usize,
    pub max_valence: usize,
    /// Connected components (polygons sharing a vertex are connected).
    pub components: usize,
    /// Used vertices − edges + polygons.
    pub euler_characteristic: i64,
    /// Signed volume enclosed (positive: counter-clockwise seen from outside); meaningful
    /// for closed meshes only.
    pub signed_volume: f64,
}

/// How a polygon is degenerate (INDEX.md of the OpenSubdiv fixtures: "repeated vertex").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Degeneracy {
    /// A vertex repeated consecutively (`f 4 3 5 5`): the edge between the two is collapsed
    /// and skipped; at least 3 distinct vertices remain.
    CollapsedEdge,
    /// A vertex repeated, not consecutively (`f 1 2 1 3`): the polygon touches itself.
    RepeatedVertex,
    /// Fewer than 3 distinct vertices: not a surface, never usable.
    TooFewDistinct,
}

/// A polygon that repeats a vertex.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DegeneratePolygon {
    pub polygon: u32,
    /// The polygon's vertex list as given.
    pub vertices: Vec<u32>,
    pub kind: Degeneracy,
}

/// Everything known about a mesh's connectivity, whether or not it can become a Ptex mesh.
#[derive(Debug, Clone)]
pub struct MeshAnalysis {
    pub stats: MeshStats,
    /// Per vertex: number of distinct vertices it shares an edge with.
    pub valence: Vec<u32>,
    pub vertex_kind: Vec<VertexKind>,
    pub degenerate: Vec<DegeneratePolygon>,
    /// Non-manifold and inconsistently oriented edges, ordered by first use.
    pub bad_edges: Vec<BadEdge>,
    /// Where the mesh came from (copied from [`Mesh::source`]).
    pub source: Option<std::path::PathBuf>,
    he: HalfEdges,
}

/// Half-edges: one per polygon edge that is not collapsed, in polygon and edge order.
#[derive(Debug, Clone, Default)]
struct HalfEdges {
    /// Per polygon corner (flat, as `Mesh::face_vertex_indices`): the half-edge leaving that
    /// corner along the polygon, or NONE for a collapsed edge.
    of_corner: Vec<u32>,
    poly: Vec<u32>,
    /// Edge index within the polygon (as given, collapsed edges counted).
    edge: Vec<u32>,
    /// The opposite half-edge of a manifold edge, else NONE.
    twin: Vec<u32>,
}

fn key(a: u32, b: u32) -> u64 {
    ((a as u64) << 32) | b as u64
}

#[derive(Clone, Copy)]
struct EdgeUse {
    uses: u32,
    /// Uses from the smaller vertex to the larger one.
    forward: u32,
    /// Order of first use, for stable reports.
    first: u32,
}

impl MeshAnalysis {
    pub fn new(mesh: &Mesh) -> Self {
        let nverts = mesh.vertex_count();
        let npolys = mesh.polygon_count();
        let ncorners = mesh.face_vertex_indices().len();
        let mut stats = MeshStats {
            vertices: nverts,
            polygons: npolys,
            ..Default::default()
        };
        let mut ngons: HashMap<usize, usize> = HashMap::new();
        let mut degenerate = Vec::new();
        let mut he = HalfEdges {
            of_corner: vec![NONE; ncorners],
            ..Default::default()
        };
        let mut used = vec![false; nverts];
        let mut bad_vertex = vec![false; nverts];

        // Polygons and half-edges.
        for (p, poly) in mesh.polygons().enumerate() {
            let n = poly.len();
            match n {
                3 => stats.triangles += 1,
                4 => stats.quads += 1,
                _ => {
                    stats.others += 1;
                    *ngons.entry(n).or_default() += 1;
                }
            }
            stats.ptex_faces += if n == 4 { 1 } else { n };
            let base = mesh.poly_offset(p);
            let mut collapsed = false;
            for i in 0..n {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                used[a as usize] = true;
                if a == b {
                    collapsed = true;
                    continue;
                }
                he.of_corner[base + i] = he.poly.len() as u32;
                he.poly.push(p as u32);
                he.edge.push(i as u32);
            }
            let mut distinct = poly.to_vec();
            distinct.sort_unstable();
            distinct.dedup();
            let kind = match distinct.len() {
                d if d < 3 => Some(Degeneracy::TooFewDistinct),
                _ if collapsed => Some(Degeneracy::CollapsedEdge),
                d if d < n => Some(Degeneracy::RepeatedVertex),
                _ => None,
            };
            if let Some(kind) = kind {
                degenerate.push(DegeneratePolygon {
                    polygon: p as u32,
                    vertices: poly.to_vec(),
                    kind,
                });
                if distinct.len() == 1 {
                    // No edge at all: its corner cannot be part of any fan.
                    bad_vertex[poly[0] as usize] = true;
                }
            }
        }
        stats.degenerate_polygons = degenerate.len();
        let mut sizes: Vec<_> = ngons.into_iter().collect();
        sizes.sort_unstable();
        stats.ngon_sizes = sizes;

        let nhe = he.poly.len();
        let tail = |h: usize| {
            mesh.face_vertex_indices()[mesh.poly_offset(he.poly[h] as usize) + he.edge[h] as usize]
        };
        let head = |h: usize| {
            let poly = mesh.polygon(he.poly[h] as usize);
            poly[(he.edge[h] as usize + 1) % poly.len()]
        };

        // Directed and undirected edge tables.
        let mut directed: HashMap<u64, u32> = HashMap::with_capacity(nhe);
        let mut repeated: HashMap<u64, ()> = HashMap::new();
        let mut undirected: HashMap<u64, EdgeUse> = HashMap::with_capacity(nhe);
        for h in 0..nhe {
            let (a, b) = (tail(h), head(h));
            if directed.insert(key(a, b), h as u32).is_some() {
                repeated.insert(key(a, b), ());
            }
            let next = undirected.len() as u32;
            let e = undirected
                .entry(key(a.min(b), a.max(b)))
                .or_insert(EdgeUse {
                    uses: 0,
                    forward: 0,
                    first: next,
                });
            e.uses += 1;
            if a < b {
                e.forward += 1;
            }
        }
        stats.repeated_half_edges = repeated.len();
        stats.edges = undirected.len();

        // Twins, valences, bad edges.
        let mut valence = vec![0u32; nverts];
        let mut bad: Vec<(u32, u64, BadEdgeKind)> = Vec::new();
        for (&k, e) in &undirected {
            let (a, b) = ((k >> 32) as u32, k as u32);
            valence[a as usize] += 1;
            valence[b as usize] += 1;
            match (e.uses, e.forward) {
                (1, _) => stats.boundary_edges += 1,
                (2, 1) => {}
                (2, _) => bad.push((e.first, k, BadEdgeKind::SameDirection)),
                _ => bad.push((e.first, k, BadEdgeKind::OverUsed)),
            }
        }
        bad.sort_unstable_by_key(|b| b.0);
        let mut bad_index: HashMap<u64, usize> = HashMap::with_capacity(bad.len());
        let mut bad_edges: Vec<BadEdge> = Vec::with_capacity(bad.len());
        for &(_, k, kind) in &bad {
            let (a, b) = ((k >> 32) as u32, k as u32);
            bad_vertex[a as usize] = true;
            bad_vertex[b as usize] = true;
            bad_index.insert(k, bad_edges.len());
            bad_edges.push(BadEdge {
                vertices: [a, b],
                polygons: Vec::new(),
                kind,
                lines: Vec::new(),
            });
            match kind {
                BadEdgeKind::OverUsed => stats.over_used_edges += 1,
                BadEdgeKind::SameDirection => stats.same_direction_edges += 1,
            }
        }
        he.twin = vec![NONE; nhe];
        for h in 0..nhe {
            let (a, b) = (tail(h), head(h));
            if let Some(&i) = bad_index.get(&key(a.min(b), a.max(b))) {
                bad_edges[i].polygons.push(he.poly[h]);
            } else if let Some(&t) = directed.get(&key(b, a)) {
                he.twin[h] = t;
            }
        }
        stats.max_valence = valence.iter().copied().max().unwrap_or(0) as usize;

        // Vertex classes: walk the fan of outgoing half-edges around each vertex.
        // succ(h) = twin(prev(h)): the next outgoing half-edge around tail(h); h has a
        // predecessor iff twin(h) exists.
        let mut prev = vec![NONE; nhe];
        for (p, poly) in mesh.polygons().enumerate() {
            let base = mesh.poly_offset(p);
            let hs: Vec<u32> = (0..poly.len())
                .map(|i| he.of_corner[base + i])
                .filter(|&h| h != NONE)
                .collect();
            for (j, &h) in hs.iter().enumerate() {
                prev[h as usize] = hs[(j + hs.len() - 1) % hs.len()];
            }
        }
        let mut out_start = vec![0usize; nverts + 1];
        for h in 0..nhe {
            out_start[tail(h) as usize + 1] += 1;
        }
        for v in 0..nverts {
            out_start[v + 1] += out_start[v];
        }
        let mut fill = out_start.clone();
        let mut out = vec![0u32; nhe];
        for h in 0..nhe {
            let v = tail(h) as usize;
            out[fill[v]] = h as u32;
            fill[v] += 1;
        }
        let mut visited = vec![false; nhe];
        let mut vertex_kind = vec![VertexKind::Unused; nverts];
        for v in 0..nverts {
            let hs = &out[out_start[v]..out_start[v + 1]];
            vertex_kind[v] = if !used[v] {
                VertexKind::Unused
            } else if bad_vertex[v] || hs.is_empty() {
                VertexKind::NonManifold
            } else {
                let starts: Vec<u32> = hs
                    .iter()
                    .copied()
                    .filter(|&h| he.twin[h as usize] == NONE)
                    .collect();
                if starts.len() > 1 {
                    VertexKind::NonManifold
                } else {
                    let mut h = starts.first().copied().unwrap_or(hs[0]);
                    let mut count = 0;
                    while h != NONE && !visited[h as usize] {
                        visited[h as usize] = true;
                        count += 1;
                        let p = prev[h as usize];
                        h = if p == NONE { NONE } else { he.twin[p as usize] };
                    }
                    match (count == hs.len(), starts.is_empty()) {
                        (false, _) => VertexKind::NonManifold,
                        (true, true) => VertexKind::Interior,
                        (true, false) => VertexKind::Boundary,
                    }
                }
            };
            match vertex_kind[v] {
                VertexKind::Unused => stats.unused_vertices += 1,
                VertexKind::NonManifold => stats.non_manifold_vertices += 1,
                VertexKind::Interior if valence[v] != 4 => stats.extraordinary_interior += 1,
                VertexKind::Boundary if !(2..=3).contains(&valence[v]) => {
                    stats.extraordinary_boundary += 1
                }
                _ => {}
            }
        }

        // Components: union-find over vertices joined by polygons.
        let mut parent: Vec<u32> = (0..nverts as u32).collect();
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                let up = parent[parent[x as usize] as usize];
                parent[x as usize] = up;
                x = up;
            }
            x
        }
        for poly in mesh.polygons() {
            let r0 = find(&mut parent, poly[0]);
            for &v in &poly[1..] {
                let r = find(&mut parent, v);
                if r != r0 {
                    parent[r as usize] = r0;
                }
            }
        }
        stats.components = (0..nverts as u32)
            .filter(|&v| used[v as usize] && find(&mut parent, v) == v)
            .count();
        stats.euler_characteristic =
            (nverts - stats.unused_vertices) as i64 - stats.edges as i64 + npolys as i64;
        stats.signed_volume = mesh
            .polygons()
            .map(|poly| {
                let p0 = pos(mesh, poly[0]);
                (1..poly.len() - 1)
                    .map(|i| {
                        let (a, b) = (pos(mesh, poly[i]), pos(mesh, poly[i + 1]));
                        p0[0] * (a[1] * b[2] - a[2] * b[1])
                            + p0[1] * (a[2] * b[0] - a[0] * b[2])
                            + p0[2] * (a[0] * b[1] - a[1] * b[0])
                    })
                    .sum::<f64>()
            })
            .sum::<f64>()
            / 6.0;

        Self {
            stats,
            valence,
            vertex_kind,
            degenerate,
            bad_edges,
            source: mesh.source.clone(),
            he,
        }
    }

    /// True when [`Topology::build`] would accept the mesh with `policy` (for the quad mesh
    /// type; the triangle type also needs every polygon to be a triangle).
    pub fn is_ptex_ready(&self, policy: DegeneratePolicy) -> bool {
        self.refusal(policy).is_none()
    }

    /// The error [`Topology::build`] refuses the mesh with, if any.
    fn refusal(&self, policy: DegeneratePolicy) -> Option<MeshErrorKind> {
        if !self.bad_edges.is_empty() {
            let mut edges = self.bad_edges.clone();
            // An OBJ's polygons are its `f` lines: name them too (read again, on this error
            // path only).
            if let Some(lines) = self.source.as_deref().and_then(crate::obj::face_lines) {
                for e in &mut edges {
                    e.lines = e
                        .polygons
                        .iter()
                        .map(|&p| lines.get(p as usize).copied().unwrap_or(0))
                        .collect();
                }
            }
            return Some(MeshErrorKind::NonManifoldEdges(edges));
        }
        let unrepairable: Vec<_> = self
            .degenerate
            .iter()
            .filter(|d| d.kind == Degeneracy::TooFewDistinct)
            .collect();
        if let Some(d) = unrepairable.first() {
            return Some(MeshErrorKind::Degenerate {
                polygon: d.polygon as usize,
                vertices: d.vertices.clone(),
                others: unrepairable.len() - 1,
            });
        }
        if policy == DegeneratePolicy::Reject {
            if let Some(d) = self.degenerate.first() {
                return Some(MeshErrorKind::RepeatedVertex {
                    polygon: d.polygon as usize,
                    vertices: d.vertices.clone(),
                    others: self.degenerate.len() - 1,
                });
            }
        }
        None
    }
}

/// One Ptex face derived from the mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct PtexFace {
    /// The polygon it comes from.
    pub polygon: u32,
    /// Which subface of that polygon, for the N subfaces of an N-gon in a quad mesh.
    pub subface: Option<u32>,
    /// 3-D positions of the uv corners (0,0), (1,0), (1,1), (0,1). A triangle-mesh face has
    /// its corners (0,0), (1,0), (0,1) in the first three entries; the fourth repeats the third.
    pub corners: [[f32; 3]; 4],
    /// Adjacency (`adjfaces`, `adjedges`) and the subface flag; `res` is left 0 for the
    /// caller to set.
    pub info: FaceInfo,
}

/// The Ptex faces of a mesh with their adjacency.
#[derive(Debug, Clone)]
pub struct Topology {
    pub mesh_type: MeshType,
    pub faces: Vec<PtexFace>,
    /// Per polygon: its first Ptex face id (the others follow consecutively).
    pub poly_first_ptex_face: Vec<u32>,
    pub analysis: MeshAnalysis,
}

impl Topology {
    /// Derives the Ptex faces and their adjacency. Errors (with the mesh's source path) name
    /// the polygons and vertices that make the mesh unusable.
    pub fn build(mesh: &Mesh, options: &TopologyOptions) -> Result<Self, MeshError> {
        let analysis = MeshAnalysis::new(mesh);
        let err = |kind: MeshErrorKind| MeshError::from(kind).with_path(mesh.source.as_deref());
        if let Some(kind) = analysis.refusal(options.degenerate) {
            return Err(err(kind));
        }
        let (faces, poly_first_ptex_face) = match options.mesh_type {
            MeshType::Quad => quad_faces(mesh, &analysis.he),
            MeshType::Triangle => triangle_faces(mesh, &analysis.he),
        }
        .map_err(err)?;
        Ok(Self {
            mesh_type: options.mesh_type,
            faces,
            poly_first_ptex_face,
            analysis,
        })
    }

    /// [`Topology::build`] with the quad mesh type (N-gons become subfaces).
    pub fn quad(mesh: &Mesh) -> Result<Self, MeshError> {
        Self::build(mesh, &TopologyOptions::default())
    }

    /// [`Topology::build`] with the triangle mesh type (every polygon must be a triangle).
    pub fn triangle(mesh: &Mesh) -> Result<Self, MeshError> {
        Self::build(
            mesh,
            &TopologyOptions {
                mesh_type: MeshType::Triangle,
                ..Default::default()
            },
        )
    }

    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// The face info records in face id order (res 0), ready to compare or to complete.
    pub fn face_infos(&self) -> Vec<FaceInfo> {
        self.faces.iter().map(|f| f.info).collect()
    }

    /// Degenerate polygons that were kept as they are ([`DegeneratePolicy::Keep`]).
    pub fn kept_degenerate(&self) -> &[DegeneratePolygon] {
        &self.analysis.degenerate
    }
}

type Faces = (Vec<PtexFace>, Vec<u32>);

fn pos(mesh: &Mesh, v: u32) -> [f64; 3] {
    mesh.positions()[v as usize].map(f64::from)
}

fn f32x3(p: [f64; 3]) -> [f32; 3] {
    p.map(|c| c as f32)
}

fn mid(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        (a[0] + b[0]) * 0.5,
        (a[1] + b[1]) * 0.5,
        (a[2] + b[2]) * 0.5,
    ]
}

fn face_ids(mesh: &Mesh, quad: bool) -> Result<Vec<u32>, MeshErrorKind> {
    let mut first = Vec::with_capacity(mesh.polygon_count());
    let mut next: u64 = 0;
    for poly in mesh.polygons() {
        first.push(next as u32);
        next += if quad && poly.len() != 4 {
            poly.len() as u64
        } else {
            1
        };
        if next > i32::MAX as u64 {
            return Err(MeshErrorKind::TooLarge {
                what: "Ptex face count",
                count: next,
            });
        }
    }
    Ok(first)
}

fn quad_faces(mesh: &Mesh, he: &HalfEdges) -> Result<Faces, MeshErrorKind> {
    let first = face_ids(mesh, true)?;
    let total = mesh
        .polygons()
        .map(|p| if p.len() == 4 { 1 } else { p.len() })
        .sum();
    let mut faces = Vec::with_capacity(total);

    // The neighbour across edge `e` of polygon `p`: (polygon, its edge) or None.
    let across = |p: usize, e: usize| -> Option<(usize, usize)> {
        let h = he.of_corner[mesh.poly_offset(p) + e];
        if h == NONE || he.twin[h as usize] == NONE {
            return None;
        }
        let t = he.twin[h as usize] as usize;
        Some((he.poly[t] as usize, he.edge[t] as usize))
    };
    // What an edge records when polygon h, edge k, lies across it (ptex-format.md §15.2):
    // a quad is itself at edge k; of an M-gon's two subfaces along edge k, the one on the
    // first half of our edge (in our direction) is sub[(k+1) % M] with its edge 3, the one on
    // the second half sub[k] with its edge 0. A quad edge records the first half's.
    let neighbour = |h: usize, k: usize, first_half: bool| -> (i32, usize) {
        match mesh.polygon(h).len() {
            4 => (first[h] as i32, k),
            m if first_half => (first[h] as i32 + ((k + 1) % m) as i32, 3),
            _ => (first[h] as i32 + k as i32, 0),
        }
    };

    for (p, poly) in mesh.polygons().enumerate() {
        let n = poly.len();
        if n == 4 {
            let mut info = FaceInfo::default();
            for e in 0..4 {
                if let Some((h, k)) = across(p, e) {
                    let (g, ge) = neighbour(h, k, true);
                    info.set_adj(e, g, ge);
                }
            }
            let corners = [0, 1, 2, 3].map(|i| mesh.positions()[poly[i] as usize]);
            faces.push(PtexFace {
                polygon: p as u32,
                subface: None,
                corners,
                info,
            });
            continue;
        }
        let c = {
            let mut s = [0.0f64; 3];
            for &v in poly {
                let q = pos(mesh, v);
                for k in 0..3 {
                    s[k] += q[k];
                }
            }
            s.map(|x| x / n as f64)
        };
        let f0 = first[p] as i32;
        for i in 0..n {
            let sub = |j: usize| f0 + (j % n) as i32;
            let mut info = FaceInfo {
                flags: face_flags::SUBFACE,
                ..Default::default()
            };
            // Edge 0: first half of parent edge i.
            if let Some((h, k)) = across(p, i) {
                let (g, ge) = neighbour(h, k, true);
                info.set_adj(0, g, ge);
            }
            // Edges 1 and 2: the neighbouring subfaces of the same polygon.
            info.set_adj(1, sub(i + 1), 2);
            info.set_adj(2, sub(i + n - 1), 1);
            // Edge 3: second half of parent edge i − 1.
            if let Some((h, k)) = across(p, (i + n - 1) % n) {
                let (g, ge) = neighbour(h, k, false);
                info.set_adj(3, g, ge);
            }
            let vi = pos(mesh, poly[i]);
            let corners = [
                vi,
                mid(vi, pos(mesh, poly[(i + 1) % n])),
                c,
                mid(pos(mesh, poly[(i + n - 1) % n]), vi),
            ]
            .map(f32x3);
            faces.push(PtexFace {
                polygon: p as u32,
                subface: Some(i as u32),
                corners,
                info,
            });
        }
    }
    Ok((faces, first))
}

fn triangle_faces(mesh: &Mesh, he: &HalfEdges) -> Result<Faces, MeshErrorKind> {
    if let Some((polygon, p)) = mesh.polygons().enumerate().find(|(_, p)| p.len() != 3) {
        return Err(MeshErrorKind::NotATriangle {
            polygon,
            count: p.len(),
        });
    }
    let first = face_ids(mesh, false)?;
    let mut faces = Vec::with_capacity(mesh.polygon_count());
    for (p, poly) in mesh.polygons().enumerate() {
        let mut info = FaceInfo::default();
        for e in 0..3 {
            let h = he.of_corner[mesh.poly_offset(p) + e];
            if h != NONE && he.twin[h as usize] != NONE {
                let t = he.twin[h as usize] as usize;
                info.set_adj(e, he.poly[t] as i32, he.edge[t] as usize);
            }
        }
        let q = |i: usize| mesh.positions()[poly[i] as usize];
        faces.push(PtexFace {
            polygon: p as u32,
            subface: None,
            corners: [q(0), q(1), q(2), q(2)],
            info,
        });
    }
    Ok((faces, first))
}

/// `1 quad`, `2 quads`.
fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

impl fmt::Display for MeshStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "  vertices      {} ({} unused)",
            self.vertices, self.unused_vertices
        )?;
        write!(
            f,
            "  polygons      {}: {}, {}, {} other",
            self.polygons,
            plural(self.quads, "quad", "quads"),
            plural(self.triangles, "triangle", "triangles"),
            self.others
        )?;
        if !self.ngon_sizes.is_empty() {
            let sizes: Vec<String> = self
                .ngon_sizes
                .iter()
                .map(|(n, c)| format!("{n}-gon ×{c}"))
                .collect();
            write!(f, " ({})", sizes.join(", "))?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "  Ptex faces    {} (quad mesh; an N-gon, N ≠ 4, is N subfaces)",
            self.ptex_faces
        )?;
        writeln!(
            f,
            "  edges         {}, {} on the boundary",
            self.edges, self.boundary_edges
        )?;
        write!(
            f,
            "  components    {} (Euler characteristic {})",
            self.components, self.euler_characteristic
        )?;
        if self.boundary_edges == 0 && self.polygons > 0 {
            write!(f, "; closed, signed volume {:+.6}", self.signed_volume)?;
        }
        writeln!(f)?;
        write!(
            f,
            "  valence       max {}; extraordinary vertices: {} interior (valence ≠ 4), {} boundary (valence ∉ {{2, 3}})",
            self.max_valence, self.extraordinary_interior, self.extraordinary_boundary
        )
    }
}

impl fmt::Display for MeshAnalysis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.source {
            writeln!(f, "{}", p.display())?;
        }
        writeln!(f, "{}", self.stats)?;
        let nm: Vec<usize> = (0..self.vertex_kind.len())
            .filter(|&v| self.vertex_kind[v] == VertexKind::NonManifold)
            .collect();
        if self.bad_edges.is_empty() && self.degenerate.is_empty() && nm.is_empty() {
            return write!(f, "  problems      none");
        }
        write!(f, "  problems")?;
        let mut first = true;
        let mut line = |f: &mut fmt::Formatter<'_>, s: String| {
            let r = if first {
                write!(f, "      {s}")
            } else {
                write!(f, "\n                {s}")
            };
            first = false;
            r
        };
        if !self.bad_edges.is_empty() {
            line(
                f,
                format!(
                    "{} ({} used by > 2 polygons, {} inconsistently oriented): cannot become Ptex",
                    plural(
                        self.bad_edges.len(),
                        "non-manifold edge",
                        "non-manifold edges"
                    ),
                    self.stats.over_used_edges,
                    self.stats.same_direction_edges
                ),
            )?;
            for e in self.bad_edges.iter().take(3) {
                line(f, format!("  {e}"))?;
            }
        }
        for (kind, what) in [
            (
                Degeneracy::TooFewDistinct,
                "with fewer than 3 distinct vertices (unusable)",
            ),
            (
                Degeneracy::CollapsedEdge,
                "with a collapsed edge (kept; no neighbour across it)",
            ),
            (
                Degeneracy::RepeatedVertex,
                "touching themselves at a repeated vertex (kept)",
            ),
        ] {
            let ps: Vec<u32> = self
                .degenerate
                .iter()
                .filter(|d| d.kind == kind)
                .map(|d| d.polygon)
                .collect();
            if !ps.is_empty() {
                let n = plural(ps.len(), "polygon", "polygons");
                line(f, format!("{n} {what}: {}", list(&ps, 8)))?;
            }
        }
        if !nm.is_empty() {
            line(
                f,
                format!(
                    "{}: {}",
                    plural(nm.len(), "non-manifold vertex", "non-manifold vertices"),
                    list(&nm, 8)
                ),
            )?;
        }
        Ok(())
    }
}

impl fmt::Display for Topology {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.analysis)?;
        let subfaces = self.faces.iter().filter(|x| x.info.is_subface()).count();
        write!(
            f,
            "\n  derived       {} Ptex faces, {} mesh type, {subfaces} subfaces",
            self.faces.len(),
            self.mesh_type.name()
        )
    }
}
