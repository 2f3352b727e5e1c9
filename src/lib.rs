//! ptexpack: offline toolchain for seam-free real-time Ptex.
//!
//! Data flows one way through the stages (see DESIGN.md §2):
//! `mesh` (OBJ/glTF → topology) and `ptex` (.ptx read/write) feed the later stages.
//! Nothing lower in this list imports anything higher.

pub mod mesh;
pub mod ptex;
