//! Mesh input (OBJ, glTF) and topology: polygons → Ptex faces, adjacency.
