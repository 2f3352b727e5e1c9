//! Every on-disk Ptex struct and enum in one place (ptex-format.md §3–§8, §14, §16), with the
//! little-endian encode/decode of each. The reader and the writer mirror each other around
//! these definitions, so a field changes here and both sides follow.

use std::fmt;

pub const MAGIC: u32 = 0x7865_7450; // "Ptex"
pub const HEADER_SIZE: usize = 64;
pub const EXT_HEADER_SIZE: usize = 40;
pub const FACE_INFO_SIZE: usize = 20;
pub const LEVEL_INFO_SIZE: usize = 16;
/// Faces larger than this (uncompressed bytes) are tiled by the writer (PtexIO.h TileSize).
pub const TILE_SIZE: usize = 65536;
/// Meta data items larger than this go to the large meta data section.
pub const META_DATA_THRESHOLD: usize = 1024;
/// Largest log2 resolution accepted per axis (ptex-format.md §19).
pub const MAX_RES_LOG2: i8 = 15;

/// Texel data type (Ptexture.h DataType).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DataType {
    U8 = 0,
    U16 = 1,
    Half = 2,
    F32 = 3,
}

impl DataType {
    pub fn from_u32(v: u32) -> Option<Self> {
        Some(match v {
            0 => Self::U8,
            1 => Self::U16,
            2 => Self::Half,
            3 => Self::F32,
            _ => return None,
        })
    }
    /// Bytes per channel value.
    pub fn size(self) -> usize {
        match self {
            Self::U8 => 1,
            Self::U16 | Self::Half => 2,
            Self::F32 => 4,
        }
    }
    /// The value that means 1.0 (255, 65535, 1, 1).
    pub fn one(self) -> f32 {
        match self {
            Self::U8 => 255.0,
            Self::U16 => 65535.0,
            Self::Half | Self::F32 => 1.0,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::U8 => "uint8",
            Self::U16 => "uint16",
            Self::Half => "float16",
            Self::F32 => "float32",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshType {
    Triangle = 0,
    Quad = 1,
}

impl MeshType {
    pub fn from_u32(v: u32) -> Option<Self> {
        match v {
            0 => Some(Self::Triangle),
            1 => Some(Self::Quad),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::Triangle => "triangle",
            Self::Quad => "quad",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BorderMode {
    Clamp = 0,
    Black = 1,
    Periodic = 2,
}

impl BorderMode {
    pub fn from_u16(v: u16) -> Option<Self> {
        Some(match v {
            0 => Self::Clamp,
            1 => Self::Black,
            2 => Self::Periodic,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::Clamp => "clamp",
            Self::Black => "black",
            Self::Periodic => "periodic",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EdgeFilterMode {
    None = 0,
    TanVec = 1,
}

impl EdgeFilterMode {
    pub fn from_u16(v: u16) -> Option<Self> {
        match v {
            0 => Some(Self::None),
            1 => Some(Self::TanVec),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::TanVec => "tanvec",
        }
    }
}

/// Face resolution as log2 per axis; on disk `ulog2 | vlog2 << 8`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Res {
    pub ulog2: i8,
    pub vlog2: i8,
}

impl Res {
    pub const fn new(ulog2: i8, vlog2: i8) -> Self {
        Self { ulog2, vlog2 }
    }
    /// Width in texels. Only meaningful for validated (0..=MAX_RES_LOG2) values.
    pub fn u(self) -> usize {
        1usize << self.ulog2.max(0)
    }
    pub fn v(self) -> usize {
        1usize << self.vlog2.max(0)
    }
    pub fn size(self) -> usize {
        self.u() * self.v()
    }
    pub fn is_valid(self) -> bool {
        (0..=MAX_RES_LOG2).contains(&self.ulog2) && (0..=MAX_RES_LOG2).contains(&self.vlog2)
    }
    pub fn swapped(self) -> Self {
        Self::new(self.vlog2, self.ulog2)
    }
}

impl fmt::Display for Res {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.u(), self.v())
    }
}

pub mod face_flags {
    pub const CONSTANT: u8 = 1;
    pub const HAS_EDITS: u8 = 2;
    pub const NB_CONSTANT: u8 = 4;
    pub const SUBFACE: u8 = 8;
}

/// Per-face record of the face info block (20 bytes on disk).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FaceInfo {
    pub res: Res,
    /// 2 bits per edge, edge 0 in bits 0–1.
    pub adjedges: u8,
    pub flags: u8,
    pub adjfaces: [i32; 4],
}

impl Default for FaceInfo {
    fn default() -> Self {
        Self {
            res: Res::default(),
            adjedges: 0,
            flags: 0,
            adjfaces: [-1; 4],
        }
    }
}

impl FaceInfo {
    pub fn adjedge(&self, e: usize) -> usize {
        ((self.adjedges >> (2 * e)) & 3) as usize
    }
    pub fn set_adj(&mut self, e: usize, face: i32, edge: usize) {
        self.adjfaces[e] = face;
        self.adjedges = (self.adjedges & !(3 << (2 * e))) | (((edge & 3) as u8) << (2 * e));
    }
    pub fn is_constant(&self) -> bool {
        self.flags & face_flags::CONSTANT != 0
    }
    pub fn is_subface(&self) -> bool {
        self.flags & face_flags::SUBFACE != 0
    }
    pub fn is_nb_constant(&self) -> bool {
        self.flags & face_flags::NB_CONSTANT != 0
    }
    pub fn has_edits(&self) -> bool {
        self.flags & face_flags::HAS_EDITS != 0
    }

    pub fn decode(b: &[u8; FACE_INFO_SIZE]) -> Self {
        let i = |o: usize| i32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
        Self {
            res: Res::new(b[0] as i8, b[1] as i8),
            adjedges: b[2],
            flags: b[3],
            adjfaces: [i(4), i(8), i(12), i(16)],
        }
    }
    pub fn encode(&self) -> [u8; FACE_INFO_SIZE] {
        let mut b = [0u8; FACE_INFO_SIZE];
        b[0] = self.res.ulog2 as u8;
        b[1] = self.res.vlog2 as u8;
        b[2] = self.adjedges;
        b[3] = self.flags;
        for e in 0..4 {
            b[4 + 4 * e..8 + 4 * e].copy_from_slice(&self.adjfaces[e].to_le_bytes());
        }
        b
    }
}

/// The 64-byte file header, raw on-disk values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Header {
    pub magic: u32,
    pub version: u32,
    pub meshtype: u32,
    pub datatype: u32,
    pub alphachan: i32,
    pub nchannels: u16,
    pub nlevels: u16,
    pub nfaces: u32,
    pub extheadersize: u32,
    pub faceinfosize: u32,
    pub constdatasize: u32,
    pub levelinfosize: u32,
    pub minorversion: u32,
    pub leveldatasize: u64,
    pub metadatazipsize: u32,
    pub metadatamemsize: u32,
}

impl Header {
    pub fn decode(b: &[u8; HEADER_SIZE]) -> Self {
        let u32_ = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
        let u16_ = |o: usize| u16::from_le_bytes([b[o], b[o + 1]]);
        let mut l = [0u8; 8];
        l.copy_from_slice(&b[48..56]);
        Self {
            magic: u32_(0),
            version: u32_(4),
            meshtype: u32_(8),
            datatype: u32_(12),
            alphachan: u32_(16) as i32,
            nchannels: u16_(20),
            nlevels: u16_(22),
            nfaces: u32_(24),
            extheadersize: u32_(28),
            faceinfosize: u32_(32),
            constdatasize: u32_(36),
            levelinfosize: u32_(40),
            minorversion: u32_(44),
            leveldatasize: u64::from_le_bytes(l),
            metadatazipsize: u32_(56),
            metadatamemsize: u32_(60),
        }
    }
    pub fn encode(&self) -> [u8; HEADER_SIZE] {
        let mut b = [0u8; HEADER_SIZE];
        let mut put = |o: usize, v: &[u8]| b[o..o + v.len()].copy_from_slice(v);
        put(0, &self.magic.to_le_bytes());
        put(4, &self.version.to_le_bytes());
        put(8, &self.meshtype.to_le_bytes());
        put(12, &self.datatype.to_le_bytes());
        put(16, &self.alphachan.to_le_bytes());
        put(20, &self.nchannels.to_le_bytes());
        put(22, &self.nlevels.to_le_bytes());
        put(24, &self.nfaces.to_le_bytes());
        put(28, &self.extheadersize.to_le_bytes());
        put(32, &self.faceinfosize.to_le_bytes());
        put(36, &self.constdatasize.to_le_bytes());
        put(40, &self.levelinfosize.to_le_bytes());
        put(44, &self.minorversion.to_le_bytes());
        put(48, &self.leveldatasize.to_le_bytes());
        put(56, &self.metadatazipsize.to_le_bytes());
        put(60, &self.metadatamemsize.to_le_bytes());
        b
    }
    /// Bytes per texel (all channels).
    pub fn pixel_size(&self) -> Option<usize> {
        DataType::from_u32(self.datatype).map(|d| d.size() * self.nchannels as usize)
    }
}

/// The 40-byte extended header. Shorter on-disk ext headers are zero-filled (§2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ExtHeader {
    pub ubordermode: u16,
    pub pad: u16,
    pub vbordermode: u16,
    pub edgefiltermode: u16,
    pub lmdheaderzipsize: u32,
    pub lmdheadermemsize: u32,
    pub lmddatasize: u64,
    pub editdatasize: u64,
    pub editdatapos: u64,
}

impl ExtHeader {
    pub fn decode(b: &[u8; EXT_HEADER_SIZE]) -> Self {
        let u16_ = |o: usize| u16::from_le_bytes([b[o], b[o + 1]]);
        let u32_ = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
        let u64_ = |o: usize| {
            let mut l = [0u8; 8];
            l.copy_from_slice(&b[o..o + 8]);
            u64::from_le_bytes(l)
        };
        Self {
            ubordermode: u16_(0),
            pad: u16_(2),
            vbordermode: u16_(4),
            edgefiltermode: u16_(6),
            lmdheaderzipsize: u32_(8),
            lmdheadermemsize: u32_(12),
            lmddatasize: u64_(16),
            editdatasize: u64_(24),
            editdatapos: u64_(32),
        }
    }
    pub fn encode(&self) -> [u8; EXT_HEADER_SIZE] {
        let mut b = [0u8; EXT_HEADER_SIZE];
        let mut put = |o: usize, v: &[u8]| b[o..o + v.len()].copy_from_slice(v);
        put(0, &self.ubordermode.to_le_bytes());
        put(2, &self.pad.to_le_bytes());
        put(4, &self.vbordermode.to_le_bytes());
        put(6, &self.edgefiltermode.to_le_bytes());
        put(8, &self.lmdheaderzipsize.to_le_bytes());
        put(12, &self.lmdheadermemsize.to_le_bytes());
        put(16, &self.lmddatasize.to_le_bytes());
        put(24, &self.editdatasize.to_le_bytes());
        put(32, &self.editdatapos.to_le_bytes());
        b
    }
}

/// One record of the level info block (16 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LevelInfo {
    pub leveldatasize: u64,
    pub levelheadersize: u32,
    pub nfaces: u32,
}

impl LevelInfo {
    pub fn decode(b: &[u8; LEVEL_INFO_SIZE]) -> Self {
        let mut l = [0u8; 8];
        l.copy_from_slice(&b[0..8]);
        Self {
            leveldatasize: u64::from_le_bytes(l),
            levelheadersize: u32::from_le_bytes([b[8], b[9], b[10], b[11]]),
            nfaces: u32::from_le_bytes([b[12], b[13], b[14], b[15]]),
        }
    }
    pub fn encode(&self) -> [u8; LEVEL_INFO_SIZE] {
        let mut b = [0u8; LEVEL_INFO_SIZE];
        b[0..8].copy_from_slice(&self.leveldatasize.to_le_bytes());
        b[8..12].copy_from_slice(&self.levelheadersize.to_le_bytes());
        b[12..16].copy_from_slice(&self.nfaces.to_le_bytes());
        b
    }
}

/// Block encoding in the top two bits of a FaceDataHeader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    Constant = 0,
    Zipped = 1,
    DiffZipped = 2,
    Tiled = 3,
}

/// u32 FaceDataHeader: blocksize in bits 0–29, encoding in bits 30–31.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaceDataHeader(pub u32);

impl FaceDataHeader {
    pub const MAX_BLOCK_SIZE: u32 = 0x3fff_ffff;
    pub fn new(blocksize: u32, enc: Encoding) -> Self {
        Self((blocksize & Self::MAX_BLOCK_SIZE) | ((enc as u32) << 30))
    }
    pub fn blocksize(self) -> u32 {
        self.0 & Self::MAX_BLOCK_SIZE
    }
    pub fn encoding(self) -> Encoding {
        match self.0 >> 30 {
            0 => Encoding::Constant,
            1 => Encoding::Zipped,
            2 => Encoding::DiffZipped,
            _ => Encoding::Tiled,
        }
    }
}

/// Meta data value types (Ptexture.h MetaDataType).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MetaDataType {
    String = 0,
    Int8 = 1,
    Int16 = 2,
    Int32 = 3,
    Float = 4,
    Double = 5,
}

impl MetaDataType {
    pub fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            0 => Self::String,
            1 => Self::Int8,
            2 => Self::Int16,
            3 => Self::Int32,
            4 => Self::Float,
            5 => Self::Double,
            _ => return None,
        })
    }
    pub fn element_size(self) -> usize {
        match self {
            Self::String | Self::Int8 => 1,
            Self::Int16 => 2,
            Self::Int32 | Self::Float => 4,
            Self::Double => 8,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::String => "string",
            Self::Int8 => "int8",
            Self::Int16 => "int16",
            Self::Int32 => "int32",
            Self::Float => "float",
            Self::Double => "double",
        }
    }
}

