//! The `ptexpack` command line: flags, calls into the library, and exit codes. No algorithm
//! lives here.
//!
//! Exit codes: 0 success; 1 bad input (a file that is not what it claims, a mesh and texture
//! that disagree); 2 usage (bad flags, a missing file, a directory where a file is expected).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{anyhow, Context};
use clap::{Args, Parser, Subcommand};

use mesh::check;
use ptex::dump;
use ptex::read::{PtexReader, ReadOptions};
use ptexpack::convert::describe;

#[derive(Parser)]
#[command(
    name = "ptexpack",
    version,
    about = "Seam-free real-time Ptex: inspect, check, convert and benchmark Ptex assets"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise a .ptx file, a mesh (.obj, .gltf, .glb), or a converted output directory.
    Info(InfoArgs),
    /// Compare a mesh's derived Ptex faces and adjacency with a .ptx file's, face by face.
    Check(CheckArgs),
    /// Evaluate Ptex filter queries (the fixtures' *.filter.json format) and print the results.
    Filter(FilterArgs),
    /// Render a scene with the supersampled CPU reference renderer to an EXR.
    Reference(ReferenceArgs),
    /// Compare an image against a reference: error statistics, seam metrics, heatmap.
    Compare(CompareArgs),
    /// Convert a mesh and its .ptx into what the real-time runtimes read (KTX2 arrays, tables,
    /// glb, manifest.json).
    Convert(ConvertArgs),
    /// Convert many assets (.ptx files, directories, @lists) into OUTROOT/<stem>/ each; a bad
    /// asset fails alone and the batch goes on.
    Batch(BatchArgs),
    /// Write one image per face of a .ptx into a new directory: ID.png (8/16-bit) or ID.exr
    /// (half/float), the bottom row v = 0, and faces.json (data type, alpha, mesh type, borders).
    Export(ExportArgs),
    /// Write a .ptx from a mesh and per-face images (the export --faces layout): adjacency and
    /// the standard mesh meta keys from the mesh.
    Pack(PackArgs),
    /// Bake a UV-mapped model's colour texture (OBJ + MTL map_Kd, glTF/GLB baseColorTexture)
    /// into a .ptx: per face the texture's area average over each texel, glTF triangles paired
    /// back into quads first; the mesh meta keys are written, so `convert OUT.ptx` needs no mesh.
    Bake(BakeArgs),
    /// Benchmarks and benchmark inputs.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Render every runtime from converted files on the GPU (wgpu) at MSAA 1/2/4/8 and measure
    /// each against the CPU reference: a table, REPORTDIR/report.json, renders, heatmaps, SVG
    /// charts and REPORTDIR/index.html.
    #[cfg(feature = "verify")]
    Verify(VerifyArgs),
}

#[cfg(feature = "verify")]
#[derive(Args)]
struct VerifyArgs {
    /// Procedural presets (plane, magnify, minify, grazing, cube, sphere, torus, stretched) or
    /// scene JSON files: each is written as an asset, converted and verified. Default: every
    /// preset, unless --asset is given.
    #[arg(long, value_delimiter = ',')]
    scene: Vec<String>,
    /// A converted output directory to verify from its asset's orbit views.
    #[arg(long, value_name = "OUTDIR", requires = "ptex")]
    asset: Option<PathBuf>,
    /// The .ptx the --asset was converted from (checked against the manifest's sha256): the
    /// reference signal.
    #[arg(long, value_name = "FILE.ptx", requires = "asset")]
    ptex: Option<PathBuf>,
    /// The mesh the --asset was converted with (default: the .ptx's mesh meta keys).
    #[arg(long, requires = "asset")]
    mesh: Option<PathBuf>,
    /// Views of --asset: orbit views (a list of 0-3, default all four), or a VIEWS.json file
    /// (the form `convert --views` reads; each view renders at its own size).
    #[arg(long, value_name = "LIST|VIEWS.json")]
    views: Option<String>,
    /// Runtimes: naive, bordered, traverse, traverse-corners, discard-plain, discard (default:
    /// all; for --asset, those it was converted for).
    #[arg(long, value_delimiter = ',')]
    runtime: Vec<String>,
    /// MSAA rates; a rate the adapter lacks is reported as skipped.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8")]
    msaa: Vec<u32>,
    /// Image size, WIDTHxHEIGHT (default: the scene's, 256x256 for the presets).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Reference samples per pixel axis (n of n x n).
    #[arg(long, default_value_t = 16)]
    spp: u32,
    /// Timed frames per run, after 3 warm-up frames (median, min, max; 0: no timing).
    #[arg(long, default_value_t = verify::DEFAULT_FRAMES)]
    frames: u32,
    /// Image size of the timed frames, WIDTHxHEIGHT (separate from --size).
    #[arg(long, value_parser = parse_size, default_value = "1024x1024")]
    time_size: (u32, u32),
    /// Budget sweep: convert each scene again at each --max-res N (powers of two) and verify
    /// it untimed; report.json's `sweep` and the error-against-GPU-bytes charts.
    #[arg(long, value_name = "N,...", value_delimiter = ',', value_parser = parse_power_of_two)]
    sweep_max_res: Vec<u32>,
    /// Also convert each scene block-compressed in these modes (e.g. bc7) and verify it as
    /// scene NAME+MODE beside the uncompressed runs (the adapter needs BC textures, else the
    /// runs are reported skipped).
    #[arg(long, value_delimiter = ',', value_name = "MODE,...")]
    compress: Vec<ptexpack::settings::Compression>,
    /// Report directory: report.json, images/, and the presets' converted assets in assets/.
    #[arg(short, long, value_name = "REPORTDIR")]
    out: PathBuf,
}

