//! Image files of the reference layer: float RGBA EXR (renders, and images to compare) and PNG
//! (edge masks, heatmaps). Writes are atomic (`ptex::write_atomic`); reads trust nothing in
//! the file and name it in every error.
//!
//! A reference EXR has channels R, G, B, A (f32; RGB premultiplied, A = coverage) and two
//! extras the metrics use: `face` (u32, the dominant face id per pixel, `NO_FACE` where none)
//! and `edge` (u32, 1 on the projected face-edge mask). Rows are top to bottom (EXR's
//! increasing y), matching the renderer.

use exr::prelude::*;
use std::io::Cursor;
use std::path::Path;

use super::conventions::NO_FACE;
use super::error::{ReferenceError, Result};
use super::raster::Rendered;

/// A float image as read from a file: RGBA interleaved, plus the optional extra channels.
#[derive(Debug, Clone, PartialEq)]
pub struct FloatImage {
    pub width: usize,
    pub height: usize,
    /// RGBA per pixel; A is 1 where the file has no alpha channel.
    pub rgba: Vec<f32>,
    pub has_alpha: bool,
    /// Dominant face id per pixel (`face` channel).
    pub face: Option<Vec<u32>>,
    /// Face-edge mask (`edge` channel).
    pub edge: Option<Vec<bool>>,
}

impl FloatImage {
    pub fn from_rendered(r: &Rendered) -> Self {
        Self {
            width: r.width as usize,
            height: r.height as usize,
            rgba: r.rgba(),
            has_alpha: true,
            face: Some(r.dominant_faces()),
            edge: Some(r.edge_mask.clone()),
        }
    }
}

fn find<'a>(layer: &'a Layer<AnyChannels<FlatSamples>>, name: &str) -> Option<&'a FlatSamples> {
    layer
        .channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == name)
        .map(|c| &c.sample_data)
}

fn save(path: &Path, bytes: &[u8]) -> Result<()> {
    ptex::write_atomic(path, bytes, false).map_err(|e| ReferenceError::io(path, e))
}

/// Writes RGBA (and the extras when present) as a ZIP-compressed f32 EXR.
pub fn write_exr(path: &Path, img: &FloatImage) -> Result<()> {
    let n = img.width * img.height;
    if img.rgba.len() != 4 * n {
        return Err(ReferenceError::image(
            path,
            "RGBA buffer does not match the image size",
        ));
    }
    let chan = |c: usize| -> Vec<f32> { (0..n).map(|i| img.rgba[4 * i + c]).collect() };
    let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    for (c, name) in ["R", "G", "B", "A"].iter().enumerate() {
        list.push(AnyChannel::new(*name, FlatSamples::F32(chan(c))));
    }
    if let Some(face) = &img.face {
        list.push(AnyChannel::new("face", FlatSamples::U32(face.clone())));
    }
    if let Some(edge) = &img.edge {
        list.push(AnyChannel::new(
            "edge",
            FlatSamples::U32(edge.iter().map(|&e| e as u32).collect()),
        ));
    }
    let layer = Layer::new(
        (img.width, img.height),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let mut buf = Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut buf)
        .map_err(|e| ReferenceError::image(path, format!("EXR encoding failed: {e}")))?;
    save(path, buf.get_ref())
}

/// Writes a render: RGBA, `face` and `edge`.
pub fn write_rendered_exr(path: &Path, r: &Rendered) -> Result<()> {
    write_exr(path, &FloatImage::from_rendered(r))
}

