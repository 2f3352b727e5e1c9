//! EXR and PNG I/O.
use super::error::Result;
use super::raster::Rendered;
use std::path::Path;
pub fn write_rendered_exr(_p: &Path, _r: &Rendered) -> Result<()> {
    Ok(())
}
pub fn write_mask_png(_p: &Path, _w: u32, _h: u32, _m: &[bool]) -> Result<()> {
    Ok(())
}