#[derive(Args)]
struct ConvertArgs {
    /// The mesh (.obj, .gltf, .glb). Leave out when the .ptx carries the standard mesh meta
    /// keys (PtexFaceVertCounts, PtexFaceVertIndices, PtexVertPositions).
    mesh: Option<PathBuf>,
    /// The per-face texels.
    #[arg(long, required_unless_present = "faces")]
    ptex: Option<PathBuf>,
    /// Per-face images instead of a .ptx (the layout `export --faces` writes: ID.png or
    /// ID.exr per face, bottom row v = 0); needs MESH.
    #[arg(long, value_name = "DIR", conflicts_with = "ptex", requires = "mesh")]
    faces: Option<PathBuf>,
    /// Output directory: replaced whole at the end, or left as it was. Skipped ("up to date")
    /// when it already holds this output; see --force.
    #[arg(short, long)]
    out: PathBuf,
    #[command(flatten)]
    options: ConvertOptions,
    /// Cap each face at what these views need (VIEWS.json: cameras in the reference
    /// renderer's form with their image sizes); faces no view sees become 1x1.
    #[arg(long, value_name = "VIEWS.json")]
    views: Option<PathBuf>,
    /// With --views: keep at least K texels per pixel along each pixel's filter probe.
    #[arg(long, value_name = "K", requires = "views")]
    texels_per_pixel: Option<f64>,
    /// With --views: the runtimes' sampler anisotropy (1-16; 1: isotropic, where the
    /// footprint's major axis decides the level).
    #[arg(long, value_name = "N", requires = "views")]
    anisotropy: Option<u32>,
    /// Also write the report as JSON to this file (with --views: a per-face table).
    #[arg(long, value_name = "R.json")]
    report: Option<PathBuf>,
    /// Also write a Make/Ninja depfile here (after a conversion or an up-to-date skip): the
    /// target OUTDIR/manifest.json, the prerequisites every file read (the .ptx, the mesh).
    #[arg(long, value_name = "OUT.d")]
    depfile: Option<PathBuf>,
}

/// The conversion options `convert` and `batch` share (everything but the paths).
#[derive(Args)]
struct ConvertOptions {
    /// Runtimes to emit: discard, discard-plain, traverse, traverse-corners, bordered, naive,
    /// atlas.
    #[arg(long, value_delimiter = ',', default_value = "discard,traverse")]
    runtime: Vec<ptexpack::Runtime>,
    /// No face gets more than N texels on a side (a power of two).
    #[arg(long, value_name = "N", value_parser = parse_power_of_two)]
    max_res: Option<u32>,
    /// No face gets more than D texels per world unit along its sides.
    #[arg(long, value_name = "D")]
    texel_density: Option<f64>,
    /// At most N mip levels per texture (1: level 0 only).
    #[arg(long, value_name = "N")]
    mip_levels: Option<u32>,
    /// Texture container: ktx2, or png (PNG/EXR debug images, one per class and level).
    #[arg(long, default_value = "ktx2", value_parser = ["ktx2", "png"])]
    format: String,
    /// Storage of 16-bit and float sources (8-bit sources stay RGBA8): f16 or f32.
    #[arg(long, default_value = "f16", value_parser = ["f16", "f32"])]
    float: String,
    /// Encoding of the source's 8-bit colour channels: linear, or srgb (decoded to linear
    /// for filtering, stored as RGBA8 sRGB; alpha stays linear). 8-bit sources only.
    #[arg(long, default_value = "linear", value_name = "SPACE")]
    color_space: ptexpack::settings::ColorSpace,
    /// zstd supercompression of the KTX2 levels at this level (1-22).
    #[arg(long, value_name = "LEVEL", value_parser = clap::value_parser!(i32).range(1..=22))]
    zstd: Option<i32>,
    /// MiB of texel data a conversion keeps in memory at once, roughly (default 768; per
    /// asset under batch --jobs). Above half of it, faces are read from the .ptx as they are
    /// encoded and the corner-sampled level 0 is made twice; the output bytes are the same
    /// (not with --zstd or --format png, which hold every array in memory).
    #[arg(long, value_name = "MIB", value_parser = clap::value_parser!(u64).range(16..=1 << 30))]
    memory: Option<u64>,
    /// Texels of padding between the atlas runtime's charts (dilated from the charts).
    #[arg(long, value_name = "N", default_value_t = 4, value_parser = clap::value_parser!(u32).range(0..=64))]
    atlas_padding: u32,
    /// Block-compress the arrays: none, auto (8-bit colour BC7, grey 8-bit BC5, HDR colour
    /// BC6H, one-arrays BC4), bc7, bc1 (opaque sources), bc5 (grey 8-bit sources), bc6h (HDR
    /// colour without alpha; coverage moves to BC4 one-arrays). KTX2 only.
    #[arg(long, default_value = "none", value_name = "FORMAT")]
    compress: ptexpack::settings::Compression,
    /// Encoder effort for BC7: ultra-fast, very-fast, fast, basic, slow.
    #[arg(long, default_value = "fast", value_name = "Q")]
    bc_quality: ptexpack::settings::BcQuality,
    /// Boundary agreement passes after compressing (0: plain per-face encoding).
    #[arg(long, value_name = "N", default_value_t = ptexpack::settings::DEFAULT_BC_AGREE_PASSES,
          value_parser = clap::value_parser!(u32).range(0..=32))]
    bc_agree_passes: u32,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
    /// Convert even when the output directory already holds this output (same inputs,
    /// settings and ptexpack version), and replace a non-empty output directory that ptexpack
    /// did not write.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct ExportArgs {
    /// The texture.
    file: PathBuf,
    /// The directory to create (it must not exist, or be empty).
    #[arg(long, value_name = "DIR")]
    faces: PathBuf,
}

#[derive(Args)]
struct PackArgs {
    /// The mesh (.obj, .gltf, .glb): face count and adjacency (N-gons become subfaces).
    mesh: PathBuf,
    /// The per-face images (ID.png or ID.exr, bottom row v = 0; faces.json optional).
    #[arg(long, value_name = "DIR")]
    faces: PathBuf,
    /// The .ptx to write (atomically).
    #[arg(short, long, value_name = "OUT.ptx")]
    out: PathBuf,
}

#[derive(Args)]
struct BakeArgs {
    /// The model: .obj (with mtllib / usemtl / map_Kd and vt), .gltf or .glb (TEXCOORD_0,
    /// baseColorTexture).
    model: PathBuf,
    /// The .ptx to write (atomically).
    #[arg(short, long, value_name = "OUT.ptx")]
    out: PathBuf,
    /// Texels per source pixel along a face's edges: each face side is the next power of two
    /// of D × its length in texture pixels. Default 1.
    #[arg(long, value_name = "D", conflicts_with = "res")]
    texel_density: Option<f64>,
    /// Every face N×N texels (a power of two, 1 to 4096).
    #[arg(long, value_name = "N")]
    res: Option<u32>,
    /// K×K sample points per texel (1 to 16).
    #[arg(long, value_name = "K", default_value_t = 4)]
    samples: u32,
    /// uint8: colour sRGB-encoded as the source (convert with --color-space srgb);
    /// float32: linear.
    #[arg(long, value_name = "TYPE", default_value = "uint8", value_parser = ["uint8", "float32"])]
    data_type: String,
}

