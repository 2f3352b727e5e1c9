//! The closed vocabularies of ptexpack's options and output, each declared once: runtimes,
//! array kinds, texel formats, coverage, colour space, storage and container, level-0
//! reconstruction, block compression and its effort, and the manifest's own small ones (input
//! roles, where the mesh came from, the source's data type, table field types, endianness).
//!
//! Each value has one name: what the flags take (`clap::ValueEnum`, behind the `clap`
//! feature), what the manifest records (serde), what `name()`, `Display` and `FromStr` give
//! and take. The `vocabulary!` macro writes all of those from one list, so they cannot
//! drift apart; `ALL` lists every value in declaration order.

use std::fmt;
use std::str::FromStr;

/// Declares a closed vocabulary: the enum with one name per value, `ALL`, `name()`,
/// `Display`, `FromStr` (errors "unknown WHAT "x" (one of: …)"), serde (the names as
/// strings) and, with the `clap` feature, `clap::ValueEnum` (the names as flag values, no
/// per-value help: each flag's doc comment says what its values mean).
macro_rules! vocabulary {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal ),+ $(,)?
        }
        what = $what:literal;
    ) => {
        $(#[$meta])*
        #[derive(
            Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord,
            serde::Serialize, serde::Deserialize,
        )]
        $vis enum $name {
            $( $(#[$vmeta])* #[serde(rename = $text)] $variant, )+
        }

        impl $name {
            /// Every value, in declaration order.
            pub const ALL: [$name; [$($text),+].len()] = [$($name::$variant),+];
            /// The value's one name (flags, manifest, messages).
            pub fn name(self) -> &'static str {
                match self {
                    $( $name::$variant => $text, )+
                }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.pad(self.name())
            }
        }

        impl FromStr for $name {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                Self::ALL.into_iter().find(|v| v.name() == s).ok_or_else(|| {
                    let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                    format!("unknown {} {s:?} (one of: {})", $what, names.join(", "))
                })
            }
        }

        #[cfg(feature = "clap")]
        impl clap::ValueEnum for $name {
            fn value_variants<'a>() -> &'a [Self] {
                &Self::ALL
            }
            fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
                Some(clap::builder::PossibleValue::new(self.name()))
            }
        }
    };
}

vocabulary! {
    /// A runtime the converter can emit data for and the verifier renders (DESIGN §4). The
    /// declaration order is the output order (manifest `runtimes`, `settings.runtimes`).
    pub enum Runtime {
        /// Toth 2013 with Purnomo corner-sampled level 0 (§4.1, §4.2).
        Discard = "discard",
        /// Discard with plain cell-centred data (the magnification Achilles heel, §4.1).
        DiscardPlain = "discard-plain",
        /// The discard family without the blur (docs/output-format.md §7): the own face's
        /// cell-centred texels, blended within half a texel of each edge towards the edge's
        /// shared function, stored once per edge at the finer side's resolution.
        Banded = "banded",
        /// McDonald 2013: per-class arrays plus the per-face neighbour table (§4.3).
        Traverse = "traverse",
        /// Traverse with the diagonal faces at valence-4 corners in an extra table.
        TraverseCorners = "traverse-corners",
        /// McDonald & Burley 2011: one-texel borders copied from the neighbours (§4.4).
        Bordered = "bordered",
        /// Faces packed edge to edge into atlas pages, no border (§4.4).
        Naive = "naive",
        /// A conventional UV atlas: the faces unwrapped by xatlas at the Ptex data's texel
        /// density, padded charts, ordinary sampling (the baseline a pipeline would otherwise
        /// use).
        Atlas = "atlas",
    }
    what = "runtime";
}

impl Runtime {
    /// Traverse or traverse with corners: the runtimes that read the neighbour tables.
    pub fn is_traverse(self) -> bool {
        matches!(self, Runtime::Traverse | Runtime::TraverseCorners)
    }
    /// False only for [`Atlas`](Runtime::Atlas), which unwraps the mesh again (and so can
    /// refuse meshes with no area that the runtimes reading Ptex faces take).
    pub fn reads_ptex_faces(self) -> bool {
        self != Runtime::Atlas
    }
    /// The runtimes that [read the Ptex faces](Runtime::reads_ptex_faces): [`ALL`](Self::ALL)
    /// but the atlas.
    pub fn per_face() -> Vec<Runtime> {
        Self::ALL
            .into_iter()
            .filter(|r| r.reads_ptex_faces())
            .collect()
    }
}

