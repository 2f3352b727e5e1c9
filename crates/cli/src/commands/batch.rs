//! `ptexpack batch`: many assets converted into OUTROOT/<stem>/ each, a bad asset failing
//! alone; or, with --emit-ninja, the ninja file that converts them.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use ptexpack::batch::{self, BatchError, Shard};
use ptexpack::buildsys::{self, NinjaEdge};

use super::convert::ConvertOptions;
use super::{classified, print, writable_dir_of, Failure, Outcome};

#[derive(Args)]
pub struct BatchArgs {
    /// Assets: .ptx files (mesh: a sibling STEM.obj/.gltf/.glb, else the file's meta keys),
    /// directories (every .ptx below, sorted) and @LIST files (`PTEX` or `MESH PTEX` per line,
    /// paths relative to the list).
    #[arg(value_name = "INPUT")]
    inputs: Vec<PathBuf>,
    /// Output root: each asset goes to OUTROOT/<stem>/.
    #[arg(short, long, value_name = "OUTROOT")]
    out: PathBuf,
    #[command(flatten)]
    options: ConvertOptions,
    /// Assets converted at once (each conversion is parallel inside); output is the same at
    /// any N.
    #[arg(long, value_name = "N", default_value_t = 1)]
    jobs: usize,
    /// Also write the batch summary (per asset: input, output, result, files, bytes, seconds)
    /// as JSON to this file.
    #[arg(long, value_name = "R.json")]
    report: Option<PathBuf>,
    /// Go on past a failed asset (the default; one bad asset fails alone).
    #[arg(long)]
    keep_going: bool,
    /// Convert nothing; write a ninja file with one edge per asset (target
    /// OUTROOT/<stem>/manifest.json, the same convert flags, a depfile and restat).
    #[arg(long, value_name = "build.ninja")]
    emit_ninja: Option<PathBuf>,
    /// Convert only shard I of N (0 <= I < N): N runs with the same inputs, one per machine,
    /// cover every asset once. An asset's shard follows from its name alone.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
}

/// Exit 0 when every asset converted (or was up to date), 1 when one failed.
pub fn run(a: BatchArgs) -> Outcome {
    if a.jobs == 0 {
        return Err(classified(BatchError::Jobs));
    }
    let template = a.options.settings(None, PathBuf::new(), PathBuf::new());
    template.validate().map_err(|e| Failure::Usage(e.into()))?;
    let mut assets = batch::collect(&a.inputs, &a.out).map_err(classified)?;
    if let Some(sh) = a.shard {
        // Collected (and checked for clashes) whole first, so every shard refuses the same
        // bad inputs; a shard may end up empty, which is success.
        assets.retain(|x| sh.holds(x));
    }
    // No output may be an input or inside an asset's output, before any work.
    batch::check_paths(&assets, a.report.as_deref(), a.emit_ninja.as_deref())
        .map_err(classified)?;
    if let Some(r) = &a.report {
        writable_dir_of(r, "report")?;
    }
    if let Some(n) = &a.emit_ninja {
        writable_dir_of(n, "ninja file")?;
    }
    if let Some(n) = &a.emit_ninja {
        let exe = std::env::current_exe().context("the path of the running ptexpack")?;
        let edges: Vec<NinjaEdge> = assets.iter().map(NinjaEdge::from).collect();
        let flags = buildsys::convert_args(&template);
        let text = buildsys::ninja_file(&exe, &flags, &edges);
        ptex::write_atomic(n, text.as_bytes(), false)
            .with_context(|| format!("{}: writing the ninja file", n.display()))?;
        return print(&format!("{}: {} build edges\n", n.display(), edges.len()));
    }
    let created = batch::prepare_out_root(&a.out).map_err(classified)?;
    let summary = batch::run(&template, &assets, a.jobs, &|o| match o.error_line() {
        Some(e) => eprintln!("ptexpack: {e}"),
        None if o.up_to_date() => {
            let _ = print(&format!("{}: up to date\n", o.asset.out_dir.display()));
        }
        None => {
            let _ = print(&format!(
                "{} -> {} ({:.2} MB, {:.2} s)\n",
                o.asset.ptex.display(),
                o.asset.out_dir.display(),
                o.bytes() as f64 / 1e6,
                o.seconds
            ));
        }
    })
    .map_err(classified)?;
    if created && summary.converted() + summary.up_to_date() == 0 {
        // Only succeeds when empty: nothing of a wholly failed batch is left behind.
        let _ = std::fs::remove_dir(&a.out);
    }
    if let Some(r) = &a.report {
        summary.write_report(r).map_err(classified)?;
    }
    print(&format!("{summary}\n"))?;
    Ok(ExitCode::from(if summary.failed() == 0 { 0 } else { 1 }))
}
