//! Writing per-face images (`export --faces`) and packing them into a .ptx (`pack --faces`):
//! the write side of the faces directory whose layout and reading are [`mesh::faces`]. Here,
//! in the converter, because export writes its directory through the output transaction
//! ([`OutputDir`]): staged beside DIR and renamed into place, so DIR is complete or absent.

use std::io::Cursor;
use std::path::Path;

use mesh::asset::{load_asset_images, AssetError};
use mesh::faces::{check_out_dir, digits, exr_names, flip_rows, FacesError, Spec, SPEC_FILE};
use ptex::format::DataType;
use ptex::read::PtexReader;
use ptex::write::{write_ptex, FaceInput, TextureSpec};
use ptex::PtexError;
use rayon::prelude::*;

use crate::output::{OutputDir, OutputError};

/// An export's error: reading the .ptx or checking the directory ([`FacesError`], whose
/// `Output` variant is the CLI's usage error), or writing the directory.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Faces(#[from] FacesError),
    /// Writing the export directory failed (the output transaction's error names the file).
    #[error(transparent)]
    Write(#[from] OutputError),
}

impl ExportError {
    /// The export directory cannot be written where asked (exit code 2), not a bad .ptx.
    pub fn is_usage(&self) -> bool {
        matches!(self, ExportError::Faces(FacesError::Output { .. }))
    }
}

impl From<PtexError> for ExportError {
    fn from(e: PtexError) -> Self {
        ExportError::Faces(e.into())
    }
}

