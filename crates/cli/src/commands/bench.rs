//! `ptexpack bench`: timings of the stages and their inputs (the drivers are the cli
//! library's [`ptexpack_cli::bench`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Subcommand;

use format::Runtime;

use super::{classified, input_file, parse_size, print, Failure, Outcome};

/// `WIDTHxHEIGHT`, or a bare `N` for NxN (what `bench reference --size` took before).
fn parse_square_or_size(s: &str) -> Result<(u32, u32), String> {
    match s.parse::<u32>() {
        Ok(0) => Err("0: the size must be at least 1".to_string()),
        Ok(n) => Ok((n, n)),
        Err(_) => parse_size(s),
    }
}

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Time the CPU reference renderer on every procedural preset.
    Reference {
        /// Image size, WIDTHxHEIGHT (as everywhere else; a bare N is NxN).
        #[arg(long, value_name = "WxH", default_value = "128x128", value_parser = parse_square_or_size)]
        size: (u32, u32),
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
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "banded",
            hide_possible_values = true
        )]
        runtime: Vec<Runtime>,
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
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "discard,bordered",
            hide_possible_values = true
        )]
        runtime: Vec<Runtime>,
    },
    /// `bench convert` on generated grids of each face count: time, CPU and peak RSS per size.
    Scale {
        /// Face counts.
        #[arg(long, value_delimiter = ',', default_value = "1024,4096,16384")]
        sizes: Vec<usize>,
        /// Face resolution (a power of two).
        #[arg(long, default_value_t = 128, conflicts_with = "mixed")]
        res: usize,
        /// The mixed asset instead (see `make-input --mixed`).
        #[arg(long)]
        mixed: bool,
        /// Timed runs of each part per size.
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Runtimes to emit.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "banded",
            hide_possible_values = true
        )]
        runtime: Vec<Runtime>,
    },
    /// One part of `bench convert`, run once in this process; prints seconds, peak RSS bytes
    /// and the process's CPU seconds (what `bench convert` runs in its child processes).
    #[command(hide = true)]
    Part {
        /// decode, discard-sink, disk or write-floor.
        part: String,
        file: PathBuf,
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "banded",
            hide_possible_values = true
        )]
        runtime: Vec<Runtime>,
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
        /// Write the mixed asset instead, as production assets are: RGBA8 (1 in 8 faces with
        /// a varying alpha, 1 in 32 constant), each side 16 to 256 texels, aspect up to 8:1;
        /// 65536 faces hold about 1.1 GB of texels.
        #[arg(long, conflicts_with_all = ["res", "strips"])]
        mixed: bool,
        /// Write the long-strip asset instead: 2^LOG2 x 1 beside 1 x 2^LOG2 (1 to 15).
        #[arg(long, value_name = "LOG2", conflicts_with_all = ["faces", "res"])]
        strips: Option<i8>,
    },
}

pub fn run(b: BenchCommand) -> Outcome {
    match b {
        BenchCommand::Reference { size, spp, runs } => {
            if spp == 0 || runs == 0 {
                return Err(Failure::usage("--spp and --runs must be at least 1"));
            }
            let lines: Vec<String> = ptexpack_cli::bench::reference(size, spp, runs)?
                .iter()
                .map(|t| t.to_string())
                .collect();
            print(&format!(
                "{}x{} px, {spp}x{spp} samples/px:\n{}\n",
                size.0,
                size.1,
                lines.join("\n")
            ))
        }
        BenchCommand::Bc { file, runs } => {
            input_file(&file)?;
            if runs == 0 {
                return Err(Failure::usage("--runs must be at least 1"));
            }
            let lines = ptexpack_cli::bench::bc(&file, runs).map_err(classified)?;
            print(&format!("{}\n", lines.join("\n")))
        }
        BenchCommand::Read { file, runs } => {
            input_file(&file)?;
            if runs == 0 {
                return Err(Failure::usage("--runs must be at least 1"));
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
                return Err(Failure::usage("--runs must be at least 1"));
            }
            let exe = std::env::current_exe()?;
            let parts =
                ptexpack_cli::bench::parts(&exe, &file, runs, &runtime).map_err(classified)?;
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
            mixed,
            runs,
            runtime,
        } => {
            if runs == 0 || sizes.contains(&0) || !res.is_power_of_two() || res > 1 << 15 {
                return Err(Failure::usage(
                    "--runs and --sizes must be at least 1, --res a power of two up to 32768",
                ));
            }
            let exe = std::env::current_exe()?;
            let input = if mixed {
                ptexpack_cli::bench::Input::Mixed
            } else {
                ptexpack_cli::bench::Input::Grid(res)
            };
            for s in ptexpack_cli::bench::scale(&exe, &sizes, input, runs, &runtime)
                .map_err(classified)?
            {
                print(&format!(
                    "{} faces ({}, {:.1} M texels):\n{}",
                    s.faces,
                    input.describe(),
                    s.texels as f64 / 1e6,
                    ptexpack_cli::bench::format_parts("  ", &s.parts)
                ))?;
                print(&format!(
                    "  disk cpu per texel {:.2} ns\n",
                    ptexpack_cli::bench::cpu_median_of(&s.parts, ptexpack_cli::bench::Part::Disk)
                        * 1e9
                        / s.texels.max(1) as f64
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
                return Err(Failure::usage(format!(
                    "unknown part {part:?} (decode, discard-sink, disk, write-floor)"
                )));
            };
            let secs =
                ptexpack_cli::bench::run_part(p, &file, &runtime, &out).map_err(classified)?;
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
                return Err(Failure::usage(
                    "--log2 must be 1 to 15 and --runs at least 1",
                ));
            }
            let lines: Vec<String> = ptexpack_cli::bench::strips(log2, runs, &runtime)
                .map_err(classified)?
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
                return Err(Failure::usage("--strips must be 1 to 15"));
            }
            let bytes = ptexpack::input::synth::write_strip_asset(&out, log2)?;
            print(&format!(
                "{}: 2^{log2} x 1 beside 1 x 2^{log2} RGB8, {bytes} bytes\n",
                out.display()
            ))
        }
        BenchCommand::MakeInput {
            out,
            faces,
            mixed: true,
            ..
        } => {
            if faces == 0 {
                return Err(Failure::usage("--faces must be at least 1"));
            }
            let bytes = ptexpack::input::synth::write_mixed_asset(&out, faces)?;
            print(&format!(
                "{}: {faces} faces of 16x16 to 256x256 RGBA8, {bytes} bytes\n",
                out.display()
            ))
        }
        BenchCommand::MakeInput {
            out, faces, res, ..
        } => {
            if faces == 0 || !res.is_power_of_two() || res > 1 << 15 {
                return Err(Failure::usage(
                    "--faces must be at least 1 and --res a power of two up to 32768",
                ));
            }
            let bytes = ptexpack_cli::bench::make_input(&out, faces, res)?;
            print(&format!(
                "{}: {faces} faces of {res}x{res} RGB8, {bytes} bytes\n",
                out.display()
            ))
        }
    }
}
