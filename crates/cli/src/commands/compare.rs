//! `ptexpack compare`: an image against a reference — error statistics, seam metrics, heatmap.

use std::path::PathBuf;

use clap::Args;

use super::{classified, input_file, output_file, print, Outcome};

#[derive(Args)]
pub struct CompareArgs {
    /// The image under test (EXR).
    test: PathBuf,
    /// The reference image (EXR).
    reference: PathBuf,
    /// Edge mask PNG (default: the reference's `edge` channel, then the test's).
    #[arg(long)]
    edges: Option<PathBuf>,
    /// Write an error heatmap PNG with a colour bar.
    #[arg(long)]
    heatmap: Option<PathBuf>,
    /// Error at the top of the heatmap's colour bar (default: the largest error).
    #[arg(long)]
    heatmap_scale: Option<f64>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: CompareArgs) -> Outcome {
    input_file(&a.test)?;
    input_file(&a.reference)?;
    if let Some(p) = &a.heatmap {
        output_file(p, "--heatmap", Some("png"))?;
    }
    let mut paths = mesh::paths::Paths::new();
    paths
        .input("TEST", &a.test)
        .input("REFERENCE", &a.reference);
    if let Some(e) = &a.edges {
        paths.input("--edges", e);
    }
    if let Some(h) = &a.heatmap {
        paths.output("--heatmap", h);
    }
    paths.check().map_err(|e| super::Failure::Usage(e.into()))?;
    let opts = reference::metrics::CompareOptions {
        edges: a.edges,
        heatmap: a.heatmap,
        heatmap_scale: a.heatmap_scale,
    };
    let rep =
        reference::metrics::compare_files(&a.test, &a.reference, &opts).map_err(classified)?;
    if a.json {
        print(&format!("{}\n", serde_json::to_string_pretty(&rep)?))
    } else {
        print(&format!("{rep}\n"))
    }
}
