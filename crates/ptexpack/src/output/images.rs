//! Output stage, **debug images** (`--format png`, DESIGN.md §5): a texture array as one
//! picture per mip level, for a person to look at.
//!
//! Each image is the level's slices stacked vertically, **slice 0 at the top**, each slice
//! upright: v = 0 at the bottom of its band (image files store rows top-down, the textures
//! store row 0 = v = 0, so rows are flipped within each slice). u = 0 is on the left. The
//! image is `max(1, w >> l)` wide and `layers × max(1, h >> l)` tall.
//!
//! Formats: 8-bit and 16-bit UNORM textures become PNG (R8 → 8-bit grey, RGBA8 → 8-bit RGBA,
//! RGBA16 → 16-bit RGBA; the texel values as they are, sRGB or not), float textures EXR with
//! the same sample type (RGBA16F → half, RGBA32F → float; channels R, G, B, A, RLE-compressed).
//! Neither writes a timestamp: the bytes depend only on the texels.

use std::io::Cursor;

use super::ktx2::{TexelFormat, TextureArray};
use super::{OutputError, OutputErrorKind};

/// One encoded debug image: mip level `level` of a texture array.
#[derive(Debug, Clone, PartialEq)]
pub struct DebugImage {
    pub level: u32,
    /// Image size in pixels: the level's width, and its height times the layer count.
    pub width: u32,
    pub height: u32,
    /// `"png"` or `"exr"`.
    pub extension: &'static str,
    /// The complete file.
    pub bytes: Vec<u8>,
}

impl DebugImage {
    /// `{stem}.level{level}.{extension}`, e.g. `c3_discard.level0.png`.
    pub fn file_name(&self, stem: &str) -> String {
        format!("{stem}.level{}.{}", self.level, self.extension)
    }
}

/// The debug images of every level of `texture`, level 0 first. Errors: the texture fails
/// [`TextureArray::validate`], or the image is too large for its format.
pub fn debug_images(texture: &TextureArray) -> Result<Vec<DebugImage>, OutputError> {
    texture.validate()?;
    refuse_blocks(texture)?;
    (0..texture.levels.len() as u32)
        .map(|l| debug_image(texture, l, &texture.levels[l as usize]))
        .collect()
}

/// The debug image of level `level` of an array of `shape` (its levels are not read) whose
/// level data is `data`: the image [`debug_images`] makes of that level, for a caller that
/// holds one level at a time. Errors as [`debug_images`], and a `data` of the wrong length.
pub fn debug_image_of(
    shape: &TextureArray,
    level: u32,
    data: &[u8],
) -> Result<DebugImage, OutputError> {
    // The shape as `validate` checks it, without its levels.
    super::ktx2::ktx2_layout(shape)?;
    refuse_blocks(shape)?;
    let n = shape.levels.len() as u32;
    if level >= n || shape.level_bytes(level) != Some(data.len() as u64) {
        return Err(OutputErrorKind::InvalidTexture(format!(
            "level {level} of {n}: {} bytes given, {:?} expected",
            data.len(),
            shape.level_bytes(level)
        ))
        .into());
    }
    debug_image(shape, level, data)
}

fn refuse_blocks(texture: &TextureArray) -> Result<(), OutputError> {
    if texture.format.is_block_compressed() {
        return Err(OutputErrorKind::InvalidTexture(format!(
            "debug images hold texels; {:?} is block-compressed",
            texture.format
        ))
        .into());
    }
    Ok(())
}

