//! ptexpack-mesh: the pipeline stage **mesh → topology** (DESIGN.md §2, §3), the geometry
//! input beside the texels of `ptex`, which is all it depends on: mesh input (OBJ, glTF, the
//! Ptex standard meta data keys) and topology — polygons → Ptex faces (an N-gon, N ≠ 4,
//! becomes N subfaces), half-edge adjacency, boundary / non-manifold / valence information.
//!
//! * [`Mesh`]: a validated polygon mesh (positions + per-polygon vertex lists).
//! * [`obj`], [`gltf`]: file loaders producing a [`Mesh`]; [`Mesh::from_ptex_meta`] rebuilds one
//!   from a .ptx file's `PtexFaceVertCounts` / `PtexFaceVertIndices` / `PtexVertPositions`.
//! * The [`topology`] module: [`MeshAnalysis`] (statistics and problems of any mesh, for
//!   `ptexpack info`) and [`Topology`] (the Ptex face records with their
//!   [`FaceInfo`](ptex::format::FaceInfo) adjacency).
//! * [`asset`]: the one checked loader of an asset — a mesh with its .ptx or per-face images,
//!   the mesh from the .ptx's meta keys when none is given, its Ptex faces checked against the
//!   texels' — used by the converter, the reference, the verifier and `ptexpack check`.
//! * [`check`]: a mesh's Ptex faces compared with a .ptx file's, and the hints for a mismatch.
//! * [`faces`]: per-face images (a directory of PNG/EXR, one per face), the read side.
//! * [`paths`]: the rule every command of the workspace checks before any work — no output
//!   is, or is inside, one of its inputs or another of its outputs (here, beside the inputs it
//!   guards, so the converter and the verifier share it).
//!
//! Vertex and polygon indices in this module and in its error messages are 0-based.

pub mod asset;
pub mod check;
mod error;
pub mod faces;
pub mod gltf;
pub mod obj;
pub mod paths;
pub mod quads;
pub mod topology;

use std::path::{Path, PathBuf};

use ptex::format::{MeshType, MetaEntry, MetaValue};

pub use asset::{load_asset, Asset, AssetError, MeshSource};
pub use error::{BadEdge, BadEdgeKind, MeshError, MeshErrorKind};
pub use topology::{
    Degeneracy, DegeneratePolicy, DegeneratePolygon, MeshAnalysis, MeshStats, PtexFace, Topology,
    TopologyOptions, VertexKind,
};

/// How a texture lookup outside [0, 1] wraps (glTF sampler modes; OBJ `-clamp on` is
/// [`Wrap::Clamp`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrap {
    Repeat,
    Clamp,
    Mirror,
}

/// Where a texture's image is.
#[derive(Debug, Clone, PartialEq)]
pub enum ImageSource {
    File(PathBuf),
    /// Embedded in the model (a GLB buffer view or a data URI); `what` names it in errors.
    Bytes {
        data: Vec<u8>,
        what: String,
    },
}

/// A colour texture of a material: always sRGB-encoded (glTF base colour; OBJ `map_Kd` by
/// convention).
#[derive(Debug, Clone, PartialEq)]
pub struct TextureRef {
    pub image: ImageSource,
    /// u (s) and v (t) wrap modes.
    pub wrap: [Wrap; 2],
    /// The texture coordinate set it is read with (glTF `texCoord`; OBJ: 0).
    pub tex_coord: u32,
}

/// A material as far as baking goes: its name (for errors) and its colour texture.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    pub base_color: Option<TextureRef>,
}

/// A mesh with its materials, for `bake`: [`Mesh::polygon_material`] indexes `materials`.
#[derive(Debug, Clone)]
pub struct TexturedMesh {
    pub mesh: Mesh,
    pub materials: Vec<Material>,
    /// True for OBJ (`vt` v = 0 is the image's bottom row), false for glTF (v = 0 is the top).
    pub v_up: bool,
}

