//! `ptexpack filter`: Ptex filter queries (the fixtures' *.filter.json) evaluated by the ptex
//! crate's filters.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::{input_file, print, Outcome};

#[derive(Args)]
pub struct FilterArgs {
    /// The texture.
    file: PathBuf,
    /// Queries: a JSON object with a `samples` array ({filter, lerp, sharpness, noedgeblend,
    /// face, u, v, uw1, vw1, uw2, vw2, width, blur, firstchan, nchan}); results are filled in.
    #[arg(long)]
    samples: PathBuf,
    /// Open the texture premultiplied by alpha (as renderers do).
    #[arg(long)]
    premultiply: bool,
}

pub fn run(a: FilterArgs) -> Outcome {
    input_file(&a.file)?;
    input_file(&a.samples)?;
    let json = std::fs::read(&a.samples).with_context(|| a.samples.display().to_string())?;
    let mut v = ptex::filter::run_filter_samples(&a.file, &a.samples, &json, a.premultiply)?;
    if let Some(obj) = v.as_object_mut() {
        obj.insert(
            "library".into(),
            concat!("ptexpack ", env!("CARGO_PKG_VERSION")).into(),
        );
        obj.insert("premultiply".into(), a.premultiply.into());
    }
    print(&format!("{}\n", serde_json::to_string_pretty(&v)?))
}