/// Reads the first layer that has R, G and B (or Y, read as grey); A, `face` and `edge` when
/// present. Any sample type is accepted and converted to f32.
pub fn read_exr(path: &Path) -> Result<FloatImage> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| match e {
            exr::error::Error::Io(io) => ReferenceError::io(path, io),
            other => ReferenceError::image(path, format!("not a readable EXR: {other}")),
        })?;
    let layer = image
        .layer_data
        .iter()
        .find(|l| {
            (find(l, "R").is_some() && find(l, "G").is_some() && find(l, "B").is_some())
                || find(l, "Y").is_some()
        })
        .ok_or_else(|| ReferenceError::image(path, "no layer with R, G, B (or Y) channels"))?;
    let (w, h) = (layer.size.width(), layer.size.height());
    let n = w * h;
    let get = |name: &str| -> Result<Option<Vec<f32>>> {
        match find(layer, name) {
            None => Ok(None),
            Some(s) if s.len() != n => Err(ReferenceError::image(
                path,
                format!("channel {name} has {} samples for {w}x{h} pixels (subsampled channels are not supported)", s.len()),
            )),
            Some(s) => Ok(Some(s.values_as_f32().collect())),
        }
    };
    let (r, g, b) = match (get("R")?, get("G")?, get("B")?) {
        (Some(r), Some(g), Some(b)) => (r, g, b),
        _ => {
            let y =
                get("Y")?.ok_or_else(|| ReferenceError::image(path, "no R, G, B or Y channel"))?;
            (y.clone(), y.clone(), y)
        }
    };
    let a = get("A")?;
    let mut rgba = Vec::with_capacity(4 * n);
    for i in 0..n {
        rgba.extend_from_slice(&[r[i], g[i], b[i], a.as_ref().map_or(1.0, |a| a[i])]);
    }
    let exact_u32 = |name: &str| -> Result<Option<Vec<u32>>> {
        match find(layer, name) {
            None => Ok(None),
            Some(s) if s.len() != n => Err(ReferenceError::image(
                path,
                format!("channel {name} has the wrong sample count"),
            )),
            Some(FlatSamples::U32(v)) => Ok(Some(v.clone())),
            Some(s) => Ok(Some(
                s.values_as_f32()
                    .map(|x| {
                        if x >= 0.0 && x.is_finite() {
                            x as u32
                        } else {
                            NO_FACE
                        }
                    })
                    .collect(),
            )),
        }
    };
    let face = exact_u32("face")?;
    let edge = exact_u32("edge")?.map(|v| v.into_iter().map(|e| e != 0 && e != NO_FACE).collect());
    Ok(FloatImage {
        width: w,
        height: h,
        rgba,
        has_alpha: a.is_some(),
        face,
        edge,
    })
}

fn encode_png(
    path: &Path,
    w: usize,
    h: usize,
    data: &[u8],
    color: image::ExtendedColorType,
) -> Result<()> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(data, w as u32, h as u32, color)
        .map_err(|e| ReferenceError::image(path, format!("PNG encoding failed: {e}")))?;
    save(path, &out)
}

/// Writes an 8-bit RGB PNG.
pub fn write_rgb_png(path: &Path, w: usize, h: usize, rgb: &[u8]) -> Result<()> {
    encode_png(path, w, h, rgb, image::ExtendedColorType::Rgb8)
}

/// Writes a mask as an 8-bit grey PNG (255 = set).
pub fn write_mask_png(path: &Path, w: u32, h: u32, mask: &[bool]) -> Result<()> {
    let data: Vec<u8> = mask.iter().map(|&m| if m { 255 } else { 0 }).collect();
    encode_png(
        path,
        w as usize,
        h as usize,
        &data,
        image::ExtendedColorType::L8,
    )
}

/// Reads a mask PNG of any colour type: a pixel is set where its luma is ≥ 128.
pub fn read_mask_png(path: &Path) -> Result<(usize, usize, Vec<bool>)> {
    let bytes = std::fs::read(path).map_err(|e| ReferenceError::io(path, e))?;
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| ReferenceError::image(path, format!("not a readable PNG: {e}")))?
        .into_luma8();
    let (w, h) = (img.width() as usize, img.height() as usize);
    Ok((w, h, img.into_raw().into_iter().map(|v| v >= 128).collect()))
}