/// Loads a mesh with its per-corner texture coordinates and its materials' colour textures
/// (OBJ: the `mtllib` files' `map_Kd`; glTF: `baseColorTexture`).
pub fn load_textured(path: &Path) -> Result<TexturedMesh, MeshError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let t = match ext.as_deref() {
        Some("obj") => obj::load_obj_textured(path)?,
        Some("gltf" | "glb") => {
            let i = gltf::load_gltf(path, &gltf::GltfOptions::default())?;
            // Baking through untransformed coordinates would put the texture in the wrong place.
            if i.extensions_used
                .iter()
                .any(|e| e == "KHR_texture_transform")
            {
                return Err(MeshError::from(MeshErrorKind::GltfContent(
                    "uses KHR_texture_transform, which bake does not apply".into(),
                ))
                .with_path(Some(path)));
            }
            TexturedMesh {
                mesh: i.mesh,
                materials: i.materials,
                v_up: false,
            }
        }
        _ => return Err(unknown_format(path)),
    };
    if t.mesh.polygon_count() == 0 {
        return Err(MeshError::from(MeshErrorKind::NoPolygons).with_path(Some(path)));
    }
    Ok(t)
}

/// [`load`] for a Ptex file of `mesh_type`: a glTF mesh (always triangles) bound for a quad
/// mesh goes through quad recovery ([`quads::recover`]) first, so that the quads an asset was
/// authored with become Ptex faces again and only unpaired triangles become subfaces. OBJ
/// polygons are taken as given.
pub fn load_for(path: &Path, mesh_type: MeshType) -> Result<Mesh, MeshError> {
    let mesh = load(path)?;
    if mesh_type == MeshType::Quad && is_gltf(path) {
        return Ok(quads::recover(&mesh, &quads::RecoverOptions::default()).mesh);
    }
    Ok(mesh)
}

/// The error for a file [`load`] does not take: a Ptex file (by name or by its magic number)
/// says so, anything else is an unknown format.
fn unknown_format(path: &Path) -> MeshError {
    let kind = if is_ptex_file(path) {
        MeshErrorKind::PtexNotMesh
    } else {
        MeshErrorKind::UnknownFormat
    };
    MeshError::from(kind).with_path(Some(path))
}

/// True for a `.ptx` name, or a file that starts with the Ptex magic number.
pub fn is_ptex_file(path: &Path) -> bool {
    let by_name = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("ptx"));
    by_name || {
        use std::io::Read;
        let mut magic = [0u8; 4];
        std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut magic))
            .is_ok_and(|()| u32::from_le_bytes(magic) == ptex::format::MAGIC)
    }
}

/// True for a name [`load`] takes: `.obj`, `.gltf`, `.glb` (any case).
pub fn is_mesh(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
        ["obj", "gltf", "glb"]
            .iter()
            .any(|x| e.eq_ignore_ascii_case(x))
    })
}

/// True for a `.gltf` / `.glb` name.
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// Loads a mesh by its extension: `.obj` (n-gons kept), `.gltf` / `.glb` (triangles, node
/// transforms applied, coincident vertices welded).
pub fn load(path: &Path) -> Result<Mesh, MeshError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let mesh = match ext.as_deref() {
        Some("obj") => obj::load_obj(path),
        Some("gltf" | "glb") => {
            gltf::load_gltf(path, &gltf::GltfOptions::default()).map(|i| i.mesh)
        }
        _ => Err(unknown_format(path)),
    }?;
    // A file named as a mesh that holds none is its own error, not "0 Ptex faces" later.
    if mesh.polygon_count() == 0 {
        return Err(MeshError::from(MeshErrorKind::NoPolygons).with_path(Some(path)));
    }
    Ok(mesh)
}

