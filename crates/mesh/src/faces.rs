//! Per-face images, the texel source of paint tools (`export --faces`, `pack --faces`,
//! `convert --faces`): one image file per Ptex face, named by its face id.
//!
//! Layout of a faces directory:
//! - `ID.png` (8- or 16-bit data: grey, grey+alpha, RGB or RGBA) or `ID.exr` (half or float
//!   data; channels `Y`, `Y A`, `R G B` or `R G B A`), one per face id 0..N, `ID` zero-padded
//!   to the digits of N − 1 on export (any padding is read back). One kind for all faces.
//! - The image is the face seen in its uv frame with v up: **the bottom row is v = 0** (the
//!   first texel row of the face), the top row v = 1, u = 0 on the left. So an image looks like
//!   the face's atlas preview, and a paint tool edits it the right way up.
//! - The sides are powers of two (Ptex resolutions, at most 2^15); triangle-mesh faces square.
//! - `faces.json` (written by export, optional on input): what the image files cannot carry —
//!   the Ptex data type and channel count they must all have, the alpha channel (or none), the
//!   mesh type, border and edge-filter modes. Without it: quad mesh, clamp borders, and an
//!   alpha channel where the image format has one.
//!
//! Reading checks everything before anything is written and names the file at fault: a
//! missing face, a non-power-of-two or oversized side, images that disagree in kind, a face
//! id the mesh does not have. This is the read side (and the export directory's check);
//! writing the images and packing them into a .ptx is the converter's
//! `ptexpack::input::faces_export`, which stages the directory beside DIR through the output
//! transaction and renames it into place, so DIR is complete or absent.

use std::collections::BTreeMap;
use std::io::{self, Cursor};
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use ptex::format::{BorderMode, DataType, EdgeFilterMode, MeshType, Res, MAX_RES_LOG2};
use ptex::write::TextureSpec;
use ptex::PtexError;

use crate::{MeshError, Topology};

/// The most bytes one face image may decode to: the `image` crate's default allocation limit
/// for PNG, applied to EXR too.
const MAX_DECODED_BYTES: u64 = 512 << 20;

/// The side file of a faces directory.
pub const SPEC_FILE: &str = "faces.json";
const SPEC_FORMAT: &str = "ptexpack-faces";
const SPEC_VERSION: u32 = 1;

