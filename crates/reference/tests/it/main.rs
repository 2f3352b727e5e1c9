//! The reference crate's tests: asset scenes, the bake, the rasteriser and the metrics.

mod asset;
mod bake;
mod metrics;
mod raster;
