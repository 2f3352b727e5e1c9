//! The mesh crate's tests: OBJ and glTF input, topology and adjacency (OpenSubdiv meshes too),
//! quad recovery, and the Ptex filter on mesh-derived assets.

mod common;
mod gltf;
mod opensubdiv;
mod paths;
mod ptex_filter;
mod quad_recovery;
mod quads;
mod topology;