#[derive(Debug, thiserror::Error)]
pub enum FacesError {
    /// Bad content: the file and what is wrong with it.
    #[error("{}: {what}", path.display())]
    Bad { path: PathBuf, what: String },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    /// An output that cannot be written where asked (the CLI's usage error).
    #[error("{}: {what}", path.display())]
    Output { path: PathBuf, what: String },
    #[error(transparent)]
    Ptex(#[from] PtexError),
    #[error(transparent)]
    Mesh(#[from] MeshError),
}

fn bad(path: &Path, what: impl Into<String>) -> FacesError {
    FacesError::Bad {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> FacesError + '_ {
    move |source| FacesError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// `faces.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    pub format: String,
    pub version: u32,
    /// `"quad"` or `"triangle"`.
    pub mesh_type: String,
    /// `"uint8"`, `"uint16"`, `"float16"`, `"float32"`.
    pub data_type: String,
    pub channels: u32,
    pub alpha_channel: Option<u32>,
    /// `"clamp"`, `"black"`, `"periodic"`.
    pub u_border: String,
    pub v_border: String,
    /// `"none"` or `"tanvec"`.
    pub edge_filter: String,
    /// Faces written (the mesh decides on input).
    pub faces: u64,
    /// Always `"bottom row is v = 0"`: a reminder for whoever opens the images.
    pub rows: String,
}

const ROWS: &str = "bottom row is v = 0";

fn parse_name<T: Copy>(
    path: &Path,
    field: &str,
    value: &str,
    all: &[T],
    name: fn(T) -> &'static str,
) -> Result<T, FacesError> {
    all.iter()
        .copied()
        .find(|&x| name(x) == value)
        .ok_or_else(|| {
            let names: Vec<&str> = all.iter().map(|&x| name(x)).collect();
            bad(
                path,
                format!("{field} {value:?} is not one of {}", names.join(", ")),
            )
        })
}

impl Spec {
    /// The `faces.json` that describes `spec` for `faces` faces (what export writes).
    pub fn of(spec: &TextureSpec, faces: usize) -> Self {
        Self {
            format: SPEC_FORMAT.into(),
            version: SPEC_VERSION,
            mesh_type: spec.mesh_type.name().into(),
            data_type: spec.data_type.name().into(),
            channels: spec.nchannels as u32,
            alpha_channel: spec.alpha_channel.map(|a| a as u32),
            u_border: spec.u_border.name().into(),
            v_border: spec.v_border.name().into(),
            edge_filter: spec.edge_filter.name().into(),
            faces: faces as u64,
            rows: ROWS.into(),
        }
    }

    /// The texture settings it records; `path` names the file in errors.
    fn texture_spec(&self, path: &Path) -> Result<TextureSpec, FacesError> {
        if self.format != SPEC_FORMAT || self.version != SPEC_VERSION {
            return Err(bad(
                path,
                format!(
                    "format {:?} version {}: expected {SPEC_FORMAT:?} version {SPEC_VERSION}",
                    self.format, self.version
                ),
            ));
        }
        let mesh_type = parse_name(
            path,
            "mesh_type",
            &self.mesh_type,
            &[MeshType::Quad, MeshType::Triangle],
            MeshType::name,
        )?;
        let data_type = parse_name(
            path,
            "data_type",
            &self.data_type,
            &[DataType::U8, DataType::U16, DataType::Half, DataType::F32],
            DataType::name,
        )?;
        let borders = [BorderMode::Clamp, BorderMode::Black, BorderMode::Periodic];
        let u_border = parse_name(path, "u_border", &self.u_border, &borders, BorderMode::name)?;
        let v_border = parse_name(path, "v_border", &self.v_border, &borders, BorderMode::name)?;
        let edge_filter = parse_name(
            path,
            "edge_filter",
            &self.edge_filter,
            &[EdgeFilterMode::None, EdgeFilterMode::TanVec],
            EdgeFilterMode::name,
        )?;
        if !(1..=4).contains(&self.channels) {
            return Err(bad(
                path,
                format!("channels {}: face images hold 1 to 4", self.channels),
            ));
        }
        if self.alpha_channel.is_some_and(|a| a >= self.channels) {
            return Err(bad(
                path,
                format!(
                    "alpha_channel {:?} is not below channels {}",
                    self.alpha_channel, self.channels
                ),
            ));
        }
        let mut t = TextureSpec::new(mesh_type, data_type, self.channels as usize);
        t.alpha_channel = self.alpha_channel.map(|a| a as usize);
        t.u_border = u_border;
        t.v_border = v_border;
        t.edge_filter = edge_filter;
        Ok(t)
    }
}

/// `DIR/faces.json`, if there is one.
pub fn read_spec(dir: &Path) -> Result<Option<(Spec, TextureSpec)>, FacesError> {
    let path = dir.join(SPEC_FILE);
    let text = match std::fs::read(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io_err(&path)(e)),
    };
    let spec: Spec =
        serde_json::from_slice(&text).map_err(|e| bad(&path, format!("not a faces.json: {e}")))?;
    let t = spec.texture_spec(&path)?;
    Ok(Some((spec, t)))
}

/// The kind of a face image: what every face of a directory must share.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Kind {
    data_type: DataType,
    channels: usize,
    /// Where the image format marks a channel as alpha (PNG LA/RGBA, EXR `A`): the last.
    alpha: bool,
}

impl Kind {
    fn describe(self) -> String {
        let layout = match (self.channels, self.alpha) {
            (1, _) => "grey",
            (2, _) => "grey+alpha",
            (3, _) => "RGB",
            _ => "RGBA",
        };
        format!("{} {layout}", self.data_type.name())
    }
}

/// One decoded face image: its resolution and texels in Ptex order (little-endian values,
/// channel-interleaved, row 0 = v = 0).
struct Decoded {
    res: Res,
    kind: Kind,
    texels: Vec<u8>,
}

fn log2_side(path: &Path, what: &str, n: usize) -> Result<i8, FacesError> {
    if n == 0 || !n.is_power_of_two() || n > 1 << MAX_RES_LOG2 {
        return Err(bad(
            path,
            format!(
                "{what} {n} is not a power of two from 1 to {} (Ptex face resolutions)",
                1 << MAX_RES_LOG2
            ),
        ));
    }
    Ok(n.trailing_zeros() as i8)
}

/// Reverses the row order (image rows run top-down, Ptex rows from v = 0 up).
#[doc(hidden)] // pub for export (ptexpack::input::faces_export), not an API
pub fn flip_rows(data: &[u8], row_bytes: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(data.len());
    for row in data.chunks_exact(row_bytes.max(1)).rev() {
        out.extend_from_slice(row);
    }
    out
}

/// Reads one face image, checking its size before decoding it.
fn decode(path: &Path) -> Result<Decoded, FacesError> {
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    let is_exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if is_exr {
        decode_exr(path, &bytes)
    } else {
        decode_png(path, &bytes)
    }
}

fn decode_png(path: &Path, bytes: &[u8]) -> Result<Decoded, FacesError> {
    let reader = || image::ImageReader::with_format(Cursor::new(bytes), image::ImageFormat::Png);
    let (w, h) = reader()
        .into_dimensions()
        .map_err(|e| bad(path, format!("not a readable PNG: {e}")))?;
    let res = Res::new(
        log2_side(path, "width", w as usize)?,
        log2_side(path, "height", h as usize)?,
    );
    let img = reader()
        .decode()
        .map_err(|e| bad(path, format!("not a readable PNG: {e}")))?;
    use image::DynamicImage as D;
    let (data_type, channels, alpha, raw): (DataType, usize, bool, Vec<u8>) = match img {
        D::ImageLuma8(i) => (DataType::U8, 1, false, i.into_raw()),
        D::ImageLumaA8(i) => (DataType::U8, 2, true, i.into_raw()),
        D::ImageRgb8(i) => (DataType::U8, 3, false, i.into_raw()),
        D::ImageRgba8(i) => (DataType::U8, 4, true, i.into_raw()),
        D::ImageLuma16(i) => (DataType::U16, 1, false, le16(i.into_raw())),
        D::ImageLumaA16(i) => (DataType::U16, 2, true, le16(i.into_raw())),
        D::ImageRgb16(i) => (DataType::U16, 3, false, le16(i.into_raw())),
        D::ImageRgba16(i) => (DataType::U16, 4, true, le16(i.into_raw())),
        other => {
            return Err(bad(
                path,
                format!("unsupported PNG colour type {:?}", other.color()),
            ))
        }
    };
    let row = res.u() * channels * data_type.size();
    Ok(Decoded {
        res,
        kind: Kind {
            data_type,
            channels,
            alpha,
        },
        texels: flip_rows(&raw, row),
    })
}

fn le16(v: Vec<u16>) -> Vec<u8> {
    v.into_iter().flat_map(u16::to_le_bytes).collect()
}

/// EXR channel names by channel count (the alpha channel last where there is one).
#[doc(hidden)] // pub for export (ptexpack::input::faces_export), not an API
pub fn exr_names(channels: usize) -> &'static [&'static str] {
    match channels {
        1 => &["Y"],
        2 => &["Y", "A"],
        3 => &["R", "G", "B"],
        _ => &["R", "G", "B", "A"],
    }
}

