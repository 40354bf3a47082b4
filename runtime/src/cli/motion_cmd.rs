//! `pamd motion`: look into dance files and convert them to the project's own file or BVH.

use super::out_file::OutFile;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::motion::io::{LoadOptions, load, save};
use crate::motion::resample::to_fps;
use crate::motion::{Fps, Motion};

/// Options of `pamd motion`.
#[derive(Debug, Args)]
pub struct MotionArgs {
    #[command(subcommand)]
    command: MotionCommand,
}

#[derive(Debug, Subcommand)]
enum MotionCommand {
    /// Format, frames, frame rate, duration, root travel and non-finite frames of a file.
    Info {
        /// A .pkl (AIST++, EDGE), .npz (pamd, AMASS, dance-with-melody) or .bvh file.
        file: PathBuf,
        /// Keep the longest run of finite frames instead of failing on NaN.
        #[arg(long)]
        trim_non_finite: bool,
    },
    /// Convert any readable motion to a pamd .npz or a .bvh, resampled.
    Convert {
        /// The motion to read.
        input: PathBuf,
        /// The file to write: .npz (pamd motion file) or .bvh.
        output: PathBuf,
        /// Output frame rate, frames per second.
        #[arg(long, default_value_t = 30.0, value_parser = parse_fps)]
        fps: f64,
        /// Keep the longest run of finite frames instead of failing on NaN.
        #[arg(long)]
        trim_non_finite: bool,
        /// Replace the output if it exists.
        #[arg(long)]
        force: bool,
    },
}

fn parse_fps(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    Fps::new(v).map(Fps::get).map_err(|e| e.to_string())
}

/// Run `pamd motion`.
pub fn run(args: MotionArgs) -> anyhow::Result<()> {
    match args.command {
        MotionCommand::Info {
            file,
            trim_non_finite,
        } => {
            let m = load(&file, &LoadOptions { trim_non_finite })
                .with_context(|| format!("reading {}", file.display()))?;
            print!("{}", describe(&m));
            Ok(())
        }
        MotionCommand::Convert {
            input,
            output,
            fps,
            trim_non_finite,
            force,
        } => {
            let target = OutFile::check(&output, &[&input], force)?;
            let m = load(&input, &LoadOptions { trim_non_finite })
                .with_context(|| format!("reading {}", input.display()))?;
            let fps = Fps::new(fps)?;
            let mut out = to_fps(&m, fps);
            out.meta.generator.get_or_insert_with(|| {
                format!("pamd {} motion convert", env!("CARGO_PKG_VERSION"))
            });
            save(target.partial(), &out)
                .with_context(|| format!("writing {}", output.display()))?;
            target.commit()?;
            println!(
                "{}: {} frames at {} -> {}: {} frames at {}",
                input.display(),
                m.len(),
                m.fps,
                output.display(),
                out.len(),
                out.fps
            );
            Ok(())
        }
    }
}

/// The `info` report.
fn describe(m: &Motion) -> String {
    let (floor, total) = m.root_travel();
    let non_finite = match &m.meta.trimmed {
        Some(t) => format!(
            "{} (trimmed: kept source frames {}..{} of {})",
            t.non_finite_frames, t.kept_start, t.kept_end, t.source_frames
        ),
        None => "0".into(),
    };
    format!(
        "format:      {}\nframes:      {}\nfps:         {:.4}\nduration:    {:.3} s\nroot travel: {:.2} m over the floor, {:.2} m in 3D\nnon-finite:  {}\n",
        m.meta.source_format.as_deref().unwrap_or("unknown"),
        m.len(),
        m.fps.get(),
        m.duration().as_secs_f64(),
        floor,
        total,
        non_finite
    )
}
