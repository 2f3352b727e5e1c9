//! The converter's tests: each stage's output (levels, borders, coverage, tables, continuity,
//! compression agreement, containers, the output directory) through the library.

mod bands;
mod bc_agree;
mod border_rule;
mod bordered_levels;
mod common;
mod continuity;
mod coverage;
mod edge_rounding;
mod fixtures;
mod fuzz_regressions;
mod levels;
mod memory;
mod output_dir;
mod output_glb;
mod output_images;
mod output_ktx2;
mod overshoot;
mod pages;
mod plan;
mod reconstruction;
mod robust;
mod srgb;
mod table;