fn decode_exr(path: &Path, bytes: &[u8]) -> Result<Decoded, FacesError> {
    use exr::prelude::*;
    let unreadable = |e: exr::error::Error| bad(path, format!("not a readable EXR: {e}"));
    let meta =
        exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(unreadable)?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| bad(path, "an EXR without a layer"))?;
    if meta.headers.len() != 1 {
        return Err(bad(
            path,
            format!("{} layers: a face image has one", meta.headers.len()),
        ));
    }
    let size = header.layer_size;
    let res = Res::new(
        log2_side(path, "width", size.width())?,
        log2_side(path, "height", size.height())?,
    );
    // The header's sizes are only checked against Ptex's limits, which allow 16 GiB of float
    // texels; refuse to decode past the PNG decoder's own default limit.
    let decoded = size.area() as u64 * header.channels.list.len() as u64 * 4;
    if decoded > MAX_DECODED_BYTES {
        return Err(bad(
            path,
            format!(
                "{}x{} with {} channels decodes to {decoded} bytes, over the {MAX_DECODED_BYTES}-byte limit of a face image",
                size.width(),
                size.height(),
                header.channels.list.len()
            ),
        ));
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(unreadable)?;
    let list = &image.layer_data.channel_data.list;
    let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
    let channels = match names.len() {
        n @ 1..=4 => n,
        n => {
            return Err(bad(
                path,
                format!(
                    "{n} channels ({}): face images hold 1 to 4",
                    names.join(", ")
                ),
            ))
        }
    };
    let order = exr_names(channels);
    let picked: Option<Vec<&FlatSamples>> = order
        .iter()
        .map(|want| {
            list.iter()
                .find(|c| c.name.to_string() == *want)
                .map(|c| &c.sample_data)
        })
        .collect();
    let picked = picked.ok_or_else(|| {
        bad(
            path,
            format!(
                "channels {}: expected {} for {channels} channels",
                names.join(", "),
                order.join(", ")
            ),
        )
    })?;
    let data_type = match picked[0] {
        FlatSamples::F16(_) => DataType::Half,
        FlatSamples::F32(_) => DataType::F32,
        FlatSamples::U32(_) => return Err(bad(path, "u32 samples: face images are half or float")),
    };
    let n = size.area();
    let ds = data_type.size();
    let mut raw = vec![0u8; n * channels * ds];
    for (c, samples) in picked.iter().enumerate() {
        let mut put = |i: usize, b: &[u8]| {
            let o = (i * channels + c) * ds;
            raw[o..o + ds].copy_from_slice(b);
        };
        match (data_type, samples) {
            (DataType::Half, FlatSamples::F16(v)) if v.len() == n => {
                for (i, x) in v.iter().enumerate() {
                    put(i, &x.to_bits().to_le_bytes());
                }
            }
            (DataType::F32, FlatSamples::F32(v)) if v.len() == n => {
                for (i, x) in v.iter().enumerate() {
                    put(i, &x.to_le_bytes());
                }
            }
            _ => {
                return Err(bad(
                    path,
                    "channels of different sample types (all half or all float)",
                ))
            }
        }
    }
    let row = res.u() * channels * ds;
    Ok(Decoded {
        res,
        kind: Kind {
            data_type,
            channels,
            alpha: order.last() == Some(&"A"),
        },
        texels: flip_rows(&raw, row),
    })
}