vocabulary! {
    /// What a texture array holds (manifest `arrays[].kind`).
    pub enum ArrayKind {
        /// Corner-sampled level 0 ((2^u+1) × (2^v+1)), mapped levels: discard.
        Corner = "corner",
        /// Cell-centred 2^u × 2^v with box mips: discard-plain, traverse.
        Cell = "cell",
        /// (2^u+2) × (2^v+2) with one-texel neighbour borders: bordered.
        Bordered = "bordered",
        /// One slice of ones per class (coverage where A holds a real alpha).
        CornerOne = "corner-one",
        CellOne = "cell-one",
        /// Naive atlas pages (faces edge to edge).
        Page = "page",
        /// The conventional UV atlas (xatlas unwrap, padded charts): atlas.
        Atlas = "atlas",
        /// The banded runtime's edge functions: every edge's chain of samples, one after
        /// another in rows (one layer, one level).
        Band = "band",
        /// Pages of the cell-centred faces with their levels (`--layout pages`).
        CellPages = "cell-pages",
        /// Pages of the corner-sampled faces with their levels.
        CornerPages = "corner-pages",
        /// Pages of the bordered faces with their levels.
        BorderedPages = "bordered-pages",
        /// The naive atlas pages as the layers of one array (`--layout pages`).
        NaivePages = "naive-pages",
    }
    what = "array kind";
}

impl ArrayKind {
    /// What an array of this kind holds, in words (manifest `arrays[].holds`).
    pub fn holds(self) -> &'static str {
        match self {
            ArrayKind::Corner => "corner-sampled colour (Purnomo level 0, mapped levels); coverage in A unless a one-array is listed",
            ArrayKind::Cell => "cell-centred colour at the planned resolution with box mips; coverage in A unless a one-array is listed",
            ArrayKind::Bordered => "colour with a one-texel border copied from the neighbours",
            ArrayKind::CornerOne => "coverage: one slice of ones for the corner-sampled class",
            ArrayKind::CellOne => "coverage: one slice of ones for the cell-centred class",
            ArrayKind::Page => "naive atlas page: faces edge to edge, no border",
            ArrayKind::Atlas => "conventional UV atlas: xatlas charts at the Ptex texel density, padding dilated from the charts; sampled with mesh.glb's TEXCOORD_1",
            ArrayKind::Band => "edge functions of the banded runtime: each edge's chain of samples at the finer side's resolution, row-major, read by index through the bands table",
            ArrayKind::CellPages => "pages of cell-centred colour: each face's levels in one rectangle of a layer (level 0, its levels beside it), located by the pages table; coverage in A unless premultiplied",
            ArrayKind::CornerPages => "pages of corner-sampled colour (Purnomo level 0, mapped levels): each face's levels in one rectangle of a layer, located by the pages table",
            ArrayKind::BorderedPages => "pages of bordered colour: each face's levels in one rectangle of a layer, located by the pages table",
            ArrayKind::NaivePages => "naive atlas pages as the layers of one array: faces edge to edge at their naive_rects, no border",
        }
    }
    /// The coverage one-arrays.
    pub fn is_one(self) -> bool {
        matches!(self, ArrayKind::CornerOne | ArrayKind::CellOne)
    }
    /// The page arrays of `--layout pages` (every face's levels in rectangles of layers).
    pub fn is_pages(self) -> bool {
        matches!(
            self,
            ArrayKind::CellPages
                | ArrayKind::CornerPages
                | ArrayKind::BorderedPages
                | ArrayKind::NaivePages
        )
    }
    /// Corner-sampled level 0 (`corner` and `corner-one`).
    pub fn is_corner_sampled(self) -> bool {
        matches!(self, ArrayKind::Corner | ArrayKind::CornerOne)
    }
}