/// A decoded meta data value.
#[derive(Debug, Clone, PartialEq)]
pub enum MetaValue {
    /// Without the terminating NUL.
    String(String),
    Int8(Vec<i8>),
    Int16(Vec<i16>),
    Int32(Vec<i32>),
    Float(Vec<f32>),
    Double(Vec<f64>),
}

impl MetaValue {
    pub fn data_type(&self) -> MetaDataType {
        match self {
            Self::String(_) => MetaDataType::String,
            Self::Int8(_) => MetaDataType::Int8,
            Self::Int16(_) => MetaDataType::Int16,
            Self::Int32(_) => MetaDataType::Int32,
            Self::Float(_) => MetaDataType::Float,
            Self::Double(_) => MetaDataType::Double,
        }
    }

    /// The on-disk bytes of the value (strings with their NUL).
    pub fn to_bytes(&self) -> Vec<u8> {
        match self {
            Self::String(s) => {
                let mut v = s.as_bytes().to_vec();
                v.push(0);
                v
            }
            Self::Int8(a) => a.iter().map(|&x| x as u8).collect(),
            Self::Int16(a) => a.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Self::Int32(a) => a.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Self::Float(a) => a.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Self::Double(a) => a.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }

    /// Decodes `data` of type `t`; trailing bytes that do not fill an element are dropped, as
    /// the reference does (count = datasize / sizeof(T)).
    pub fn from_bytes(t: MetaDataType, data: &[u8]) -> Self {
        match t {
            MetaDataType::String => {
                let end = data.iter().position(|&c| c == 0).unwrap_or(data.len());
                Self::String(String::from_utf8_lossy(&data[..end]).into_owned())
            }
            MetaDataType::Int8 => Self::Int8(data.iter().map(|&x| x as i8).collect()),
            MetaDataType::Int16 => Self::Int16(
                data.chunks_exact(2)
                    .map(|c| i16::from_le_bytes([c[0], c[1]]))
                    .collect(),
            ),
            MetaDataType::Int32 => Self::Int32(
                data.chunks_exact(4)
                    .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
            ),
            MetaDataType::Float => Self::Float(
                data.chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
            ),
            MetaDataType::Double => Self::Double(
                data.chunks_exact(8)
                    .map(|c| {
                        let mut b = [0u8; 8];
                        b.copy_from_slice(c);
                        f64::from_le_bytes(b)
                    })
                    .collect(),
            ),
        }
    }
}

/// One meta data entry, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct MetaEntry {
    pub key: String,
    pub value: MetaValue,
}

/// Edit record types as the reference writes them (0/1, not the spec's 1/2).
pub const EDIT_FACE_DATA: u8 = 0;
pub const EDIT_META_DATA: u8 = 1;