/// The image files of a faces directory by face id, with the padding export would use for
/// names. Errors: an image named other than by a face id, two images for one id.
/// The data type, channel count and alpha of a folder's images as [`read`] would take them
/// without a `faces.json`: those of the image of the lowest face id (decoded alone). `None`
/// for a folder without images. What `convert --compress` checks before any other work.
pub fn first_image_format(dir: &Path) -> Result<Option<(DataType, usize, bool)>, FacesError> {
    let Some(path) = list(dir)?.into_values().next() else {
        return Ok(None);
    };
    let k = decode(&path)?.kind;
    Ok(Some((k.data_type, k.channels, k.alpha)))
}

pub fn list(dir: &Path) -> Result<BTreeMap<u32, PathBuf>, FacesError> {
    let rd = std::fs::read_dir(dir).map_err(io_err(dir))?;
    let mut out: BTreeMap<u32, PathBuf> = BTreeMap::new();
    for e in rd {
        let e = e.map_err(io_err(dir))?;
        let p = e.path();
        let ext = p
            .extension()
            .and_then(|x| x.to_str())
            .map(str::to_ascii_lowercase);
        if !matches!(ext.as_deref(), Some("png" | "exr")) {
            continue;
        }
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let id = (!stem.is_empty() && stem.bytes().all(|b| b.is_ascii_digit()))
            .then(|| stem.parse::<u32>().ok())
            .flatten()
            .ok_or_else(|| bad(&p, "a face image must be named by its face id (e.g. 0.png)"))?;
        if let Some(first) = out.insert(id, p.clone()) {
            return Err(bad(
                &p,
                format!(
                    "a second image for face {id} (the other is {})",
                    first.display()
                ),
            ));
        }
    }
    Ok(out)
}

/// A faces directory read back against a mesh's Ptex faces.
pub struct FaceImages {
    pub spec: TextureSpec,
    /// Per face id: resolution and texels in Ptex order (little-endian, interleaved, row 0 =
    /// v = 0).
    pub faces: Vec<(Res, Vec<u8>)>,
    /// The image files in face id order (what was read, for hashes and depfiles).
    pub files: Vec<PathBuf>,
}