vocabulary! {
    /// Storage format of a texture array (manifest `texel_format` and `arrays[].format`), with
    /// its `VkFormat` (what a KTX2 file carries). All little-endian, channels in the order of
    /// the name. 8-bit sources stay 8-bit, 16-bit and float sources go to 16F or 32F
    /// (DESIGN §5); one-channel (grey) sources take the two-channel formats (the value in R,
    /// in G what A holds in the RGBA formats); the block formats are `--compress`'s.
    pub enum TexelFormat {
        /// `VK_FORMAT_R8_UNORM` (9): single-channel coverage (the "one" arrays).
        R8Unorm = "r8unorm",
        /// `VK_FORMAT_R8G8B8A8_UNORM` (37).
        Rgba8Unorm = "rgba8unorm",
        /// `VK_FORMAT_R8G8B8A8_SRGB` (43): RGB sRGB-encoded, alpha linear.
        #[serde(alias = "rgba8unorm-srgb")]
        Rgba8Srgb = "rgba8srgb",
        /// `VK_FORMAT_R16G16B16A16_UNORM` (91): written by the KTX2 writer for callers; the
        /// converter stores 16-bit sources as half floats.
        Rgba16Unorm = "rgba16unorm",
        /// `VK_FORMAT_R16G16B16A16_SFLOAT` (97): IEEE half floats.
        Rgba16Float = "rgba16float",
        /// `VK_FORMAT_R32G32B32A32_SFLOAT` (109).
        Rgba32Float = "rgba32float",
        /// `VK_FORMAT_R8G8_UNORM` (16).
        Rg8Unorm = "rg8unorm",
        /// `VK_FORMAT_R16G16_SFLOAT` (83).
        Rg16Float = "rg16float",
        /// `VK_FORMAT_R32G32_SFLOAT` (103).
        Rg32Float = "rg32float",
        /// Block-compressed formats: 4×4 texel blocks of 8 or 16 bytes.
        /// `VK_FORMAT_BC1_RGBA_UNORM_BLOCK` (133): RGB 5:6:5 endpoints, opaque blocks only here.
        Bc1Unorm = "bc1unorm",
        /// `VK_FORMAT_BC1_RGBA_SRGB_BLOCK` (134).
        Bc1Srgb = "bc1srgb",
        /// `VK_FORMAT_BC4_UNORM_BLOCK` (139): one channel (the coverage one-arrays).
        Bc4Unorm = "bc4unorm",
        /// `VK_FORMAT_BC5_UNORM_BLOCK` (141): two channels (grey 8-bit sources).
        Bc5Unorm = "bc5unorm",
        /// `VK_FORMAT_BC6H_UFLOAT_BLOCK` (143): RGB half floats ≥ 0, no alpha.
        Bc6hUfloat = "bc6hufloat",
        /// `VK_FORMAT_BC7_UNORM_BLOCK` (145).
        Bc7Unorm = "bc7unorm",
        /// `VK_FORMAT_BC7_SRGB_BLOCK` (146): RGB sRGB-encoded, alpha linear.
        Bc7Srgb = "bc7srgb",
    }
    what = "texel format";
}

impl TexelFormat {
    /// The formats that hold texels (1×1 blocks): every format but the block formats.
    pub const UNCOMPRESSED: [TexelFormat; 9] = [
        TexelFormat::R8Unorm,
        TexelFormat::Rgba8Unorm,
        TexelFormat::Rgba8Srgb,
        TexelFormat::Rgba16Unorm,
        TexelFormat::Rgba16Float,
        TexelFormat::Rgba32Float,
        TexelFormat::Rg8Unorm,
        TexelFormat::Rg16Float,
        TexelFormat::Rg32Float,
    ];

    /// The 4×4 block-compressed formats.
    pub const BLOCK_COMPRESSED: [TexelFormat; 7] = [
        TexelFormat::Bc1Unorm,
        TexelFormat::Bc1Srgb,
        TexelFormat::Bc4Unorm,
        TexelFormat::Bc5Unorm,
        TexelFormat::Bc6hUfloat,
        TexelFormat::Bc7Unorm,
        TexelFormat::Bc7Srgb,
    ];

