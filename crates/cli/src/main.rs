//! The `ptexpack` command line: the flags of each subcommand (one file each under
//! `commands/`), dispatch, and the exit code and one-line message of a failure. The work is
//! the crates': nothing here but flags, the checks only the flags decide, and printing.
//!
//! Exit codes: 0 success; 1 bad input (a file that is not what it claims, a mesh and texture
//! that disagree); 2 usage (bad flags, a missing file, a directory where a file is expected).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod commands;

use commands::Failure;

#[derive(Parser)]
#[command(
    name = "ptexpack",
    version,
    about = "Seam-free real-time Ptex: inspect, check, bake, convert, verify (on the GPU) and \
             benchmark Ptex assets"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise a .ptx file, a mesh (.obj, .gltf, .glb), or a converted output directory.
    Info(commands::info::InfoArgs),
    /// Compare a mesh's derived Ptex faces and adjacency with a .ptx file's, face by face.
    Check(commands::check::CheckArgs),
    /// Evaluate Ptex filter queries (the fixtures' *.filter.json format) and print the results.
    Filter(commands::filter::FilterArgs),
    /// Render a scene with the supersampled CPU reference renderer to an EXR.
    Reference(commands::reference::ReferenceArgs),
    /// Compare an image against a reference: error statistics, seam metrics, heatmap.
    Compare(commands::compare::CompareArgs),
    /// Convert a mesh and its .ptx into what the real-time runtimes read (KTX2 arrays, tables,
    /// glb, manifest.json).
    Convert(commands::convert::ConvertArgs),
    /// Convert many assets (.ptx files, directories, @lists) into OUTROOT/<stem>/ each; a bad
    /// asset fails alone and the batch goes on.
    Batch(commands::batch::BatchArgs),
    /// Write one image per face of a .ptx into a new directory: ID.png (8/16-bit) or ID.exr
    /// (half/float), the bottom row v = 0, and faces.json (data type, alpha, mesh type, borders).
    Export(commands::export::ExportArgs),
    /// Write a .ptx from a mesh and per-face images (the export --faces layout): adjacency and
    /// the standard mesh meta keys from the mesh.
    Pack(commands::pack::PackArgs),
    /// Bake a UV-mapped model's colour texture (OBJ + MTL map_Kd, glTF/GLB baseColorTexture)
    /// into a .ptx: per face the texture's area average over each texel, glTF triangles paired
    /// back into quads first; the mesh meta keys are written, so `convert OUT.ptx` needs no mesh.
    Bake(commands::bake::BakeArgs),
    /// Benchmarks and benchmark inputs.
    #[command(subcommand)]
    Bench(commands::bench::BenchCommand),
    /// Render every runtime from converted files on the GPU (wgpu) at MSAA 1/2/4/8 and measure
    /// each against the CPU reference: a table, REPORTDIR/report.json, renders, heatmaps, SVG
    /// charts and REPORTDIR/index.html.
    #[cfg(feature = "verify")]
    Verify(commands::verify::VerifyArgs),
}

fn main() -> ExitCode {
    // Before any other thread exists (it sets an environment variable): Mesa's
    // device-selection layer would print an error line without a display session.
    #[cfg(feature = "verify")]
    verify::gpu::quiet_device_select();
    // Before any other thread exists: a Ctrl-C removes the output staging.
    ptexpack::output::dir::clean_up_on_signals();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return flag_error(e),
    };
    let result = match cli.command {
        Command::Info(a) => commands::info::run(a),
        Command::Check(a) => commands::check::run(a),
        Command::Filter(a) => commands::filter::run(a),
        Command::Reference(a) => commands::reference::run(a),
        Command::Compare(a) => commands::compare::run(a),
        Command::Convert(a) => commands::convert::run(a),
        Command::Batch(a) => commands::batch::run(a),
        Command::Export(a) => commands::export::run(a),
        Command::Pack(a) => commands::pack::run(a),
        Command::Bake(a) => commands::bake::run(a),
        Command::Bench(b) => commands::bench::run(b),
        #[cfg(feature = "verify")]
        Command::Verify(a) => commands::verify::run(a),
    };
    match result {
        Ok(code) => code,
        Err(f) => {
            let (code, e) = match f {
                Failure::Usage(e) => (2, e),
                Failure::Input(e) => (1, e),
            };
            // The error chain joined into one line, so the file and the cause stay together.
            eprintln!("ptexpack: {}", ptexpack::batch::error_line(e.as_ref()));
            ExitCode::from(code)
        }
    }
}

/// A flag error as every other error: one line (clap's message without its usage and tips),
/// exit 2. Help and version requests print as clap prints them.
fn flag_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind as K;
    if matches!(
        e.kind(),
        K::DisplayHelp | K::DisplayVersion | K::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit();
    }
    let text = e.render().to_string();
    let message: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty() && !l.starts_with("tip:"))
        .collect();
    let message = message.join(" ");
    eprintln!(
        "ptexpack: {} (see --help)",
        message.strip_prefix("error: ").unwrap_or(&message)
    );
    ExitCode::from(2)
}