/// The image files of `dir` for `nfaces` faces, in id order. Errors name the first missing
/// file (as export would have named it) or an image of a face the mesh lacks.
pub fn files_for(dir: &Path, nfaces: usize, mesh_name: &str) -> Result<Vec<PathBuf>, FacesError> {
    let mut found = list(dir)?;
    if let Some((&id, p)) = found.range(nfaces as u32..).next() {
        return Err(bad(
            p,
            format!("face {id}, but {mesh_name} has {nfaces} Ptex faces"),
        ));
    }
    let ext = found
        .values()
        .next()
        .and_then(|p| p.extension())
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "png".into());
    let width = digits(nfaces);
    (0..nfaces as u32)
        .map(|id| {
            found.remove(&id).ok_or_else(|| {
                bad(
                    &dir.join(format!("{id:0width$}.{ext}")),
                    format!(
                        "missing: the image of face {id} ({mesh_name} has {nfaces} Ptex faces)"
                    ),
                )
            })
        })
        .collect()
}

/// Digits of the largest id of `n` faces (at least 1).
#[doc(hidden)] // pub for export (ptexpack::input::faces_export), not an API
pub fn digits(n: usize) -> usize {
    n.saturating_sub(1).max(1).to_string().len()
}

/// Reads every face image for `topo`'s faces: all of one kind, that of `faces.json` where
/// there is one. `mesh_name` names the mesh in errors.
pub fn read(
    dir: &Path,
    topo: &Topology,
    spec: Option<&TextureSpec>,
    mesh_name: &str,
) -> Result<FaceImages, FacesError> {
    let files = files_for(dir, topo.face_count(), mesh_name)?;
    let decoded: Vec<Decoded> = files
        .par_iter()
        .map(|p| decode(p))
        .collect::<Result<_, _>>()?;
    let first = decoded.first().map(|d| d.kind);
    let mut faces = Vec::with_capacity(decoded.len());
    for (d, path) in decoded.into_iter().zip(&files) {
        let want = match spec {
            Some(s) => Some((s.data_type, s.nchannels)),
            None => first.map(|k| (k.data_type, k.channels)),
        };
        if want != Some((d.kind.data_type, d.kind.channels)) {
            let what = match spec {
                Some(s) => format!(
                    "{} with {} channels, but {SPEC_FILE} says {} with {}",
                    d.kind.data_type.name(),
                    d.kind.channels,
                    s.data_type.name(),
                    s.nchannels
                ),
                None => format!(
                    "{}, but face 0 ({}) is {}",
                    d.kind.describe(),
                    files[0].display(),
                    first.map(Kind::describe).unwrap_or_default()
                ),
            };
            return Err(bad(path, what));
        }
        if topo.mesh_type == MeshType::Triangle && d.res.ulog2 != d.res.vlog2 {
            return Err(bad(
                path,
                format!(
                    "{}x{}: a triangle-mesh face is square",
                    d.res.u(),
                    d.res.v()
                ),
            ));
        }
        faces.push((d.res, d.texels));
    }
    let spec = match (spec, first) {
        (Some(s), _) => *s,
        (None, Some(k)) => {
            let mut s = TextureSpec::new(topo.mesh_type, k.data_type, k.channels);
            s.alpha_channel = k.alpha.then_some(k.channels - 1);
            s
        }
        // No faces at all: the mesh has none, which Topology refuses; keep this total.
        (None, None) => TextureSpec::new(topo.mesh_type, DataType::U8, 3),
    };
    Ok(FaceImages { spec, faces, files })
}

/// Refuses an export directory that exists and holds something (or is not a directory).
pub fn check_out_dir(dir: &Path) -> Result<(), FacesError> {
    let out = |what: &str| FacesError::Output {
        path: dir.to_path_buf(),
        what: what.into(),
    };
    match std::fs::read_dir(dir) {
        Ok(mut rd) => {
            if rd.next().is_some() {
                return Err(out(
                    "exists and is not empty (export writes a new directory)",
                ));
            }
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(e) if e.kind() == io::ErrorKind::NotADirectory => {
            return Err(out("exists and is not a directory"))
        }
        Err(e) => return Err(io_err(dir)(e)),
    }
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        return Err(out("its parent directory does not exist"));
    }
    Ok(())
}