    /// The `VkFormat` value (KTX2's `vkFormat`).
    pub fn vk_format(self) -> u32 {
        match self {
            TexelFormat::R8Unorm => 9,
            TexelFormat::Rgba8Unorm => 37,
            TexelFormat::Rgba8Srgb => 43,
            TexelFormat::Rgba16Unorm => 91,
            TexelFormat::Rgba16Float => 97,
            TexelFormat::Rgba32Float => 109,
            TexelFormat::Rg8Unorm => 16,
            TexelFormat::Rg16Float => 83,
            TexelFormat::Rg32Float => 103,
            TexelFormat::Bc1Unorm => 133,
            TexelFormat::Bc1Srgb => 134,
            TexelFormat::Bc4Unorm => 139,
            TexelFormat::Bc5Unorm => 141,
            TexelFormat::Bc6hUfloat => 143,
            TexelFormat::Bc7Unorm => 145,
            TexelFormat::Bc7Srgb => 146,
        }
    }

    /// True for the 4×4 block formats.
    pub fn is_block_compressed(self) -> bool {
        Self::BLOCK_COMPRESSED.contains(&self)
    }

    /// Texel block side: 4 for the block formats, else 1.
    pub fn block_side(self) -> u32 {
        if self.is_block_compressed() {
            4
        } else {
            1
        }
    }

    /// Bytes of one texel, or of one 4×4 block of the block formats.
    pub fn bytes(self) -> usize {
        match self {
            TexelFormat::R8Unorm => 1,
            TexelFormat::Rg8Unorm => 2,
            TexelFormat::Rgba8Unorm | TexelFormat::Rgba8Srgb | TexelFormat::Rg16Float => 4,
            TexelFormat::Rgba16Unorm | TexelFormat::Rgba16Float | TexelFormat::Rg32Float => 8,
            TexelFormat::Rgba32Float => 16,
            TexelFormat::Bc1Unorm | TexelFormat::Bc1Srgb | TexelFormat::Bc4Unorm => 8,
            TexelFormat::Bc5Unorm
            | TexelFormat::Bc6hUfloat
            | TexelFormat::Bc7Unorm
            | TexelFormat::Bc7Srgb => 16,
        }
    }

    /// Bytes of one w × h image of this format (whole blocks: a level smaller than a block
    /// still takes one, as Vulkan and KTX2 lay them out).
    pub fn image_bytes(self, w: u32, h: u32) -> u64 {
        let b = self.block_side();
        w.div_ceil(b) as u64 * h.div_ceil(b) as u64 * self.bytes() as u64
    }

    /// Channels per texel (1, 2 or 4; BC1/BC6H/BC7 count as 4: what a shader reads).
    pub fn channels(self) -> usize {
        match self {
            TexelFormat::R8Unorm | TexelFormat::Bc4Unorm => 1,
            TexelFormat::Rg8Unorm
            | TexelFormat::Rg16Float
            | TexelFormat::Rg32Float
            | TexelFormat::Bc5Unorm => 2,
            _ => 4,
        }
    }

    /// Bytes per channel of the texel formats (KTX2's `typeSize`; 1 for the block formats).
    pub fn component_bytes(self) -> u32 {
        match self {
            TexelFormat::Rgba16Unorm | TexelFormat::Rgba16Float | TexelFormat::Rg16Float => 2,
            TexelFormat::Rgba32Float | TexelFormat::Rg32Float => 4,
            _ => 1,
        }
    }

    /// A grey value in R and the alpha role in G (the two-channel formats, BC5 included).
    pub fn is_grey(self) -> bool {
        self.channels() == 2
    }

    /// The two-channel format of the same precision (for one-channel sources), where the
    /// GPU has one: 8-bit sRGB has no two-channel format in WebGPU, so it stays RGBA.
    pub fn grey(self) -> TexelFormat {
        match self {
            TexelFormat::Rgba8Unorm => TexelFormat::Rg8Unorm,
            TexelFormat::Rgba16Float => TexelFormat::Rg16Float,
            TexelFormat::Rgba32Float => TexelFormat::Rg32Float,
            f => f,
        }
    }

