//! The filter's face data: `getData(face, res)` results converted to f32 native units
//! (exact for every data type) and cached by (face, res) under a byte budget, like the
//! reference's reduction cache. Sharded read-write locks (lookups from many threads do not
//! contend); data are loaded outside the lock, so two threads may occasionally decode the same
//! entry (both results are identical).

use std::collections::HashMap;
use std::sync::{Arc, RwLock};

use crate::error::PtexError;
use crate::format::{DataType, Res};
use crate::read::FaceData;
use crate::utils::to_f32_vec;

/// Face data in f32 native units (0..255 for uint8), channel-interleaved, v-major.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Texels {
    /// One pixel standing for the whole image (or tile).
    Constant(Box<[f32]>),
    Packed {
        ru: usize,
        rv: usize,
        nch: usize,
        data: Box<[f32]>,
    },
    /// Tiles of `tu × tv` in v-major tile order, `ntu` per row; each Constant or Packed.
    Tiled {
        tu: usize,
        tv: usize,
        ntu: usize,
        tiles: Vec<Texels>,
    },
}

impl Texels {
    pub(crate) fn from_face_data(d: &FaceData, dt: DataType, nch: usize) -> Self {
        match d {
            FaceData::Constant { pixel, .. } => Self::Constant(to_f32_vec(dt, pixel).into()),
            FaceData::Packed { res, data } => Self::Packed {
                ru: res.u(),
                rv: res.v(),
                nch,
                data: to_f32_vec(dt, data).into(),
            },
            FaceData::Tiled {
                tile_res, tiles, ..
            } => {
                let (ntu, _) = d.tile_counts();
                Self::Tiled {
                    tu: tile_res.u(),
                    tv: tile_res.v(),
                    ntu,
                    tiles: tiles
                        .iter()
                        .map(|t| Self::from_face_data(t, dt, nch))
                        .collect(),
                }
            }
        }
    }

    /// Channel c of texel (x, y); `None` outside the data.
    pub(crate) fn get(&self, x: usize, y: usize, c: usize) -> Option<f32> {
        match self {
            Self::Constant(p) => p.get(c).copied(),
            Self::Packed { ru, rv, nch, data } => {
                if x >= *ru || y >= *rv || c >= *nch {
                    return None;
                }
                data.get((y * ru + x) * nch + c).copied()
            }
            Self::Tiled { tu, tv, ntu, tiles } => {
                if x >= tu * ntu {
                    return None;
                }
                tiles.get((y / tv) * ntu + x / tu)?.get(x % tu, y % tv, c)
            }
        }
    }

    fn bytes(&self) -> usize {
        let own = std::mem::size_of::<Self>();
        own + match self {
            Self::Constant(p) => p.len() * 4,
            Self::Packed { data, .. } => data.len() * 4,
            Self::Tiled { tiles, .. } => tiles.iter().map(Self::bytes).sum(),
        }
    }
}

const SHARDS: usize = 16;

#[derive(Default)]
struct Shard {
    map: HashMap<(usize, Res), Arc<Texels>>,
    bytes: usize,
}

/// A bounded cache of filter face data for one texture.
pub struct TexelCache {
    shards: Vec<RwLock<Shard>>,
    shard_budget: usize,
}

impl TexelCache {
    /// A cache that holds about `budget_bytes` of converted face data at most.
    pub fn new(budget_bytes: usize) -> Self {
        Self {
            shards: (0..SHARDS).map(|_| RwLock::new(Shard::default())).collect(),
            shard_budget: budget_bytes / SHARDS,
        }
    }

    /// Bytes held now.
    pub fn bytes(&self) -> usize {
        self.shards.iter().map(|s| read(s).bytes).sum()
    }

    pub(crate) fn get_or_load(
        &self,
        face: usize,
        res: Res,
        load: impl FnOnce() -> Result<Texels, PtexError>,
    ) -> Result<Arc<Texels>, PtexError> {
        let key = (face, res);
        // Faces are spread over shards by id; the resolutions of one face share a shard.
        let shard = &self.shards[face % SHARDS];
        if let Some(t) = read(shard).map.get(&key) {
            return Ok(t.clone());
        }
        let t = Arc::new(load()?);
        let size = t.bytes();
        if size > self.shard_budget {
            return Ok(t);
        }
        let mut s = write(shard);
        if let Some(old) = s.map.get(&key) {
            return Ok(old.clone());
        }
        // Evict arbitrary entries until the new one fits: simple, and bounded.
        while s.bytes + size > self.shard_budget {
            let Some(k) = s.map.keys().next().copied() else {
                break;
            };
            if let Some(old) = s.map.remove(&k) {
                s.bytes = s.bytes.saturating_sub(old.bytes());
            }
        }
        s.bytes += size;
        s.map.insert(key, t.clone());
        Ok(t)
    }
}

// A poisoned shard still holds valid entries (they are inserted whole): keep using it.
fn read(m: &RwLock<Shard>) -> std::sync::RwLockReadGuard<'_, Shard> {
    m.read().unwrap_or_else(|e| e.into_inner())
}

fn write(m: &RwLock<Shard>) -> std::sync::RwLockWriteGuard<'_, Shard> {
    m.write().unwrap_or_else(|e| e.into_inner())
}
