//! The one error type of the mesh stage: what went wrong, with the file, polygon and vertex
//! indices (0-based) that it concerns.

use std::fmt;
use std::path::PathBuf;

/// An error of the mesh stage. Displays as `path: what` when the mesh came from a file.
#[derive(Debug)]
pub struct MeshError {
    /// The file the mesh came from, where known.
    pub path: Option<PathBuf>,
    pub kind: MeshErrorKind,
}

impl MeshError {
    /// Attaches `path` unless one is already set.
    pub fn with_path(mut self, path: Option<&std::path::Path>) -> Self {
        if self.path.is_none() {
            self.path = path.map(|p| p.to_path_buf());
        }
        self
    }
}

impl From<MeshErrorKind> for MeshError {
    fn from(kind: MeshErrorKind) -> Self {
        Self { path: None, kind }
    }
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.path {
            Some(p) => write!(f, "{}: {}", p.display(), self.kind),
            None => write!(f, "{}", self.kind),
        }
    }
}

impl std::error::Error for MeshError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        std::error::Error::source(&self.kind)
    }
}

/// Why an edge cannot carry Ptex adjacency.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BadEdgeKind {
    /// Used by more than two polygons.
    OverUsed,
    /// Used by exactly two polygons in the same direction: the two are not consistently oriented.
    SameDirection,
}

/// A non-manifold edge: its two vertices and every polygon that uses it (in polygon order,
/// once per use).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BadEdge {
    pub vertices: [u32; 2],
    pub polygons: Vec<u32>,
    pub kind: BadEdgeKind,
    /// The 1-based OBJ line of each of `polygons` (its `f` line), where the mesh is an OBJ
    /// file; empty otherwise.
    pub lines: Vec<usize>,
}

impl BadEdge {
    /// The polygons, each with its OBJ line where known.
    fn polygons_shown(&self) -> Vec<String> {
        self.polygons
            .iter()
            .enumerate()
            .map(|(i, p)| match self.lines.get(i) {
                Some(&l) if l > 0 => format!("{p} (line {l})"),
                _ => p.to_string(),
            })
            .collect()
    }
}

impl fmt::Display for BadEdge {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [a, b] = self.vertices;
        match self.kind {
            BadEdgeKind::OverUsed => write!(
                f,
                "edge {a}–{b} is used by {} polygons ({})",
                self.polygons.len(),
                list(&self.polygons_shown(), 8)
            ),
            BadEdgeKind::SameDirection => write!(
                f,
                "edge {a}–{b} is used in the same direction by polygons {} (inconsistent orientation)",
                list(&self.polygons_shown(), 8)
            ),
        }
    }
}

/// `a, b, c, … (N in all)` with at most `max` items shown.
pub(crate) fn list<T: fmt::Display>(items: &[T], max: usize) -> String {
    let mut s = String::new();
    for (i, x) in items.iter().take(max).enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        s.push_str(&x.to_string());
    }
    if items.len() > max {
        s.push_str(&format!(", … ({} in all)", items.len()));
    }
    s
}

fn bad_edges(edges: &[BadEdge]) -> String {
    let over = edges
        .iter()
        .filter(|e| e.kind == BadEdgeKind::OverUsed)
        .count();
    let same = edges.len() - over;
    let mut s = format!(
        "{} non-manifold edge{} ({over} used by more than 2 polygons, {same} used twice in the \
         same direction); Ptex adjacency needs every edge shared by at most 2 consistently \
         oriented polygons: ",
        edges.len(),
        if edges.len() == 1 { "" } else { "s" }
    );
    for (i, e) in edges.iter().take(3).enumerate() {
        if i > 0 {
            s.push_str("; ");
        }
        s.push_str(&e.to_string());
    }
    if edges.len() > 3 {
        s.push_str(&format!("; and {} more", edges.len() - 3));
    }
    s
}

/// What went wrong. Indices are 0-based.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshErrorKind {
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    #[error("unknown mesh format (expected .obj, .gltf or .glb)")]
    UnknownFormat,
    /// A Ptex file named where a mesh goes.
    #[error(
        "is a Ptex texture, not a mesh (.obj, .gltf or .glb): give it as --ptex, or alone \
         where its mesh meta keys stand in for the mesh"
    )]
    PtexNotMesh,
    #[error("OBJ: {0}")]
    Obj(#[source] tobj::LoadError),
    #[error("OBJ: the parser failed on malformed input")]
    ObjParserFailed,
    #[error("OBJ: {0}")]
    ObjContent(String),
    /// A statement of an OBJ file that cannot be right; `line` is 1-based, as editors count.
    #[error("OBJ line {line}: {msg}")]
    ObjLine { line: usize, msg: String },
    /// An MTL file's content (the error's path is the MTL file).
    #[error("MTL: {0}")]
    Mtl(String),
    /// 1-based line of an MTL file (the error's path is the MTL file).
    #[error("MTL line {line}: {msg}")]
    MtlLine { line: usize, msg: String },
    /// A file that parsed but holds no polygon at all (text that is not a mesh, say).
    #[error("the file has no polygons (no OBJ `f` line, no glTF triangle)")]
    NoPolygons,
    #[error("glTF: {0}")]
    Gltf(#[source] ::gltf::Error),
    #[error("glTF: {0}")]
    GltfContent(String),
    #[error("mesh meta data: {0}")]
    Meta(String),
    #[error("{what} {count} is over the Ptex limit of 2^31 - 1")]
    TooLarge { what: &'static str, count: u64 },
    #[error("vertex {vertex}: position {position:?} is not finite")]
    NonFinitePosition { vertex: usize, position: [f32; 3] },
    #[error("polygon {polygon} has {count} vertices; a polygon needs at least 3")]
    TooFewVertices { polygon: usize, count: usize },
    #[error("the polygon vertex counts sum to {counted} but {given} vertex indices are given")]
    IndexCountMismatch { counted: u64, given: u64 },
    #[error("polygon {polygon}, corner {corner}: vertex index {vertex} is out of range ({vertex_count} vertices)")]
    VertexOutOfRange {
        polygon: usize,
        corner: usize,
        vertex: i64,
        vertex_count: usize,
    },
    #[error("polygon {polygon} (vertices {}) has fewer than 3 distinct vertices{}",
        list(vertices, 16), others_note(*others))]
    Degenerate {
        polygon: usize,
        vertices: Vec<u32>,
        others: usize,
    },
    #[error("polygon {polygon} (vertices {}) repeats a vertex{}", list(vertices, 16), others_note(*others))]
    RepeatedVertex {
        polygon: usize,
        vertices: Vec<u32>,
        others: usize,
    },
    #[error("{}", bad_edges(.0))]
    NonManifoldEdges(Vec<BadEdge>),
    #[error(
        "polygon {polygon} has {count} vertices; a triangle-mesh Ptex file needs triangles only"
    )]
    NotATriangle { polygon: usize, count: usize },
}

fn others_note(others: usize) -> String {
    match others {
        0 => String::new(),
        n => format!(
            " (and {n} more such polygon{})",
            if n == 1 { "" } else { "s" }
        ),
    }
}