    /// Float channels (half, single, BC6H).
    pub fn is_float(self) -> bool {
        matches!(
            self,
            TexelFormat::Rgba16Float
                | TexelFormat::Rgba32Float
                | TexelFormat::Rg16Float
                | TexelFormat::Rg32Float
                | TexelFormat::Bc6hUfloat
        )
    }

    /// 32-bit float channels (filterable on a GPU only with `FLOAT32_FILTERABLE`).
    pub fn is_float32(self) -> bool {
        matches!(self, TexelFormat::Rgba32Float | TexelFormat::Rg32Float)
    }

    /// RGB sRGB-encoded (alpha linear).
    pub fn is_srgb(self) -> bool {
        matches!(
            self,
            TexelFormat::Rgba8Srgb | TexelFormat::Bc1Srgb | TexelFormat::Bc7Srgb
        )
    }

    /// One unit of the storage precision at value `x` (for tolerances); the block formats
    /// as the texel format they encode.
    pub fn unit(self, x: f32) -> f32 {
        match self {
            TexelFormat::Rgba8Srgb | TexelFormat::Bc1Srgb | TexelFormat::Bc7Srgb => {
                // The wider of the sRGB steps on either side of x's code (alpha's step,
                // 1/255, at least: the unit does not know the channel).
                let d = &crate::srgb::tables().decode;
                let s = crate::srgb::encode(x) as usize;
                let up = d[(s + 1).min(255)] - d[s];
                let down = d[s] - d[s.saturating_sub(1)];
                up.max(down).max(1.0 / 255.0)
            }
            TexelFormat::Rgba16Unorm => 1.0 / 65535.0,
            TexelFormat::Rgba16Float | TexelFormat::Rg16Float | TexelFormat::Bc6hUfloat => {
                (x.abs().max(6.1e-5)) * (1.0 / 1024.0)
            }
            TexelFormat::Rgba32Float | TexelFormat::Rg32Float => {
                (x.abs().max(1e-30)) * f32::EPSILON
            }
            _ => 1.0 / 255.0,
        }
    }
}

vocabulary! {
    /// Where the coverage is (manifest `coverage`).
    pub enum Coverage {
        /// In A (in G of the two-channel grey formats).
        Alpha = "alpha",
        /// A (or G) holds a real alpha, or no channel is free; coverage comes from the
        /// one-arrays.
        OneArrays = "one-arrays",
    }
    what = "coverage";
}

vocabulary! {
    /// Storage of non-8-bit sources (u16, half, f32): 8-bit sources always stay 8-bit.
    #[derive(Default)]
    pub enum FloatFormat {
        #[default]
        F16 = "f16",
        F32 = "f32",
    }
    what = "float storage";
}

vocabulary! {
    /// How 8-bit colour channels are encoded in the source (`--color-space`). With
    /// [`Srgb`](ColorSpace::Srgb) they are decoded with the sRGB EOTF before any filtering
    /// and stored with the OETF into RGBA8 sRGB arrays; alpha (and coverage) is linear either
    /// way, as a GPU decodes only the RGB of an sRGB format.
    #[derive(Default)]
    pub enum ColorSpace {
        #[default]
        Linear = "linear",
        Srgb = "srgb",
    }
    what = "colour space";
}

vocabulary! {
    /// How a runtime's faces lie in its textures (`--layout`; manifest `runtimes[].layout`).
    #[derive(Default)]
    pub enum Layout {
        /// One 2D array per resolution class, one face per layer, each with its own mip
        /// chain: bound and drawn class by class (traverse binds every class at once).
        #[default]
        Classes = "classes",
        /// Every face's levels in rectangles of a few 2D array layers ("pages", one level
        /// each), located by the `pages` table: any class count within two textures and one
        /// draw per asset; lookups are clamped to the face's rectangle and filtered between
        /// levels in the shader.
        Pages = "pages",
    }
    what = "layout";
}

impl Layout {
    /// The default (so the manifest leaves it out).
    pub fn is_classes(&self) -> bool {
        *self == Layout::Classes
    }
}

vocabulary! {
    /// Texture container of the output (`--format`; manifest `settings.container`).
    #[derive(Default)]
    pub enum OutputFormat {
        #[default]
        Ktx2 = "ktx2",
        /// PNG/EXR debug images (one per class and level, slices stacked).
        Png = "png",
    }
    what = "container";
}