#[derive(Args)]
struct BatchArgs {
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
    shard: Option<ptexpack::batch::Shard>,
}

#[derive(Args)]
struct FilterArgs {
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

#[derive(Args)]
struct ReferenceArgs {
    /// A preset (plane, magnify, minify, grazing, cube, sphere, torus, stretched), an orbit view
    /// of an asset (asset:PATH.ptx[:VIEW], VIEW 0-3, mesh from the file's meta keys) or a scene
    /// JSON file.
    #[arg(long)]
    scene: String,
    /// Output EXR (channels R, G, B, A = coverage, face = dominant face id, edge = edge mask).
    #[arg(short, long)]
    out: PathBuf,
    /// Stratified samples per pixel axis (n of n x n, 1-64; default 16).
    #[arg(long, value_parser = clap::value_parser!(u32)
        .range(1..=i64::from(reference::conventions::MAX_SAMPLES_PER_AXIS)))]
    spp: Option<u32>,
    /// Jitter seed (default: a regular n x n grid).
    #[arg(long)]
    seed: Option<u64>,
    /// Image size override, WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Also write the projected face-edge mask as a PNG.
    #[arg(long)]
    edges_png: Option<PathBuf>,
    /// Also write the (procedural) scene as a real asset: DIR/NAME.obj and DIR/NAME.ptx.
    #[arg(long, value_name = "DIR")]
    write_asset: Option<PathBuf>,
}

#[derive(Args)]
struct CompareArgs {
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

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or("expected WIDTHxHEIGHT, e.g. 256x256")?;
    let p = |t: &str| {
        t.parse::<u32>()
            .ok()
            .filter(|&v| v > 0)
            .ok_or(format!("bad size {s:?}"))
    };
    Ok((p(w)?, p(h)?))
}

/// A face resolution limit: a power of two, never rounded silently.
fn parse_power_of_two(s: &str) -> Result<u32, String> {
    let n: u32 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a number (a power of two, e.g. 512)"))?;
    if n.is_power_of_two() {
        return Ok(n);
    }
    if n == 0 {
        return Err("0 is not a power of two (the smallest is 1)".into());
    }
    let below = 1u32 << (31 - n.leading_zeros());
    match below.checked_mul(2) {
        Some(above) => Err(format!(
            "{n} is not a power of two (the nearest are {below} and {above})"
        )),
        None => Err(format!(
            "{n} is not a power of two (the nearest is {below})"
        )),
    }
}

#[derive(Args)]
struct InfoArgs {
    /// A .ptx file, a mesh (.obj, .gltf, .glb), or a converted output directory (or its
    /// manifest.json).
    file: PathBuf,
    /// Print the reference dump schema (fields of the fixtures' *.dump.json) instead.
    #[arg(long)]
    json: bool,
    /// With --json: include texel arrays (for face data of at most --texel-limit texels).
    #[arg(long, requires = "json")]
    texels: bool,
    /// Largest face (or reduction), in texels, whose texels --texels prints.
    #[arg(long, default_value_t = 256, requires = "texels")]
    texel_limit: usize,
}

#[derive(Args)]
struct CheckArgs {
    /// The mesh (.obj, .gltf, .glb).
    mesh: PathBuf,
    /// The .ptx file whose face info is checked against the mesh.
    #[arg(long)]
    ptex: PathBuf,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Time the CPU reference renderer on every procedural preset.
    Reference {
        /// Image width and height in pixels.
        #[arg(long, default_value_t = 128)]
        size: u32,
        /// Samples per pixel axis.
        #[arg(long, default_value_t = 16)]
        spp: u32,
        /// Timed runs per scene (the median is reported, min and max beside it).
        #[arg(long, default_value_t = 3)]
        runs: usize,
    },
    /// Block-encoder speed (MB/s per format and --bc-quality, one thread: BC7 and BC1 of
    /// RGBA8, BC6H of RGBA16F) on FILE's corner-sampled arrays, and the whole --compress bc7
    /// step with and without the boundary agreement passes (mesh from the .ptx's meta keys).
    Bc {
        /// The .ptx file (with the standard mesh meta keys, as `bench make-input` writes).
        file: PathBuf,
        /// Timed runs (the median is reported).
        #[arg(long, default_value_t = 3)]
        runs: usize,
    },
    /// Decode every face at full resolution and report MB/s of texel data.
    Read {
        /// The .ptx file to decode.
        file: PathBuf,
        /// Timed runs (the median is reported, min and max beside it).
        #[arg(long, default_value_t = 5)]
        runs: usize,
    },
    /// The parts of converting FILE (mesh from its meta keys) apart: decode only, encode into a
    /// discarding sink, convert to disk, write the same files' bytes; medians and peak RSS.
    Convert {
        /// The .ptx file (with the standard mesh meta keys, as `bench make-input` writes).
        file: PathBuf,
        /// Timed runs of each.
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Runtimes to emit.
        #[arg(long, value_delimiter = ',', default_value = "discard,traverse")]
        runtime: Vec<ptexpack::Runtime>,
    },
    /// Convert the long-strip asset (2^LOG2 x 1 beside 1 x 2^LOG2) with each runtime alone.
    Strips {
        /// log2 of the strips' length (1 to 15).
        #[arg(long, default_value_t = 15)]
        log2: i8,
        /// Timed runs per runtime.
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Runtimes, each converted alone.
        #[arg(long, value_delimiter = ',', default_value = "discard,bordered")]
        runtime: Vec<ptexpack::Runtime>,
    },
    /// `bench convert` on generated grids of each face count: time and peak RSS per size.
    Scale {
        /// Face counts.
        #[arg(long, value_delimiter = ',', default_value = "1024,4096,16384")]
        sizes: Vec<usize>,
        /// Face resolution (a power of two).
        #[arg(long, default_value_t = 128)]
        res: usize,
        /// Timed runs of each part per size.
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Runtimes to emit.
        #[arg(long, value_delimiter = ',', default_value = "discard,traverse")]
        runtime: Vec<ptexpack::Runtime>,
    },
    /// One part of `bench convert`, run once in this process; prints seconds, peak RSS bytes
    /// and the process's CPU seconds (what `bench convert` runs in its child processes).
    #[command(hide = true)]
    Part {
        /// decode, discard-sink, disk or write-floor.
        part: String,
        file: PathBuf,
        #[arg(long, value_delimiter = ',', default_value = "discard,traverse")]
        runtime: Vec<ptexpack::Runtime>,
        /// Output directory of `disk`, and the layout `write-floor` copies.
        #[arg(long)]
        out: PathBuf,
    },
    /// Write a benchmark input: a grid of RGB8 faces, smooth content plus noise.
    MakeInput {
        /// The .ptx file to write (with the standard mesh meta keys).
        out: PathBuf,
        /// Number of faces (on a near-square grid).
        #[arg(long, default_value_t = 4096)]
        faces: usize,
        /// Face resolution (a power of two).
        #[arg(long, default_value_t = 128)]
        res: usize,
        /// Write the long-strip asset instead: 2^LOG2 x 1 beside 1 x 2^LOG2 (1 to 15).
        #[arg(long, value_name = "LOG2", conflicts_with_all = ["faces", "res"])]
        strips: Option<i8>,
    },
}

