//! The one checked loader of an asset (DESIGN §2, "face set"): a mesh and its texels — a .ptx,
//! or per-face images ([`crate::faces`]) — whose Ptex faces are the texels' faces. The
//! converter (`convert`, `batch`), the CPU reference and the verifier (`verify --asset`, asset
//! scenes) and `ptexpack check` all load through it, so they accept the same assets and refuse
//! the others with the same words:
//!
//! - the mesh is the file given — a glTF (triangles only) bound for a quad-mesh texture goes
//!   through quad recovery ([`crate::load_for`]) — or, with none given, the .ptx's standard
//!   mesh meta keys ([`mesh_from_meta`]);
//! - its Ptex faces are compared with the file's face by face ([`check::compare_topology`]:
//!   count, subface flags, adjacency); a glTF whose recovered quads disagree is taken as its
//!   triangles where those match (a .ptx authored on the triangles);
//! - a disagreement is one error ([`AssetError::Adjacency`]) with the first differences and the
//!   hints for the usual causes (reversed winding, quad recovery); `ptexpack check` prints the
//!   same comparison as a report ([`Comparison::report`]).
//!
//! What a caller supports beyond that (the converter's channel counts, quad meshes only) it
//! checks on the reader's header before it loads the asset.

use std::path::{Path, PathBuf};

use ptex::format::{MeshType, MetaValue};
use ptex::read::PtexReader;
use ptex::PtexError;

use crate::check;
use crate::faces::{self, FaceImages, FacesError};
use crate::{Mesh, MeshError, Topology, TopologyOptions};

/// Where an asset's mesh came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MeshSource {
    File(PathBuf),
    /// The .ptx's standard mesh meta keys.
    PtexMeta,
}

#[derive(Debug, thiserror::Error)]
pub enum AssetError {
    #[error(transparent)]
    Ptex(#[from] PtexError),
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Faces(#[from] FacesError),
    /// No mesh was given and the .ptx has no usable standard mesh meta key `key`.
    #[error("{}: no mesh given and the file has no usable {key} meta data (give the mesh as MESH)", path.display())]
    NoMeshMeta { path: PathBuf, key: &'static str },
    /// The mesh's derived adjacency and the file's face info disagree (boxed: errors travel
    /// by value through every stage).
    #[error(transparent)]
    Adjacency(Box<Disagreement>),
}

/// A mesh and a .ptx whose Ptex faces differ. One line: the first
/// [`check::LISTED_DIFFERENCES`] differences, a count of the rest, and a hint when the mesh
/// matches with its winding reversed, or where quad recovery of a glTF is to blame.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "{mesh} and {ptex} disagree ({} difference{}): {}{}",
    diffs.len(),
    if diffs.len() == 1 { "" } else { "s" },
    check::capped_differences(diffs).join("; "),
    if *reversed_winding { format!("; hint: {}", check::REVERSED_WINDING_HINT) } else { String::new() }
        + &recovery.as_ref().map_or(String::new(), |r| format!("; {r}")),
    ptex = ptex.display()
)]
pub struct Disagreement {
    pub mesh: String,
    pub ptex: PathBuf,
    pub diffs: Vec<String>,
    /// [`check::reversed_winding_matches`].
    pub reversed_winding: bool,
    /// For a glTF mesh: what quad recovery made of its triangles, and the advice to give the
    /// quad mesh itself (its OBJ) where that did not reproduce the file's faces.
    pub recovery: Option<String>,
}

/// A mesh whose Ptex faces are its texels' faces.
#[derive(Debug, Clone)]
pub struct Asset {
    pub mesh: Mesh,
    pub mesh_source: MeshSource,
    /// The mesh's Ptex faces, in face id order: their count, subface flags and adjacency are
    /// the texels' (checked).
    pub topology: Topology,
}

/// Rebuilds the mesh from a .ptx's standard meta keys (PtexFaceVertCounts,
/// PtexFaceVertIndices, PtexVertPositions; positions stored as doubles are taken as f32).
pub fn mesh_from_meta(r: &PtexReader) -> Result<Mesh, AssetError> {
    let missing = |key| AssetError::NoMeshMeta {
        path: r.path().to_path_buf(),
        key,
    };
    let ints = |k: &'static str| match r.meta_value(k) {
        Some(MetaValue::Int32(v)) => Ok(v.as_slice()),
        _ => Err(missing(k)),
    };
    let counts = ints("PtexFaceVertCounts")?;
    let indices = ints("PtexFaceVertIndices")?;
    let positions = match r.meta_value("PtexVertPositions") {
        Some(MetaValue::Float(v)) => v.clone(),
        Some(MetaValue::Double(v)) => v.iter().map(|&x| x as f32).collect(),
        _ => return Err(missing("PtexVertPositions")),
    };
    Mesh::from_ptex_meta(counts, indices, &positions)
        .map(|m| m.with_source(r.path()))
        .map_err(|e| e.with_path(Some(r.path())).into())
}

/// A mesh's Ptex faces beside a .ptx's ([`compare`]): what `ptexpack check` reports and what
/// [`load_asset`] refuses when they differ.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The mesh and its Ptex faces (a glTF's triangles where they match and its recovered
    /// quads do not).
    pub asset: Asset,
    pub options: TopologyOptions,
    /// One line per difference ([`check::compare_topology`]); empty when they agree.
    pub diffs: Vec<String>,
}