fn bad(path: &Path, what: impl Into<String>) -> FacesError {
    FacesError::Bad {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// What [`pack`] wrote.
#[derive(Debug, Clone)]
pub struct PackReport {
    pub faces: usize,
    pub spec: TextureSpec,
    pub bytes: u64,
}

/// Reads `mesh` and the face images of `dir` and writes `out` (atomically): the faces'
/// adjacency from the mesh, the standard mesh meta keys, reductions generated.
pub fn pack(mesh_path: &Path, dir: &Path, out: &Path) -> Result<PackReport, AssetError> {
    let (asset, images) = load_asset_images(mesh_path, dir)?;
    let (topo, mesh) = (&asset.topology, &asset.mesh);
    let inputs: Vec<FaceInput> = images
        .faces
        .iter()
        .zip(&topo.faces)
        .map(|((res, texels), f)| {
            let mut info = f.info;
            info.res = *res;
            FaceInput::texels(info, texels.as_slice())
        })
        .collect();
    write_ptex(out, &images.spec, &inputs, &mesh.ptex_meta())?;
    let bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    Ok(PackReport {
        faces: inputs.len(),
        spec: images.spec,
        bytes,
    })
}

/// What [`export`] wrote.
#[derive(Debug, Clone)]
pub struct ExportReport {
    pub faces: usize,
    pub extension: &'static str,
    pub bytes: u64,
}

/// Writes one image per face of `ptx` into `dir` (which must not exist, or be empty), plus
/// `faces.json`. Staged beside `dir` and renamed into place: `dir` is complete or untouched.
pub fn export(ptx: &Path, dir: &Path) -> Result<ExportReport, ExportError> {
    let r = PtexReader::open(ptx)?;
    let info = r.info();
    let pf = r.pixel_format();
    if !(1..=4).contains(&pf.nchannels) {
        return Err(bad(
            ptx,
            format!("{} channels: face images hold 1 to 4", pf.nchannels),
        )
        .into());
    }
    check_out_dir(dir)?;
    let mut t = TextureSpec::new(info.mesh_type, pf.data_type, pf.nchannels);
    t.alpha_channel = pf.alpha;
    t.u_border = info.u_border_mode;
    t.v_border = info.v_border_mode;
    t.edge_filter = info.edge_filter_mode;
    let n = r.nfaces();
    let ext = match pf.data_type {
        DataType::U8 | DataType::U16 => "png",
        DataType::Half | DataType::F32 => "exr",
    };
    let width = digits(n);
    let ps = pf.pixel_size();
    let encoded: Vec<(String, Vec<u8>)> = (0..n)
        .into_par_iter()
        .map(|f| -> Result<(String, Vec<u8>), FacesError> {
            let res = r.face_infos()[f].res;
            let data = r.face_data_at(f, res)?.into_vec(ps);
            let top_down = flip_rows(&data, res.u() * ps);
            let bytes = encode(&top_down, res.u(), res.v(), pf.data_type, pf.nchannels)
                .map_err(|e| bad(ptx, format!("face {f}: {e}")))?;
            Ok((format!("{f:0width$}.{ext}"), bytes))
        })
        .collect::<Result<_, _>>()?;
    let mut spec = serde_json::to_string_pretty(&Spec::of(&t, n)).unwrap_or_default();
    spec.push('\n');
    let total = encoded.iter().map(|(_, b)| b.len() as u64).sum::<u64>() + spec.len() as u64;
    let files = encoded
        .iter()
        .map(|(name, b)| (name.as_str(), b.as_slice()))
        .chain(std::iter::once((SPEC_FILE, spec.as_bytes())));
    commit_dir(dir, files)?;
    Ok(ExportReport {
        faces: n,
        extension: ext,
        bytes: total,
    })
}

/// Writes `files` as the whole of `dir` through the output transaction
/// ([`OutputDir`]): staged in a hidden sibling and renamed into
/// place, removed on an error or on SIGINT/SIGTERM, and a staging that a SIGKILL left behind
/// is removed by the next export into `dir`.
fn commit_dir<'a>(
    dir: &Path,
    files: impl Iterator<Item = (&'a str, &'a [u8])>,
) -> Result<(), ExportError> {
    let mut out = OutputDir::begin(dir)?;
    for (file, bytes) in files {
        out.write(file, bytes)?;
    }
    out.commit()?;
    Ok(())
}

/// One face as an image file: PNG for 8/16-bit data, EXR (same sample type) for half/float.
/// `data` is top-down rows, little-endian values.
fn encode(
    data: &[u8],
    w: usize,
    h: usize,
    dt: DataType,
    channels: usize,
) -> Result<Vec<u8>, String> {
    use image::{ExtendedColorType as C, ImageEncoder};
    match dt {
        DataType::U8 | DataType::U16 => {
            let color = match (dt, channels) {
                (DataType::U8, 1) => C::L8,
                (DataType::U8, 2) => C::La8,
                (DataType::U8, 3) => C::Rgb8,
                (DataType::U8, _) => C::Rgba8,
                (_, 1) => C::L16,
                (_, 2) => C::La16,
                (_, 3) => C::Rgb16,
                _ => C::Rgba16,
            };
            // The encoder takes 16-bit samples in native byte order.
            let native: Vec<u8>;
            let pixels = if dt == DataType::U16 {
                native = data
                    .chunks_exact(2)
                    .flat_map(|b| u16::from_le_bytes([b[0], b[1]]).to_ne_bytes())
                    .collect();
                &native[..]
            } else {
                data
            };
            let mut out = Vec::new();
            image::codecs::png::PngEncoder::new(&mut out)
                .write_image(pixels, w as u32, h as u32, color)
                .map_err(|e| format!("PNG encoding failed: {e}"))?;
            Ok(out)
        }
        DataType::Half | DataType::F32 => {
            use exr::prelude::*;
            let n = w * h;
            let ds = dt.size();
            let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
            for (c, name) in exr_names(channels).iter().enumerate() {
                let at = |i: usize| &data[(i * channels + c) * ds..(i * channels + c + 1) * ds];
                let samples = if dt == DataType::Half {
                    FlatSamples::F16(
                        (0..n)
                            .map(|i| f16::from_bits(u16::from_le_bytes([at(i)[0], at(i)[1]])))
                            .collect(),
                    )
                } else {
                    FlatSamples::F32(
                        (0..n)
                            .map(|i| {
                                let b = at(i);
                                f32::from_le_bytes([b[0], b[1], b[2], b[3]])
                            })
                            .collect(),
                    )
                };
                list.push(AnyChannel::new(*name, samples));
            }
            let layer = Layer::new(
                (w, h),
                LayerAttributes::default(),
                Encoding::SMALL_LOSSLESS,
                AnyChannels::sort(list),
            );
            let mut out = Cursor::new(Vec::new());
            // Single-threaded: the blocks, and so the bytes, come out in one order.
            Image::from_layer(layer)
                .write()
                .non_parallel()
                .to_buffered(&mut out)
                .map_err(|e| format!("EXR encoding failed: {e}"))?;
            Ok(out.into_inner())
        }
    }
}
