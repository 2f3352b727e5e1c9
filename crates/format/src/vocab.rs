//! The closed vocabularies of ptexpack's options and output: runtimes, storage and colour
//! space, container, level-0 reconstruction, block compression and its effort. Each value has
//! one name (what the flags take, the manifest records and the verifier reads), `name()` and
//! `FromStr` both ways.

use std::fmt;
use std::str::FromStr;

/// A runtime the converter can emit data for (DESIGN §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Runtime {
    /// Toth 2013 with Purnomo corner-sampled level 0 (§4.1, §4.2).
    Discard,
    /// Discard with plain cell-centred data (the magnification Achilles heel, §4.1).
    DiscardPlain,
    /// The discard family without the blur (docs/output-format.md §7): the own face's cell-centred texels, blended
    /// within half a texel of each edge towards the edge's shared function, stored once per
    /// edge at the finer side's resolution.
    Banded,
    /// McDonald 2013: per-class arrays plus the per-face neighbour table (§4.3).
    Traverse,
    /// Traverse with the diagonal faces at valence-4 corners in an extra table.
    TraverseCorners,
    /// McDonald & Burley 2011: one-texel borders copied from the neighbours (§4.4).
    Bordered,
    /// Faces packed edge to edge into atlas pages, no border (§4.4).
    Naive,
    /// A conventional UV atlas: the faces unwrapped by xatlas at the Ptex data's texel
    /// density, padded charts, ordinary sampling (the baseline a pipeline would otherwise use).
    Atlas,
}

impl Runtime {
    /// The Ptex runtimes and the per-face baselines (what `--runtime` lists by default in
    /// tools that try everything).
    pub const ALL: [Runtime; 7] = [
        Runtime::Discard,
        Runtime::DiscardPlain,
        Runtime::Banded,
        Runtime::Traverse,
        Runtime::TraverseCorners,
        Runtime::Bordered,
        Runtime::Naive,
    ];
    /// [`ALL`](Self::ALL) and the conventional atlas, which re-unwraps the mesh (and so can
    /// refuse meshes with no area that the per-face runtimes take).
    pub const EVERY: [Runtime; 8] = [
        Runtime::Discard,
        Runtime::DiscardPlain,
        Runtime::Banded,
        Runtime::Traverse,
        Runtime::TraverseCorners,
        Runtime::Bordered,
        Runtime::Naive,
        Runtime::Atlas,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Runtime::Discard => "discard",
            Runtime::DiscardPlain => "discard-plain",
            Runtime::Banded => "banded",
            Runtime::Traverse => "traverse",
            Runtime::TraverseCorners => "traverse-corners",
            Runtime::Bordered => "bordered",
            Runtime::Naive => "naive",
            Runtime::Atlas => "atlas",
        }
    }
}

impl fmt::Display for Runtime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Runtime {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Runtime::EVERY
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Runtime::EVERY.iter().map(|r| r.name()).collect();
                format!("unknown runtime {s:?} (one of: {})", names.join(", "))
            })
    }
}

/// Storage of non-8-bit sources (u16, half, f32): 8-bit sources always stay RGBA8.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FloatFormat {
    #[default]
    F16,
    F32,
}

/// How 8-bit colour channels are encoded in the source (`--color-space`). With
/// [`Srgb`](ColorSpace::Srgb) they are decoded with the sRGB EOTF before any filtering and
/// stored with the OETF into RGBA8 sRGB arrays; alpha (and coverage) is linear either way, as
/// a GPU decodes only the RGB of an sRGB format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorSpace {
    #[default]
    Linear,
    Srgb,
}

impl ColorSpace {
    pub fn name(self) -> &'static str {
        match self {
            ColorSpace::Linear => "linear",
            ColorSpace::Srgb => "srgb",
        }
    }
}

impl FromStr for ColorSpace {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "linear" => Ok(ColorSpace::Linear),
            "srgb" => Ok(ColorSpace::Srgb),
            _ => Err(format!("unknown colour space {s:?} (one of: linear, srgb)")),
        }
    }
}

