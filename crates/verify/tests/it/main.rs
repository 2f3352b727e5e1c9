//! The verifier crate's tests that need no GPU: charts, the report page, the generated WGSL,
//! the trade-off analysis.

mod chart;
mod edge_metrics;
mod fuzz_regressions;
mod html;
mod render;
mod tradeoff;
