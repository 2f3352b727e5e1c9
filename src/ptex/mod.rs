//! The Ptex (.ptx) format: on-disk structs (`format`), pixel arithmetic shared by the reader
//! and the writer (`utils`), the reader (`read`) and the writer (`write`).

pub mod format;