/// Texture container of the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutputFormat {
    #[default]
    Ktx2,
    /// PNG/EXR debug images (one per class and level, slices stacked).
    Png,
}

/// How interior samples of the corner-sampled level 0 are reconstructed from the cell-centred
/// texels (DESIGN §4.2). Each is a separable 4-tap kernel at the half-texel positions where
/// corner samples sit; the neighbours' texels supply the taps beyond the face edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reconstruction {
    /// The 2×2 average (bilinear interpolation at a vertex): the blur the design warns about.
    /// Kept as the baseline the tests measure against.
    Box2,
    /// Catmull-Rom (−1, 9, 9, −1)/16: exact for point-sampled cubics.
    CatmullRom,
    /// (−1, 7, 7, −1)/12: the point value at a cell interface from cell *averages*, exact for
    /// area-averaged cubics (the finite-volume interface formula). Ptex texels are area
    /// averages (its own reductions box-filter them), so this is the default.
    #[default]
    CellAverage,
}

impl Reconstruction {
    /// Weights of the cells at offsets −2, −1, 0, +1 from the sample's half-texel position.
    pub fn weights(self) -> [f32; 4] {
        match self {
            Reconstruction::Box2 => [0.0, 0.5, 0.5, 0.0],
            Reconstruction::CatmullRom => [-1.0 / 16.0, 9.0 / 16.0, 9.0 / 16.0, -1.0 / 16.0],
            Reconstruction::CellAverage => [-1.0 / 12.0, 7.0 / 12.0, 7.0 / 12.0, -1.0 / 12.0],
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Reconstruction::Box2 => "box2",
            Reconstruction::CatmullRom => "catmull-rom",
            Reconstruction::CellAverage => "cell-average-cubic",
        }
    }
}

/// Block compression of the texture arrays (`--compress`, the converter's `encode::bc`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// Arrays stored as they are (RGBA8 / RGBA16F / RGBA32F / R8).
    #[default]
    None,
    /// Per array from what it holds: 8-bit colour → BC7, grey 8-bit (rg8unorm) → BC5,
    /// HDR colour → BC6H (coverage in one-arrays), one-arrays → BC4.
    Auto,
    Bc7,
    Bc1,
    Bc4,
    Bc5,
    Bc6h,
}

impl Compression {
    pub const ALL: [Compression; 7] = [
        Compression::None,
        Compression::Auto,
        Compression::Bc7,
        Compression::Bc1,
        Compression::Bc4,
        Compression::Bc5,
        Compression::Bc6h,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::Auto => "auto",
            Compression::Bc7 => "bc7",
            Compression::Bc1 => "bc1",
            Compression::Bc4 => "bc4",
            Compression::Bc5 => "bc5",
            Compression::Bc6h => "bc6h",
        }
    }
}

impl FromStr for Compression {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Compression::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Compression::ALL.iter().map(|c| c.name()).collect();
                format!("unknown compression {s:?} (one of: {})", names.join(", "))
            })
    }
}

/// Encoder effort of the BC7 / BC6H kernels (`--bc-quality`): intel_tex_2's settings of the
/// same names (BC6H has no ultra-fast; it uses very-fast there). BC1 and BC4 have one setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, PartialOrd, Ord)]
pub enum BcQuality {
    UltraFast,
    VeryFast,
    #[default]
    Fast,
    Basic,
    Slow,
}

impl BcQuality {
    pub const ALL: [BcQuality; 5] = [
        BcQuality::UltraFast,
        BcQuality::VeryFast,
        BcQuality::Fast,
        BcQuality::Basic,
        BcQuality::Slow,
    ];
    pub fn name(self) -> &'static str {
        match self {
            BcQuality::UltraFast => "ultra-fast",
            BcQuality::VeryFast => "very-fast",
            BcQuality::Fast => "fast",
            BcQuality::Basic => "basic",
            BcQuality::Slow => "slow",
        }
    }
}

impl FromStr for BcQuality {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        BcQuality::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = BcQuality::ALL.iter().map(|c| c.name()).collect();
                format!("unknown BC quality {s:?} (one of: {})", names.join(", "))
            })
    }
}
