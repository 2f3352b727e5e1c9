//! Checking a mesh against a .ptx file (`ptexpack check`, `convert`): the face-by-face
//! comparison of a mesh's derived adjacency with a file's, and the hints for the two usual
//! causes of a mismatch (quad recovery of a triangulated glTF, reversed winding).

use ptex::format::MeshType;
use ptex::read::PtexReader;

use crate::{Mesh, Topology, TopologyOptions};

/// Compares a mesh's derived Ptex faces with a file's face info, like `ptxinfo -c`: face
/// count, subface flags, and per edge the adjacent face and edge (the adjedge of a border
/// edge is not compared: it carries no meaning). Returns one line per difference.
pub fn compare_topology(topo: &Topology, r: &PtexReader) -> Vec<String> {
    let file = r.face_infos();
    let mut diffs = Vec::new();
    if topo.mesh_type != r.info().mesh_type {
        diffs.push(format!(
            "mesh type: {} mesh derived, file is a {} mesh",
            topo.mesh_type.name(),
            r.info().mesh_type.name()
        ));
        return diffs;
    }
    if topo.faces.len() != file.len() {
        diffs.push(format!(
            "face count: the mesh gives {} Ptex faces, the file has {}",
            topo.faces.len(),
            file.len()
        ));
        return diffs;
    }
    let nedges = match topo.mesh_type {
        MeshType::Quad => 4,
        MeshType::Triangle => 3,
    };
    for (f, (m, x)) in topo.faces.iter().map(|p| &p.info).zip(file).enumerate() {
        if m.is_subface() != x.is_subface() {
            let yn = |b: bool| if b { "set" } else { "clear" };
            diffs.push(format!(
                "face {f}: subface flag {} in the mesh, {} in the file",
                yn(m.is_subface()),
                yn(x.is_subface())
            ));
        }
        for e in 0..nedges {
            let (mf, xf) = (m.adjfaces[e], x.adjfaces[e]);
            let same = mf == xf && (mf < 0 || m.adjedge(e) == x.adjedge(e));
            if !same {
                let side = |face: i32, edge: usize| {
                    if face < 0 {
                        "none (border)".to_string()
                    } else {
                        format!("face {face} edge {edge}")
                    }
                };
                diffs.push(format!(
                    "face {f} edge {e}: adjacent {} in the mesh, {} in the file",
                    side(mf, m.adjedge(e)),
                    side(xf, x.adjedge(e))
                ));
            }
        }
    }
    diffs
}

/// How many differences a report lists before it says "… and N more".
pub const LISTED_DIFFERENCES: usize = 20;

/// The first [`LISTED_DIFFERENCES`] differences, then "… and N more" for the rest.
pub fn capped_differences(diffs: &[String]) -> Vec<String> {
    let mut out: Vec<String> = diffs.iter().take(LISTED_DIFFERENCES).cloned().collect();
    if diffs.len() > LISTED_DIFFERENCES {
        out.push(format!("… and {} more", diffs.len() - LISTED_DIFFERENCES));
    }
    out
}

/// The hint for [`reversed_winding_matches`].
/// For a glTF mesh whose recovered quads ([`crate::load_for`]) disagree with a quad-mesh
/// file: the triangles as they are (3 subfaces each) with their Ptex faces, where those match
/// the file — a .ptx authored on the triangles, which recovery would otherwise break. `None`
/// where they do not match either (or the mesh is no glTF).
pub fn unrecovered_match(
    path: &std::path::Path,
    options: &TopologyOptions,
    r: &PtexReader,
) -> Result<Option<(Mesh, Topology)>, crate::MeshError> {
    if options.mesh_type != MeshType::Quad || !crate::is_gltf(path) {
        return Ok(None);
    }
    let raw = crate::load(path)?;
    Ok(Topology::build(&raw, options)
        .ok()
        .filter(|t| compare_topology(t, r).is_empty())
        .map(|t| (raw, t)))
}

/// What to say when a glTF mesh, after quad recovery, still does not match a .ptx: how many
/// quads recovery made and how many triangles it left (3 subfaces each), and that a .ptx
/// authored on quads is matched by giving the quad mesh itself.
pub fn recovery_hint(recovered: &Mesh) -> String {
    let quads = recovered.polygons().filter(|p| p.len() == 4).count();
    let tris = recovered.polygons().filter(|p| p.len() == 3).count();
    format!(
        "glTF holds triangles only: quad recovery paired them into {quads} quads and left {tris} \
         triangles (3 subfaces each), which does not reproduce the file's faces; give the mesh \
         the .ptx was authored on (its OBJ, with the quads) instead"
    )
}

pub const REVERSED_WINDING_HINT: &str = "with every polygon's vertex order reversed the mesh \
    matches the file: the mesh's winding is reversed (flip its faces back)";

/// Whether the mesh matches the file once every polygon's vertex order is reversed — the
/// signature of a mesh whose faces were flipped after the texture was made. Independent of
/// the differences themselves: it derives the adjacency again from the reversed polygons and
/// compares it face by face, trying both common reversals (keeping the first vertex,
/// `a b c d → a d c b`, and the plain reversal `d c b a`). One more topology build each,
/// made only when the mesh already disagrees.
pub fn reversed_winding_matches(mesh: &Mesh, options: &TopologyOptions, r: &PtexReader) -> bool {
    let reversed = |keep_first: bool| {
        let mut indices = Vec::with_capacity(mesh.face_vertex_indices().len());
        for p in mesh.polygons() {
            match p.split_first() {
                Some((first, rest)) if keep_first => {
                    indices.push(*first);
                    indices.extend(rest.iter().rev());
                }
                _ => indices.extend(p.iter().rev()),
            }
        }
        Mesh::new(
            mesh.positions().to_vec(),
            mesh.face_vertex_counts().to_vec(),
            indices,
        )
    };
    [true, false].into_iter().any(|keep_first| {
        reversed(keep_first)
            .ok()
            .and_then(|m| Topology::build(&m, options).ok())
            .is_some_and(|t| compare_topology(&t, r).is_empty())
    })
}