/// A failure and the exit code it earns.
enum Failure {
    Usage(anyhow::Error),
    Input(anyhow::Error),
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Input(e.into())
    }
}

type Outcome = Result<ExitCode, Failure>;

/// SIGINT and SIGTERM go to one thread (blocked everywhere else; threads inherit the mask, so
/// this runs before any other thread exists) that removes the output staging directories and
/// then ends the process by the same signal, as if there were no handler. Without it a Ctrl-C
/// would leave a staging directory as large as the output behind.
fn clean_up_on_signals() {
    // SAFETY: sigset_t is plain data that sigemptyset initialises; the calls only read and
    // write that set and this thread's signal mask.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        let spawned = std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                let mut sig: libc::c_int = 0;
                if libc::sigwait(&set, &mut sig) != 0 {
                    return;
                }
                ptexpack::output::dir::remove_live_staging();
                libc::signal(sig, libc::SIG_DFL);
                libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
                libc::raise(sig);
                // Not reached; in case the signal is ignored after all.
                libc::_exit(128 + sig);
            });
        if spawned.is_err() {
            // No handler thread: let the signals act as they would without one.
            libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
        }
    }
}

fn main() -> ExitCode {
    clean_up_on_signals();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return flag_error(e),
    };
    let result = match cli.command {
        Command::Info(a) => info(a),
        Command::Check(a) => check(a),
        Command::Filter(a) => filter(a),
        Command::Reference(a) => reference(a),
        Command::Compare(a) => compare(a),
        Command::Convert(a) => convert(a),
        Command::Batch(a) => batch(a),
        Command::Export(a) => export(a),
        Command::Pack(a) => pack(a),
        Command::Bake(a) => bake(a),
        Command::Bench(b) => bench(b),
        #[cfg(feature = "verify")]
        Command::Verify(a) => verify(a),
    };
    match result {
        Ok(code) => code,
        Err(f) => {
            let (code, e) = match f {
                Failure::Usage(e) => (2, e),
                Failure::Input(e) => (1, e),
            };
            eprintln!("ptexpack: {}", one_line(&e));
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

/// The error chain joined into one line, so the file and the cause stay together.
fn one_line(e: &anyhow::Error) -> String {
    ptexpack::batch::error_line(e.as_ref())
}

/// A file the command is to write: its directory must exist and take a new file, the path
/// must not be a directory, and its extension must be `ext` (when given). Checked before any
/// work, so a usage error costs nothing and leaves nothing behind.
fn output_file(p: &Path, flag: &str, ext: Option<&str>) -> Result<(), Failure> {
    let usage = |m: String| Err(Failure::Usage(anyhow!("{}: {m}", p.display())));
    if let Some(ext) = ext {
        let has = p
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if has.as_deref() != Some(ext) {
            return usage(format!(
                "{flag} writes .{ext}; give a file name ending in .{ext}"
            ));
        }
    }
    if p.is_dir() {
        return usage(format!("{flag}: is a directory"));
    }
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return usage(format!(
            "{flag}: the directory {} does not exist",
            dir.display()
        ));
    }
    // Outputs are written to a temporary file beside the target and renamed: the directory
    // must take a new file.
    let probe = dir.join(format!(".ptexpack-probe.{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => usage(format!("{flag}: cannot write in {}: {e}", dir.display())),
    }
}

/// Which exit code a reference-layer failure earns: a request no file is to blame for
/// (unknown preset, bad view, bad render settings) is a usage error.
fn reference_failure(e: reference::ReferenceError) -> Failure {
    match e {
        reference::ReferenceError::Usage(_) => Failure::Usage(e.into()),
        e => Failure::Input(e.into()),
    }
}

/// A path the user named must be an existing file; anything else is a usage error.
fn input_file(p: &Path) -> Result<(), Failure> {
    match std::fs::metadata(p) {
        Ok(m) if m.is_dir() => Err(Failure::Usage(anyhow!("{}: is a directory", p.display()))),
        Ok(_) => Ok(()),
        Err(e) => Err(Failure::Usage(anyhow!("{}: {e}", p.display()))),
    }
}

/// A directory the user named must exist; anything else is a usage error.
fn input_dir(p: &Path) -> Result<(), Failure> {
    match std::fs::metadata(p) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(Failure::Usage(anyhow!(
            "{}: is not a directory",
            p.display()
        ))),
        Err(e) => Err(Failure::Usage(anyhow!("{}: {e}", p.display()))),
    }
}

/// An output file's directory must exist, checked before any work (a usage error).
fn writable_dir_of(p: &Path, what: &str) -> Result<(), Failure> {
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if dir.is_dir() {
        Ok(())
    } else {
        Err(Failure::Usage(anyhow!(
            "{}: the {what}'s directory does not exist",
            p.display()
        )))
    }
}

fn is_mesh(p: &Path) -> bool {
    matches!(
        p.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("obj" | "gltf" | "glb")
    )
}

fn print(s: &str) -> Outcome {
    let mut out = std::io::stdout().lock();
    // A closed pipe (`| head`) is not an error worth a message.
    match out.write_all(s.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        r => r.context("writing to stdout")?,
    }
    Ok(ExitCode::SUCCESS)
}

fn info(a: InfoArgs) -> Outcome {
    let manifest_dir = if a.file.is_dir() {
        if !a.file.join(format::manifest::MANIFEST_FILE).is_file() {
            return Err(Failure::Usage(anyhow!(
                "{}: is a directory, not a converted output (no manifest.json)",
                a.file.display()
            )));
        }
        Some(a.file.clone())
    } else if a.file.file_name().and_then(|n| n.to_str()) == Some(format::manifest::MANIFEST_FILE) {
        Some(match a.file.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        })
    } else {
        None
    };
    if let Some(dir) = manifest_dir {
        if a.json {
            return Err(Failure::Usage(anyhow!(
                "{}: --json dumps a .ptx file; the manifest is JSON already",
                a.file.display()
            )));
        }
        let m = format::manifest::Manifest::read(&dir)?;
        return print(&describe::manifest_summary(&m, &dir));
    }
    input_file(&a.file)?;
    if is_mesh(&a.file) {
        let m = mesh::load(&a.file)?;
        // A mesh Ptex cannot use still gets its statistics, then the reason.
        return match mesh::Topology::quad(&m) {
            Ok(topo) => print(&format!("{topo}\n")),
            Err(e) => {
                print(&mesh::MeshAnalysis::new(&m).to_string())?;
                Err(e.into())
            }
        };
    }
    let r = PtexReader::open(&a.file)?;
    if a.json {
        let premult = match r.info().alpha_channel {
            Some(_) => Some(PtexReader::open_with(
                &a.file,
                ReadOptions { premultiply: true },
            )?),
            None => None,
        };
        let opts = dump::DumpOptions {
            texel_limit: a.texels.then_some(a.texel_limit),
        };
        let v = dump::dump_json(&r, premult.as_ref(), opts)?;
        let mut s = serde_json::to_string_pretty(&v)?;
        s.push('\n');
        return print(&s);
    }
    let size = std::fs::metadata(&a.file).map(|m| m.len()).unwrap_or(0);
    print(&dump::summary(&r, size))
}