/// The image of one level, its bytes `data` (already validated; `t`'s levels are not read).
fn debug_image(t: &TextureArray, level: u32, data: &[u8]) -> Result<DebugImage, OutputError> {
    let (w, h) = t.level_size(level);
    let too_big = || {
        OutputError::from(OutputErrorKind::InvalidTexture(format!(
            "level {level}: {} slices of {w}×{h} make too tall an image",
            t.layers
        )))
    };
    let height = h.checked_mul(t.layers).ok_or_else(too_big)?;
    let tb = t.format.bytes();
    let (wu, hu) = (w as usize, h as usize);
    // Image row → the texel bytes of that row: slice = row / h, flipped within the slice.
    let row = |y: usize| -> &[u8] {
        let (slice, r) = (y / hu, y % hu);
        let start = ((slice * hu + (hu - 1 - r)) * wu) * tb;
        &data[start..start + wu * tb]
    };
    let image_err =
        |e: Box<dyn std::error::Error + Send + Sync>| OutputError::from(OutputErrorKind::Image(e));

    let (extension, bytes) = match t.format {
        TexelFormat::R8Unorm
        | TexelFormat::Rg8Unorm
        | TexelFormat::Rgba8Unorm
        | TexelFormat::Rgba8Srgb => {
            let mut pixels = Vec::with_capacity(wu * height as usize * tb);
            for y in 0..height as usize {
                pixels.extend_from_slice(row(y));
            }
            // Grey arrays (value, alpha role) as grey + alpha.
            let color = match t.format {
                TexelFormat::R8Unorm => image::ExtendedColorType::L8,
                TexelFormat::Rg8Unorm => image::ExtendedColorType::La8,
                _ => image::ExtendedColorType::Rgba8,
            };
            (
                "png",
                encode_png(&pixels, w, height, color).map_err(image_err)?,
            )
        }
        TexelFormat::Rgba16Unorm => {
            // The PNG encoder takes 16-bit samples in native byte order.
            let mut pixels = Vec::with_capacity(wu * height as usize * tb);
            for y in 0..height as usize {
                for c in row(y).chunks_exact(2) {
                    pixels.extend_from_slice(&u16::from_le_bytes([c[0], c[1]]).to_ne_bytes());
                }
            }
            let color = image::ExtendedColorType::Rgba16;
            (
                "png",
                encode_png(&pixels, w, height, color).map_err(image_err)?,
            )
        }
        TexelFormat::Rgba16Float => {
            let texel = |x: usize, y: usize| {
                let b = &row(y)[x * 8..x * 8 + 8];
                let c =
                    |i: usize| exr::prelude::f16::from_bits(u16::from_le_bytes([b[i], b[i + 1]]));
                (c(0), c(2), c(4), c(6))
            };
            (
                "exr",
                encode_exr(wu, height as usize, texel).map_err(image_err)?,
            )
        }
        TexelFormat::Rg16Float => {
            let texel = |x: usize, y: usize| {
                let b = &row(y)[x * 4..x * 4 + 4];
                let c =
                    |i: usize| exr::prelude::f16::from_bits(u16::from_le_bytes([b[i], b[i + 1]]));
                (c(0), c(0), c(0), c(2))
            };
            (
                "exr",
                encode_exr(wu, height as usize, texel).map_err(image_err)?,
            )
        }
        TexelFormat::Rg32Float => {
            let texel = |x: usize, y: usize| {
                let b = &row(y)[x * 8..x * 8 + 8];
                let c = |i: usize| f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
                (c(0), c(0), c(0), c(4))
            };
            (
                "exr",
                encode_exr(wu, height as usize, texel).map_err(image_err)?,
            )
        }
        TexelFormat::Bc1Unorm
        | TexelFormat::Bc1Srgb
        | TexelFormat::Bc4Unorm
        | TexelFormat::Bc5Unorm
        | TexelFormat::Bc6hUfloat
        | TexelFormat::Bc7Unorm
        | TexelFormat::Bc7Srgb => unreachable!("refused by debug_images"),
        TexelFormat::Rgba32Float => {
            let texel = |x: usize, y: usize| {
                let b = &row(y)[x * 16..x * 16 + 16];
                let c = |i: usize| f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
                (c(0), c(4), c(8), c(12))
            };
            (
                "exr",
                encode_exr(wu, height as usize, texel).map_err(image_err)?,
            )
        }
    };
    Ok(DebugImage {
        level,
        width: w,
        height,
        extension,
        bytes,
    })
}

fn encode_png(
    pixels: &[u8],
    width: u32,
    height: u32,
    color: image::ExtendedColorType,
) -> Result<Vec<u8>, Box<dyn std::error::Error + Send + Sync>> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out).write_image(pixels, width, height, color)?;
    Ok(out)
}

fn encode_exr<S>(
    width: usize,
    height: usize,
    texel: impl Sync + Fn(usize, usize) -> (S, S, S, S),
) -> Result<Vec<u8>, Box<dyn std::error::Error + Send + Sync>>
where
    S: exr::prelude::IntoSample,
{
    use exr::prelude::*;
    let channels = SpecificChannels::rgba(|p: Vec2<usize>| texel(p.x(), p.y()));
    let image = Image::from_channels((width, height), channels);
    let mut out = Cursor::new(Vec::new());
    // Single-threaded: the blocks, and so the bytes, come out in one order.
    image.write().non_parallel().to_buffered(&mut out)?;
    Ok(out.into_inner())
}