/// Loads the mesh for the texture `r` reads — the file `mesh` (a glTF bound for a quad-mesh
/// texture through quad recovery), else `r`'s meta keys — derives its Ptex faces with `r`'s
/// mesh type and compares them with the file's, face by face. A mesh that cannot be read or
/// has no Ptex faces is an error; a disagreement is not (see [`Comparison::diffs`]).
pub fn compare(mesh: Option<&Path>, r: &PtexReader) -> Result<Comparison, AssetError> {
    let mesh_type = r.info().mesh_type;
    let (m, mesh_source) = match mesh {
        Some(p) => (
            crate::load_for(p, mesh_type)?,
            MeshSource::File(p.to_path_buf()),
        ),
        None => (mesh_from_meta(r)?, MeshSource::PtexMeta),
    };
    let options = TopologyOptions {
        mesh_type,
        ..Default::default()
    };
    let mut asset = Asset {
        topology: Topology::build(&m, &options)?,
        mesh: m,
        mesh_source,
    };
    let mut diffs = check::compare_topology(&asset.topology, r);
    if let (false, MeshSource::File(p)) = (diffs.is_empty(), &asset.mesh_source) {
        if let Some((raw, t)) = check::unrecovered_match(p, &options, r)? {
            (asset.mesh, asset.topology) = (raw, t);
            diffs.clear();
        }
    }
    Ok(Comparison {
        asset,
        options,
        diffs,
    })
}

impl Comparison {
    /// Whether the mesh matches the file once every polygon's vertex order is reversed
    /// ([`check::reversed_winding_matches`]; more topology builds, made only on demand).
    pub fn reversed_winding(&self, r: &PtexReader) -> bool {
        check::reversed_winding_matches(&self.asset.mesh, &self.options, r)
    }

    /// For a glTF mesh file bound for a quad-mesh texture: what quad recovery made of it and
    /// the advice to give the quad mesh itself ([`check::recovery_hint`]).
    pub fn recovery_hint(&self) -> Option<String> {
        match &self.asset.mesh_source {
            MeshSource::File(p)
                if crate::is_gltf(p) && self.options.mesh_type == MeshType::Quad =>
            {
                Some(check::recovery_hint(&self.asset.mesh))
            }
            _ => None,
        }
    }

    /// The mesh's name in messages: its file, or the meta data of the texture `r` reads.
    fn mesh_name(&self, r: &PtexReader) -> String {
        match &self.asset.mesh_source {
            MeshSource::File(p) => p.display().to_string(),
            MeshSource::PtexMeta => format!("the mesh meta data of {}", r.path().display()),
        }
    }

    /// The asset where mesh and file agree, else [`AssetError::Adjacency`] with the hints.
    pub fn into_asset(self, r: &PtexReader) -> Result<Asset, AssetError> {
        if self.diffs.is_empty() {
            return Ok(self.asset);
        }
        Err(AssetError::Adjacency(Box::new(Disagreement {
            mesh: self.mesh_name(r),
            ptex: r.path().to_path_buf(),
            reversed_winding: self.reversed_winding(r),
            recovery: self.recovery_hint(),
            diffs: self.diffs,
        })))
    }

    /// `ptexpack check`'s report: "MESH and PTEX: consistent (N faces)", or a count of the
    /// differences, the first [`check::LISTED_DIFFERENCES`] of them one per line, and the
    /// hints.
    pub fn report(&self, r: &PtexReader) -> String {
        let names = format!("{} and {}", self.mesh_name(r), r.path().display());
        if self.diffs.is_empty() {
            return format!("{names}: consistent ({} faces)\n", r.info().nfaces);
        }
        let n = self.diffs.len();
        let mut s = format!("{names}: {n} difference{}\n", if n == 1 { "" } else { "s" });
        for d in check::capped_differences(&self.diffs) {
            s.push_str(&format!("  {d}\n"));
        }
        if self.reversed_winding(r) {
            s.push_str(&format!("hint: {}\n", check::REVERSED_WINDING_HINT));
        }
        if let Some(h) = self.recovery_hint() {
            s.push_str(&format!("hint: {h}\n"));
        }
        s
    }
}

/// Loads the mesh for the texture `r` reads ([`compare`]) and refuses it unless its Ptex faces
/// are the file's ([`Comparison::into_asset`]).
pub fn load_asset(mesh: Option<&Path>, r: &PtexReader) -> Result<Asset, AssetError> {
    compare(mesh, r)?.into_asset(r)
}

/// Loads `mesh` and the per-face images in `dir` ([`crate::faces`]): the images must be the
/// mesh's faces (one per face id, each of a valid size), whose adjacency is the mesh's own. The
/// mesh type is `faces.json`'s (quad without one); a glTF bound for quads goes through quad
/// recovery, unless its unrecovered triangles have as many Ptex faces as there are images
/// (images made on the triangles, 3 subfaces each).
pub fn load_asset_images(mesh: &Path, dir: &Path) -> Result<(Asset, FaceImages), AssetError> {
    let spec = faces::read_spec(dir)?;
    let options = TopologyOptions {
        mesh_type: spec.as_ref().map_or(MeshType::Quad, |s| s.1.mesh_type),
        ..Default::default()
    };
    let mut m = crate::load_for(mesh, options.mesh_type)?;
    let mut topology = Topology::build(&m, &options)?;
    if options.mesh_type == MeshType::Quad && crate::is_gltf(mesh) {
        let images = faces::list(dir)?.len();
        if images != topology.face_count() {
            let raw = crate::load(mesh)?;
            let raw_topology = Topology::build(&raw, &options)?;
            if raw_topology.face_count() == images {
                (m, topology) = (raw, raw_topology);
            }
        }
    }
    let name = mesh.display().to_string();
    let images = faces::read(dir, &topology, spec.as_ref().map(|s| &s.1), &name)?;
    let asset = Asset {
        mesh: m,
        mesh_source: MeshSource::File(mesh.to_path_buf()),
        topology,
    };
    Ok((asset, images))
}