fn check(a: CheckArgs) -> Outcome {
    input_file(&a.mesh)?;
    input_file(&a.ptex)?;
    let r = PtexReader::open(&a.ptex)?;
    let m = mesh::load_for(&a.mesh, r.info().mesh_type)?;
    let options = mesh::TopologyOptions {
        mesh_type: r.info().mesh_type,
        ..Default::default()
    };
    let topo = mesh::Topology::build(&m, &options)?;
    let mut diffs = check::compare_topology(&topo, &r);
    if !diffs.is_empty() && check::unrecovered_match(&a.mesh, &options, &r)?.is_some() {
        diffs.clear();
    }
    if diffs.is_empty() {
        print(&format!(
            "{} and {}: consistent ({} faces)\n",
            a.mesh.display(),
            a.ptex.display(),
            r.info().nfaces
        ))
    } else {
        let mut s = format!(
            "{} and {}: {} difference{}\n",
            a.mesh.display(),
            a.ptex.display(),
            diffs.len(),
            if diffs.len() == 1 { "" } else { "s" }
        );
        for d in check::capped_differences(&diffs) {
            s.push_str(&format!("  {d}\n"));
        }
        if check::reversed_winding_matches(&m, &options, &r) {
            s.push_str(&format!("hint: {}\n", check::REVERSED_WINDING_HINT));
        }
        if mesh::is_gltf(&a.mesh) && r.info().mesh_type == ptex::format::MeshType::Quad {
            s.push_str(&format!("hint: {}\n", check::recovery_hint(&m)));
        }
        print(&s)?;
        Ok(ExitCode::from(1))
    }
}

