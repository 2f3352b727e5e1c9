//! Array layout: the texture arrays the encoder makes (kind, class, format, size, layers,
//! levels) and how a face's slices lie in them.

use super::signal::Px;
use super::texel::load;
use crate::plan::{level_size, TexelFormat};

/// What a texture array holds: the format crate's one vocabulary.
pub use format::vocab::ArrayKind;

/// A 2D texture array with its whole mip chain, in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureArray {
    /// File stem, unique within the output.
    pub name: String,
    pub kind: ArrayKind,
    /// Resolution class (`None` for naive pages).
    pub class: Option<u32>,
    pub format: TexelFormat,
    pub width: u32,
    pub height: u32,
    pub layers: u32,
    /// Level l: every layer's level-l image, layer after layer, v-major rows (row 0 = v 0).
    /// Empty (one empty vector per level) when [`streamed`](Self::streamed).
    pub levels: Vec<Vec<u8>>,
    /// The levels went to a [`LevelSink`](super::LevelSink) ([`encode_streamed`](super::encode_streamed)) and are not held here.
    pub streamed: bool,
}

impl TextureArray {
    pub fn level_dims(&self, l: usize) -> (usize, usize) {
        (
            level_size(self.width as usize, l as u32),
            level_size(self.height as usize, l as u32),
        )
    }
    /// Bytes of level `l` (all layers), held or streamed.
    pub fn level_len(&self, l: usize) -> usize {
        let (w, h) = self.level_dims(l);
        w * h * self.layers as usize * self.format.bytes()
    }
    pub fn payload_bytes(&self) -> u64 {
        (0..self.levels.len())
            .map(|l| self.level_len(l) as u64)
            .sum()
    }
    /// Texel (x, y) of `layer` at level `l` as f32 (channels of the format).
    pub fn texel(&self, l: usize, layer: usize, x: usize, y: usize) -> Px {
        let (w, h) = self.level_dims(l);
        let b = self.format.bytes();
        let o = ((layer * h + y) * w + x) * b;
        load(self.format, &self.levels[l][o..o + b])
    }
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        name: String,
        kind: ArrayKind,
        class: Option<u32>,
        format: TexelFormat,
        w: usize,
        h: usize,
        layers: usize,
        levels: u32,
    ) -> Self {
        let mut a = Self::new_streamed(name, kind, class, format, w, h, layers, levels);
        a.levels = (0..levels)
            .map(|l| vec![0u8; level_size(w, l) * level_size(h, l) * layers * format.bytes()])
            .collect();
        a.streamed = false;
        a
    }

    /// The same array without its level data: streamed to a [`LevelSink`](super::LevelSink).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new_streamed(
        name: String,
        kind: ArrayKind,
        class: Option<u32>,
        format: TexelFormat,
        w: usize,
        h: usize,
        layers: usize,
        levels: u32,
    ) -> Self {
        Self {
            name,
            kind,
            class,
            format,
            width: w as u32,
            height: h as u32,
            layers: layers as u32,
            levels: vec![Vec::new(); levels as usize],
            streamed: true,
        }
    }
}