/// A polygon mesh: vertex positions and polygons as vertex index lists, in input order.
///
/// Invariants (checked by every constructor): every polygon has at least 3 vertex references,
/// every index is in range, every position is finite, and the counts fit the Ptex limits
/// (polygon and vertex counts < 2^31).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    positions: Vec<[f32; 3]>,
    face_vertex_counts: Vec<u32>,
    face_vertex_indices: Vec<u32>,
    /// `poly_offsets[p]..poly_offsets[p + 1]` is polygon p in `face_vertex_indices`.
    poly_offsets: Vec<usize>,
    /// Where the mesh came from; error messages of later stages name it.
    pub source: Option<PathBuf>,
    /// Texture coordinates per polygon corner (parallel to `face_vertex_indices`), as the file
    /// gives them (OBJ: v up; glTF: v down), `None` for a corner without one; empty when the
    /// file has none at all. Only `bake` and quad recovery read them.
    corner_uvs: Vec<Option<[f32; 2]>>,
    /// Material index per polygon (into the loader's material list), or empty: no materials.
    polygon_materials: Vec<u32>,
}

/// Ptex face ids are i32; keep every count below that.
const MAX_COUNT: usize = i32::MAX as usize;

impl Mesh {
    /// Builds a mesh from positions, per-polygon vertex counts and the flat vertex index list.
    pub fn new(
        positions: Vec<[f32; 3]>,
        face_vertex_counts: Vec<u32>,
        face_vertex_indices: Vec<u32>,
    ) -> Result<Self, MeshError> {
        if positions.len() > MAX_COUNT {
            return Err(MeshErrorKind::TooLarge {
                what: "vertex count",
                count: positions.len() as u64,
            }
            .into());
        }
        if face_vertex_counts.len() > MAX_COUNT {
            return Err(MeshErrorKind::TooLarge {
                what: "polygon count",
                count: face_vertex_counts.len() as u64,
            }
            .into());
        }
        // Half-edge ids are u32 with u32::MAX as "none".
        if face_vertex_indices.len() >= u32::MAX as usize {
            return Err(MeshErrorKind::TooLarge {
                what: "vertex index count",
                count: face_vertex_indices.len() as u64,
            }
            .into());
        }
        for (vertex, p) in positions.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(MeshErrorKind::NonFinitePosition {
                    vertex,
                    position: *p,
                }
                .into());
            }
        }
        let mut poly_offsets = Vec::with_capacity(face_vertex_counts.len() + 1);
        let mut sum: usize = 0;
        poly_offsets.push(0);
        for (polygon, &count) in face_vertex_counts.iter().enumerate() {
            if count < 3 {
                return Err(MeshErrorKind::TooFewVertices {
                    polygon,
                    count: count as usize,
                }
                .into());
            }
            sum = sum.saturating_add(count as usize);
            if sum > face_vertex_indices.len() {
                break;
            }
            poly_offsets.push(sum);
        }
        if sum != face_vertex_indices.len() {
            return Err(MeshErrorKind::IndexCountMismatch {
                counted: sum as u64,
                given: face_vertex_indices.len() as u64,
            }
            .into());
        }
        let nverts = positions.len();
        for (polygon, w) in poly_offsets.windows(2).enumerate() {
            for (corner, &vertex) in face_vertex_indices[w[0]..w[1]].iter().enumerate() {
                if vertex as usize >= nverts {
                    return Err(MeshErrorKind::VertexOutOfRange {
                        polygon,
                        corner,
                        vertex: vertex as i64,
                        vertex_count: nverts,
                    }
                    .into());
                }
            }
        }
        Ok(Self {
            positions,
            face_vertex_counts,
            face_vertex_indices,
            poly_offsets,
            source: None,
            corner_uvs: Vec::new(),
            polygon_materials: Vec::new(),
        })
    }

    /// Attaches per-corner texture coordinates (one per entry of
    /// [`Mesh::face_vertex_indices`], `None` where a corner has none; non-finite values are
    /// refused).
    pub fn with_corner_uvs(mut self, uvs: Vec<Option<[f32; 2]>>) -> Result<Self, MeshError> {
        if uvs.len() != self.face_vertex_indices.len() {
            return Err(MeshErrorKind::IndexCountMismatch {
                counted: uvs.len() as u64,
                given: self.face_vertex_indices.len() as u64,
            }
            .into());
        }
        if let Some(corner) = uvs
            .iter()
            .position(|uv| uv.is_some_and(|t| !t.iter().all(|c| c.is_finite())))
        {
            let polygon = self.poly_offsets.partition_point(|&o| o <= corner) - 1;
            return Err(MeshErrorKind::Meta(format!(
                "polygon {polygon}, corner {}: texture coordinate {:?} is not finite",
                corner - self.poly_offsets[polygon],
                uvs[corner].unwrap_or_default()
            ))
            .into());
        }
        self.corner_uvs = if uvs.iter().all(Option::is_none) {
            Vec::new()
        } else {
            uvs
        };
        Ok(self)
    }

    /// Attaches one material index per polygon.
    pub fn with_polygon_materials(mut self, materials: Vec<u32>) -> Result<Self, MeshError> {
        if materials.len() != self.polygon_count() {
            return Err(MeshErrorKind::IndexCountMismatch {
                counted: materials.len() as u64,
                given: self.polygon_count() as u64,
            }
            .into());
        }
        self.polygon_materials = materials;
        Ok(self)
    }

    /// True when some corner has a texture coordinate.
    pub fn has_uvs(&self) -> bool {
        !self.corner_uvs.is_empty()
    }

    /// The texture coordinates of polygon `p`'s corners (`None`: that corner has none, or the
    /// mesh has no texture coordinates at all).
    pub fn polygon_uvs(&self, p: usize) -> Vec<Option<[f32; 2]>> {
        let (a, b) = (self.poly_offsets[p], self.poly_offsets[p + 1]);
        match self.corner_uvs.get(a..b) {
            Some(uvs) => uvs.to_vec(),
            None => vec![None; b - a],
        }
    }

    /// The material of polygon `p`, where the mesh has materials.
    pub fn polygon_material(&self, p: usize) -> Option<u32> {
        self.polygon_materials.get(p).copied()
    }

    /// Builds a mesh from one vertex list per polygon.
    pub fn from_polygons(
        positions: Vec<[f32; 3]>,
        polygons: &[Vec<u32>],
    ) -> Result<Self, MeshError> {
        let mut counts = Vec::with_capacity(polygons.len());
        for (polygon, p) in polygons.iter().enumerate() {
            let count = u32::try_from(p.len()).map_err(|_| MeshErrorKind::TooLarge {
                what: "vertices in one polygon",
                count: p.len() as u64,
            })?;
            if count < 3 {
                return Err(MeshErrorKind::TooFewVertices {
                    polygon,
                    count: p.len(),
                }
                .into());
            }
            counts.push(count);
        }
        Self::new(positions, counts, polygons.concat())
    }

    /// The standard mesh meta keys (PtexFaceVertCounts / PtexFaceVertIndices /
    /// PtexVertPositions) describing this mesh: the inverse of [`Mesh::from_ptex_meta`].
    pub fn ptex_meta(&self) -> Vec<MetaEntry> {
        let counts = self
            .face_vertex_counts()
            .iter()
            .map(|&c| c as i32)
            .collect();
        let indices = self
            .face_vertex_indices()
            .iter()
            .map(|&i| i as i32)
            .collect();
        let positions = self.positions().iter().flatten().copied().collect();
        vec![
            MetaEntry {
                key: "PtexFaceVertCounts".into(),
                value: MetaValue::Int32(counts),
            },
            MetaEntry {
                key: "PtexFaceVertIndices".into(),
                value: MetaValue::Int32(indices),
            },
            MetaEntry {
                key: "PtexVertPositions".into(),
                value: MetaValue::Float(positions),
            },
        ]
    }

    /// Builds a mesh from the Ptex standard meta data keys (ptex-format.md §16.3):
    /// `PtexFaceVertCounts` (one count per polygon), `PtexFaceVertIndices` and
    /// `PtexVertPositions` (x, y, z per vertex). Every value is checked.
    pub fn from_ptex_meta(
        face_vert_counts: &[i32],
        face_vert_indices: &[i32],
        vert_positions: &[f32],
    ) -> Result<Self, MeshError> {
        let meta = |msg: String| MeshError::from(MeshErrorKind::Meta(msg));
        if !vert_positions.len().is_multiple_of(3) {
            return Err(meta(format!(
                "PtexVertPositions has {} values, not a multiple of 3 (x, y, z per vertex)",
                vert_positions.len()
            )));
        }
        let nverts = vert_positions.len() / 3;
        let mut counts = Vec::with_capacity(face_vert_counts.len());
        let mut sum: u64 = 0;
        for (polygon, &c) in face_vert_counts.iter().enumerate() {
            if c < 3 {
                return Err(meta(format!(
                    "PtexFaceVertCounts[{polygon}] = {c}: a polygon needs at least 3 vertices"
                )));
            }
            sum += c as u64;
            counts.push(c as u32);
        }
        if sum != face_vert_indices.len() as u64 {
            return Err(meta(format!(
                "PtexFaceVertCounts sum to {sum} but PtexFaceVertIndices has {} entries",
                face_vert_indices.len()
            )));
        }
        let mut indices = Vec::with_capacity(face_vert_indices.len());
        let mut start = 0usize;
        for (polygon, &c) in counts.iter().enumerate() {
            // In range: the counts sum to face_vert_indices.len() (checked above).
            let poly = &face_vert_indices[start..start + c as usize];
            for (corner, &v) in poly.iter().enumerate() {
                if v < 0 || v as usize >= nverts {
                    return Err(meta(format!(
                        "PtexFaceVertIndices[{}] = {v} (polygon {polygon}, corner {corner}) is out \
                         of range: PtexVertPositions holds {nverts} vertices",
                        start + corner
                    )));
                }
                indices.push(v as u32);
            }
            start += c as usize;
        }
        let positions = vert_positions
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        Self::new(positions, counts, indices)
    }

    /// Sets [`Mesh::source`].
    pub fn with_source(mut self, path: impl AsRef<Path>) -> Self {
        self.source = Some(path.as_ref().to_path_buf());
        self
    }

    pub fn positions(&self) -> &[[f32; 3]] {
        &self.positions
    }
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
    pub fn polygon_count(&self) -> usize {
        self.face_vertex_counts.len()
    }
    /// Vertex indices of polygon `p` (panics if `p >= polygon_count()`, like slice indexing).
    pub fn polygon(&self, p: usize) -> &[u32] {
        &self.face_vertex_indices[self.poly_offsets[p]..self.poly_offsets[p + 1]]
    }
    /// All polygons in order.
    pub fn polygons(&self) -> impl ExactSizeIterator<Item = &[u32]> + '_ {
        self.poly_offsets
            .windows(2)
            .map(|w| &self.face_vertex_indices[w[0]..w[1]])
    }
    /// Per-polygon vertex counts (the `PtexFaceVertCounts` layout).
    pub fn face_vertex_counts(&self) -> &[u32] {
        &self.face_vertex_counts
    }
    /// Flat vertex index list (the `PtexFaceVertIndices` layout).
    pub fn face_vertex_indices(&self) -> &[u32] {
        &self.face_vertex_indices
    }
    /// Offset of polygon `p`'s first index in [`Mesh::face_vertex_indices`]; `p` may be
    /// `polygon_count()`.
    pub(crate) fn poly_offset(&self, p: usize) -> usize {
        self.poly_offsets[p]
    }
}