fn filter(a: FilterArgs) -> Outcome {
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

fn reference(a: ReferenceArgs) -> Outcome {
    output_file(&a.out, "-o", Some("exr"))?;
    if let Some(p) = &a.edges_png {
        output_file(p, "--edges-png", Some("png"))?;
    }
    // An unknown preset or view is refused before the asset is written or anything rendered.
    reference::Scene::load(&a.scene).map_err(reference_failure)?;
    let opts = reference::ReferenceOptions {
        samples_per_axis: a.spp,
        seed: a.seed,
        size: a.size,
        edges_png: a.edges_png,
    };
    // The asset first: a scene that cannot be written as one (an asset scene) fails before
    // anything is rendered.
    if let Some(dir) = &a.write_asset {
        let w =
            reference::asset::write_named_scene_asset(&a.scene, dir).map_err(reference_failure)?;
        print(&format!("{w}\n"))?;
    }
    let rep = reference::render_scene_to_exr(&a.scene, &a.out, &opts).map_err(reference_failure)?;
    print(&format!("{rep}\n"))
}

fn compare(a: CompareArgs) -> Outcome {
    input_file(&a.test)?;
    input_file(&a.reference)?;
    if let Some(p) = &a.heatmap {
        output_file(p, "--heatmap", Some("png"))?;
    }
    let opts = reference::metrics::CompareOptions {
        edges: a.edges,
        heatmap: a.heatmap,
        heatmap_scale: a.heatmap_scale,
    };
    let rep = reference::metrics::compare_files(&a.test, &a.reference, &opts)
        .map_err(reference_failure)?;
    if a.json {
        print(&format!("{}\n", serde_json::to_string_pretty(&rep)?))
    } else {
        print(&format!("{rep}\n"))
    }
}

impl ConvertOptions {
    /// These options as `convert` flags again, for the commands a build file runs.
    fn to_args(&self) -> Vec<String> {
        let names: Vec<&str> = self.runtime.iter().map(|r| r.name()).collect();
        let mut v = vec!["--runtime".to_string(), names.join(",")];
        let mut opt = |flag: &str, value: Option<String>| {
            if let Some(x) = value {
                v.push(flag.to_string());
                v.push(x);
            }
        };
        opt("--max-res", self.max_res.map(|x| x.to_string()));
        opt("--texel-density", self.texel_density.map(|x| x.to_string()));
        opt("--mip-levels", self.mip_levels.map(|x| x.to_string()));
        opt("--format", Some(self.format.clone()));
        opt("--float", Some(self.float.clone()));
        opt("--color-space", Some(self.color_space.name().to_string()));
        opt("--zstd", self.zstd.map(|x| x.to_string()));
        opt("--memory", self.memory.map(|x| x.to_string()));
        opt(
            "--atlas-padding",
            (self.atlas_padding != 4).then(|| self.atlas_padding.to_string()),
        );
        // Only where not the default: the commands of existing build files stay as they were.
        use ptexpack::settings::{BcQuality, Compression, DEFAULT_BC_AGREE_PASSES};
        opt(
            "--compress",
            (self.compress != Compression::None).then(|| self.compress.name().to_string()),
        );
        opt(
            "--bc-quality",
            (self.bc_quality != BcQuality::default()).then(|| self.bc_quality.name().to_string()),
        );
        opt(
            "--bc-agree-passes",
            (self.bc_agree_passes != DEFAULT_BC_AGREE_PASSES)
                .then(|| self.bc_agree_passes.to_string()),
        );
        if self.quiet {
            v.push("--quiet".to_string());
        }
        if self.force {
            v.push("--force".to_string());
        }
        v
    }

    fn settings(self, mesh: Option<PathBuf>, ptex: PathBuf, out: PathBuf) -> ptexpack::Settings {
        use ptexpack::settings::{FloatFormat, OutputFormat};
        let mut s = ptexpack::Settings::new(mesh, ptex, out);
        s.runtimes = self.runtime;
        s.max_res = self.max_res;
        s.texel_density = self.texel_density;
        s.mip_levels = self.mip_levels;
        s.format = if self.format == "png" {
            OutputFormat::Png
        } else {
            OutputFormat::Ktx2
        };
        s.float_format = if self.float == "f32" {
            FloatFormat::F32
        } else {
            FloatFormat::F16
        };
        s.color_space = self.color_space;
        s.zstd = self.zstd;
        if let Some(m) = self.memory {
            s.memory = m << 20;
        }
        s.atlas_padding = self.atlas_padding;
        s.compress = self.compress;
        s.bc_quality = self.bc_quality;
        s.bc_agree_passes = self.bc_agree_passes;
        s.progress = !self.quiet;
        s.force = self.force;
        s.incremental = !self.force;
        s
    }
}

/// Which exit code a conversion failure earns: bad flags and an unusable output directory are
/// usage errors; everything about the input files is bad input.
fn convert_failure(e: ptexpack::ConvertError) -> Failure {
    use ptexpack::ConvertError as E;
    match e {
        E::Output(_) => Failure::Usage(e.into()),
        e if e.is_usage() => Failure::Usage(e.into()),
        e => Failure::Input(e.into()),
    }
}

fn convert(a: ConvertArgs) -> Outcome {
    if let Some(m) = &a.mesh {
        input_file(m)?;
    }
    if let Some(p) = &a.ptex {
        input_file(p)?;
    }
    if let Some(d) = &a.faces {
        input_dir(d)?;
    }
    if let Some(r) = &a.report {
        output_file(r, "--report", None)?;
    }
    let target = a.out.join(format::manifest::MANIFEST_FILE);
    if let Some(d) = &a.depfile {
        // Inside OUTDIR (ninja's `$out.d`) it is written after the swap, so that directory
        // need not exist yet.
        if d.parent() != Some(a.out.as_path()) {
            writable_dir_of(d, "depfile")?;
        }
    }
    let mut s = a
        .options
        .settings(a.mesh, a.ptex.unwrap_or_default(), a.out);
    s.faces = a.faces;
    s.report = a.report;
    if let Some(file) = a.views {
        let mut v = ptexpack::settings::ViewBudgetSettings::new(file);
        v.texels_per_pixel = a.texels_per_pixel.unwrap_or(v.texels_per_pixel);
        v.anisotropy = a.anisotropy.unwrap_or(v.anisotropy);
        s.views = Some(v);
    }
    let report = ptexpack::convert(&s).map_err(convert_failure)?;
    if let Some(d) = &a.depfile {
        // Also on an up-to-date skip: a build system that lost its deps log still learns them.
        let read = ptexpack::convert::input_files(&s).map_err(convert_failure)?;
        let read: Vec<&Path> = read.iter().map(PathBuf::as_path).collect();
        let text = ptexpack::buildsys::depfile(&target, &read);
        ptex::write_atomic(d, text.as_bytes(), false)
            .with_context(|| format!("{}: writing the depfile", d.display()))?;
    }
    print(&report.to_string())
}

fn batch(a: BatchArgs) -> Outcome {
    use ptexpack::batch;
    let usage = |e: batch::BatchError| {
        if e.is_usage() {
            Failure::Usage(e.into())
        } else {
            Failure::Input(e.into())
        }
    };
    if a.jobs == 0 {
        return Err(usage(batch::BatchError::Jobs));
    }
    if let Some(r) = &a.report {
        writable_dir_of(r, "report")?;
    }
    if let Some(n) = &a.emit_ninja {
        writable_dir_of(n, "ninja file")?;
    }
    let mut assets = batch::collect(&a.inputs, &a.out).map_err(usage)?;
    if let Some(sh) = a.shard {
        // Collected (and checked for clashes) whole first, so every shard refuses the same
        // bad inputs; a shard may end up empty, which is success.
        assets.retain(|x| sh.holds(x));
    }
    if let Some(n) = &a.emit_ninja {
        let exe = std::env::current_exe().context("the path of the running ptexpack")?;
        let edges: Vec<ptexpack::buildsys::NinjaEdge> = assets
            .iter()
            .map(|x| ptexpack::buildsys::NinjaEdge {
                mesh: x.mesh.as_deref(),
                ptex: &x.ptex,
                out_dir: &x.out_dir,
            })
            .collect();
        let text = ptexpack::buildsys::ninja_file(&exe, &a.options.to_args(), &edges);
        ptex::write_atomic(n, text.as_bytes(), false)
            .with_context(|| format!("{}: writing the ninja file", n.display()))?;
        return print(&format!("{}: {} build edges\n", n.display(), edges.len()));
    }
    let created = batch::prepare_out_root(&a.out).map_err(usage)?;
    let template = a.options.settings(None, PathBuf::new(), PathBuf::new());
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
    .map_err(usage)?;
    if created && summary.converted() + summary.up_to_date() == 0 {
        // Only succeeds when empty: nothing of a wholly failed batch is left behind.
        let _ = std::fs::remove_dir(&a.out);
    }
    if let Some(r) = &a.report {
        summary.write_report(r).map_err(usage)?;
    }
    print(&format!("{summary}\n"))?;
    Ok(ExitCode::from(if summary.failed() == 0 { 0 } else { 1 }))
}

fn export(a: ExportArgs) -> Outcome {
    use mesh::faces::{self, FacesError};
    use ptexpack::input::faces_export::{self, ExportError};
    input_file(&a.file)?;
    faces::check_out_dir(&a.faces).map_err(|e| Failure::Usage(e.into()))?;
    let r = faces_export::export(&a.file, &a.faces).map_err(|e| match e {
        ExportError::Faces(FacesError::Output { .. }) => Failure::Usage(e.into()),
        e => Failure::Input(e.into()),
    })?;
    print(&format!(
        "{}: {} faces as .{} ({:.2} MB)\n",
        a.faces.display(),
        r.faces,
        r.extension,
        r.bytes as f64 / 1e6
    ))
}

fn pack(a: PackArgs) -> Outcome {
    input_file(&a.mesh)?;
    input_dir(&a.faces)?;
    output_file(&a.out, "-o", Some("ptx"))?;
    let r = ptexpack::input::faces_export::pack(&a.mesh, &a.faces, &a.out)
        .map_err(|e| Failure::Input(e.into()))?;
    print(&format!(
        "{}: {} faces, {} x{}, {} bytes\n",
        a.out.display(),
        r.faces,
        r.spec.data_type.name(),
        r.spec.nchannels,
        r.bytes
    ))
}

fn bake(a: BakeArgs) -> Outcome {
    use ptexpack::input::bake::{self, Resolution, Storage};
    input_file(&a.model)?;
    output_file(&a.out, "-o", Some("ptx"))?;
    let usage = |m: String| Err(Failure::Usage(anyhow!(m)));
    let resolution = match (a.res, a.texel_density) {
        (Some(n), _) => {
            if !n.is_power_of_two() || n > 1 << bake::MAX_LOG2 {
                return usage(format!("--res {n}: give a power of two from 1 to 4096"));
            }
            Resolution::Fixed {
                log2: n.trailing_zeros() as i8,
            }
        }
        (None, Some(d)) if !(d.is_finite() && d > 0.0 && d <= 64.0) => {
            return usage(format!(
                "--texel-density {d}: give a number over 0, at most 64"
            ));
        }
        (None, d) => Resolution::Density(d.unwrap_or(1.0)),
    };
    if !(1..=bake::MAX_SAMPLES).contains(&a.samples) {
        return usage(format!(
            "--samples {}: give 1 to {}",
            a.samples,
            bake::MAX_SAMPLES
        ));
    }
    let options = bake::BakeOptions {
        resolution,
        samples: a.samples,
        storage: match a.data_type.as_str() {
            "float32" => Storage::Linear32,
            _ => Storage::Srgb8,
        },
        ..Default::default()
    };
    let started = std::time::Instant::now();
    let r = bake::bake(&a.model, &a.out, &options).map_err(|e| Failure::Input(e.into()))?;
    let secs = started.elapsed().as_secs_f64();
    print(&format!(
        "{}: {} faces ({} quads recovered from triangle pairs, {} polygons as subfaces), {} texels, {} x{}, {} bytes, {:.0} texels/s\n",
        a.out.display(),
        r.faces,
        r.recovered_quads,
        r.subface_polygons,
        r.texels,
        r.spec.data_type.name(),
        r.spec.nchannels,
        r.bytes,
        r.texels as f64 / secs.max(1e-9)
    ))
}

fn bench(b: BenchCommand) -> Outcome {
    match b {
        BenchCommand::Reference { size, spp, runs } => {
            if size == 0 || spp == 0 || runs == 0 {
                return Err(Failure::Usage(anyhow!(
                    "--size, --spp and --runs must be at least 1"
                )));
            }
            let lines: Vec<String> = ptexpack_cli::bench::reference(size, spp, runs)?
                .iter()
                .map(|t| t.to_string())
                .collect();
            print(&format!(
                "{size}x{size} px, {spp}x{spp} samples/px:\n{}\n",
                lines.join("\n")
            ))
        }
        BenchCommand::Bc { file, runs } => {
            input_file(&file)?;
            if runs == 0 {
                return Err(Failure::Usage(anyhow!("--runs must be at least 1")));
            }
            let lines = ptexpack_cli::bench::bc(&file, runs).map_err(convert_failure)?;
            print(&format!(
                "{}
",
                lines.join(
                    "
"
                )
            ))
        }
        BenchCommand::Read { file, runs } => {
            input_file(&file)?;
            if runs == 0 {
                return Err(Failure::Usage(anyhow!("--runs must be at least 1")));
            }
            let rep = ptexpack_cli::bench::read(&file, runs)?;
            print(&format!("{rep}\n"))
        }
        BenchCommand::Convert {
            file,
            runs,
            runtime,
        } => {
            input_file(&file)?;
            if runs == 0 {
                return Err(Failure::Usage(anyhow!("--runs must be at least 1")));
            }
            let exe = std::env::current_exe()?;
            let parts =
                ptexpack_cli::bench::parts(&exe, &file, runs, &runtime).map_err(convert_failure)?;
            print(&format!(
                "{}: {} runs of each part, each in its own process:\n{}",
                file.display(),
                runs,
                ptexpack_cli::bench::format_parts("", &parts)
            ))
        }
        BenchCommand::Scale {
            sizes,
            res,
            runs,
            runtime,
        } => {
            if runs == 0 || sizes.contains(&0) || !res.is_power_of_two() || res > 1 << 15 {
                return Err(Failure::Usage(anyhow!(
                    "--runs and --sizes must be at least 1, --res a power of two up to 32768"
                )));
            }
            let exe = std::env::current_exe()?;
            for (n, parts) in ptexpack_cli::bench::scale(&exe, &sizes, res, runs, &runtime)
                .map_err(convert_failure)?
            {
                print(&format!(
                    "{n} faces of {res}x{res}:\n{}",
                    ptexpack_cli::bench::format_parts("  ", &parts)
                ))?;
            }
            Ok(ExitCode::SUCCESS)
        }
        BenchCommand::Part {
            part,
            file,
            runtime,
            out,
        } => {
            let Some(p) = ptexpack_cli::bench::Part::parse(&part) else {
                return Err(Failure::Usage(anyhow!(
                    "unknown part {part:?} (decode, discard-sink, disk, write-floor)"
                )));
            };
            let secs =
                ptexpack_cli::bench::run_part(p, &file, &runtime, &out).map_err(convert_failure)?;
            let rss = ptexpack_cli::bench::peak_rss().unwrap_or(0);
            let cpu = ptexpack_cli::bench::cpu_seconds().unwrap_or(f64::NAN);
            print(&format!("{secs} {rss} {cpu}\n"))
        }
        BenchCommand::Strips {
            log2,
            runs,
            runtime,
        } => {
            if !(1..=15).contains(&log2) || runs == 0 {
                return Err(Failure::Usage(anyhow!(
                    "--log2 must be 1 to 15 and --runs at least 1"
                )));
            }
            let lines: Vec<String> = ptexpack_cli::bench::strips(log2, runs, &runtime)
                .map_err(convert_failure)?
                .iter()
                .map(|t| t.to_string())
                .collect();
            print(&format!(
                "strips 2^{log2} x 1 beside 1 x 2^{log2}:\n{}\n",
                lines.join("\n")
            ))
        }
        BenchCommand::MakeInput {
            out,
            strips: Some(log2),
            ..
        } => {
            if !(1..=15).contains(&log2) {
                return Err(Failure::Usage(anyhow!("--strips must be 1 to 15")));
            }
            let bytes = ptexpack::input::synth::write_strip_asset(&out, log2)?;
            print(&format!(
                "{}: 2^{log2} x 1 beside 1 x 2^{log2} RGB8, {bytes} bytes\n",
                out.display()
            ))
        }
        BenchCommand::MakeInput {
            out, faces, res, ..
        } => {
            if faces == 0 || !res.is_power_of_two() || res > 1 << 15 {
                return Err(Failure::Usage(anyhow!(
                    "--faces must be at least 1 and --res a power of two up to 32768"
                )));
            }
            let bytes = ptexpack_cli::bench::make_input(&out, faces, res)?;
            print(&format!(
                "{}: {faces} faces of {res}x{res} RGB8, {bytes} bytes\n",
                out.display()
            ))
        }
    }
}

#[cfg(feature = "verify")]
fn verify(a: VerifyArgs) -> Outcome {
    use ptexpack_cli::suite::{self, AssetInput, SuiteOptions};
    use verify::{self, Gpu, RuntimeKind};
    let usage = |m: String| Failure::Usage(anyhow!(m));
    let runtimes = if a.runtime.is_empty() {
        None
    } else {
        Some(
            a.runtime
                .iter()
                .map(|r| {
                    RuntimeKind::parse(r).ok_or_else(|| {
                        let names: Vec<&str> =
                            verify::ALL_RUNTIMES.iter().map(|r| r.name()).collect();
                        usage(format!(
                            "unknown runtime {r:?} (one of: {})",
                            names.join(", ")
                        ))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?,
        )
    };
    if let Some(m) = a.msaa.iter().find(|&&m| !matches!(m, 1 | 2 | 4 | 8 | 16)) {
        return Err(usage(format!("--msaa {m}: rates are 1, 2, 4, 8 or 16")));
    }
    if a.spp == 0 || a.spp > reference::conventions::MAX_SAMPLES_PER_AXIS {
        return Err(usage(format!(
            "--spp {}: must be in 1..={}",
            a.spp,
            reference::conventions::MAX_SAMPLES_PER_AXIS
        )));
    }
    // --views: orbit view numbers, or a VIEWS.json file (checked before any work).
    let (orbit, cameras) = match a.views.as_deref() {
        None => (vec![0, 1, 2, 3], None),
        Some(list)
            if !list.is_empty()
                && list
                    .split(',')
                    .all(|v| !v.is_empty() && v.bytes().all(|b| b.is_ascii_digit())) =>
        {
            let views: Vec<usize> = list
                .split(',')
                .map(|v| v.parse::<usize>().unwrap_or(usize::MAX))
                .collect();
            if let Some(v) = views.iter().find(|&&v| v > 3) {
                let v = if *v == usize::MAX {
                    list.to_string()
                } else {
                    v.to_string()
                };
                return Err(usage(format!("--views {v}: orbit views are 0-3")));
            }
            (views, None)
        }
        Some(file) => {
            if a.asset.is_none() {
                return Err(usage(format!(
                    "--views {file}: a views file is rendered for --asset OUTDIR"
                )));
            }
            if a.size.is_some() {
                return Err(usage(format!(
                    "--views {file}: the views carry their image sizes; leave out --size"
                )));
            }
            let v = reference::views::Views::read(Path::new(file))
                .map_err(|e| Failure::Usage(e.into()))?;
            (Vec::new(), Some(v))
        }
    };
    let asset = match (a.asset, a.ptex) {
        (Some(out_dir), Some(ptex)) => {
            input_file(&ptex)?;
            if let Some(m) = &a.mesh {
                input_file(m)?;
            }
            if !out_dir.join("manifest.json").is_file() {
                return Err(usage(format!(
                    "{}: not a converted output directory (no manifest.json)",
                    out_dir.display()
                )));
            }
            Some(AssetInput {
                out_dir,
                ptex,
                mesh: a.mesh,
                views: orbit,
                cameras,
            })
        }
        _ => None,
    };
    let scenes = if a.scene.is_empty() && asset.is_none() {
        reference::scene::PRESETS
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        a.scene
    };
    // A scene that does not load is a usage error before any device or conversion work.
    for s in &scenes {
        reference::Scene::load(s).map_err(|e| {
            if matches!(e, reference::ReferenceError::Usage(_)) {
                Failure::Usage(e.into())
            } else {
                Failure::Input(e.into())
            }
        })?;
    }
    if !a.sweep_max_res.is_empty() && scenes.is_empty() {
        return Err(usage(
            "--sweep-max-res converts the --scene presets again; there are none with --asset alone"
                .into(),
        ));
    }
    let opts = SuiteOptions {
        scenes,
        asset,
        verify: verify::Options {
            runtimes,
            msaa: a.msaa,
            spp: a.spp,
            images: None,
            frames: a.frames,
            time_size: a.time_size,
        },
        size: a.size,
        report_dir: a.out,
        sweep_max_res: a.sweep_max_res,
        compress: a.compress,
    };
    let gpu = Gpu::new().map_err(|e| Failure::Usage(e.into()))?;
    let report = suite::run(&gpu, &opts).map_err(|e| {
        if e.is_usage() {
            Failure::Usage(e.into())
        } else {
            Failure::Input(e.into())
        }
    })?;
    print(&format!(
        "{}{}report: {}\npage: {}\n",
        report.table(),
        report.summary(),
        opts.report_dir.join("report.json").display(),
        opts.report_dir.join("index.html").display()
    ))
}