vocabulary! {
    /// How interior samples of the corner-sampled level 0 are reconstructed from the
    /// cell-centred texels (DESIGN §4.2). Each is a separable 4-tap kernel at the half-texel
    /// positions where corner samples sit; the neighbours' texels supply the taps beyond the
    /// face edge.
    #[derive(Default)]
    pub enum Reconstruction {
        /// The 2×2 average (bilinear interpolation at a vertex): the blur the design warns
        /// about. Kept as the baseline the tests measure against.
        Box2 = "box2",
        /// Catmull-Rom (−1, 9, 9, −1)/16: exact for point-sampled cubics.
        CatmullRom = "catmull-rom",
        /// (−1, 7, 7, −1)/12: the point value at a cell interface from cell *averages*, exact
        /// for area-averaged cubics (the finite-volume interface formula). Ptex texels are
        /// area averages (its own reductions box-filter them), so this is the default.
        #[default]
        CellAverage = "cell-average-cubic",
    }
    what = "reconstruction";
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
}

vocabulary! {
    /// Block compression of the texture arrays (`--compress`, the converter's `encode::bc`).
    #[derive(Default)]
    pub enum Compression {
        /// Arrays stored as they are (RGBA8 / RGBA16F / RGBA32F / R8).
        #[default]
        None = "none",
        /// Per array from what it holds: 8-bit colour → BC7, grey 8-bit (rg8unorm) → BC5,
        /// HDR colour → BC6H (coverage in one-arrays), one-arrays → BC4.
        Auto = "auto",
        Bc7 = "bc7",
        Bc1 = "bc1",
        Bc4 = "bc4",
        Bc5 = "bc5",
        Bc6h = "bc6h",
    }
    what = "compression";
}

vocabulary! {
    /// Encoder effort of the BC7 / BC6H kernels (`--bc-quality`): intel_tex_2's settings of
    /// the same names (BC6H has no ultra-fast; it uses very-fast there). BC1 and BC4 have one
    /// setting.
    #[derive(Default)]
    pub enum BcQuality {
        UltraFast = "ultra-fast",
        VeryFast = "very-fast",
        #[default]
        Fast = "fast",
        Basic = "basic",
        Slow = "slow",
    }
    what = "BC quality";
}

vocabulary! {
    /// The source's channel type as the manifest records it (`source.data_type`): the Ptex
    /// data types (`ptex::format::DataType`, a crate an engine reading the output need not
    /// link), by the names Ptex gives them.
    pub enum DataType {
        Uint8 = "uint8",
        Uint16 = "uint16",
        Float16 = "float16",
        Float32 = "float32",
    }
    what = "data type";
}

vocabulary! {
    /// What an input file of a conversion was (manifest `inputs[].role`).
    pub enum InputRole {
        /// The .ptx with the texels.
        Ptex = "ptex",
        /// A directory of per-face images (`convert --faces DIR`) instead of a .ptx.
        Faces = "faces",
        /// The mesh file.
        Mesh = "mesh",
        /// The VIEWS.json of a view budget (`--views`).
        Views = "views",
    }
    what = "input role";
}

vocabulary! {
    /// Where the mesh of a conversion came from (manifest `mesh`).
    pub enum MeshOrigin {
        /// A mesh file (the "mesh" input).
        File = "file",
        /// The .ptx's standard mesh meta keys.
        PtexMeta = "ptex meta data",
    }
    what = "mesh origin";
}

vocabulary! {
    /// The type of a table field, as the manifest names it (`tables[].fields[].type`).
    pub enum FieldType {
        U8 = "u8",
        U16 = "u16",
        U32 = "u32",
        I32 = "i32",
    }
    what = "field type";
}

impl FieldType {
    pub fn size(self) -> u32 {
        match self {
            Self::U8 => 1,
            Self::U16 => 2,
            Self::U32 | Self::I32 => 4,
        }
    }
}

vocabulary! {
    /// Byte order of the table files (`tables[].endianness`): little-endian, always.
    pub enum Endianness {
        Little = "little",
    }
    what = "endianness";
}
