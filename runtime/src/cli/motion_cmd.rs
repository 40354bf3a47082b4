//! `pamd motion`: look into dance files and convert them to the project's own file or BVH.

use super::out_file::OutFile;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use super::dance_file::DanceFileArgs;
use crate::motion::io::{SaveFormat, load, save_as};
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
    /// Format, frames, frame rate, duration, root travel and non-finite frames of a file;
    /// for a BVH, the skeleton family, units, up axis, rest pose and joint mapping.
    Info {
        /// A .pkl (AIST++, EDGE), .npz (pamd, AMASS, dance-with-melody), .bvh (any humanoid
        /// skeleton) or .gltf/.glb (a skinned animation) file.
        file: PathBuf,
        #[command(flatten)]
        read: DanceFileArgs,
    },
    /// Convert any readable motion (any BVH skeleton included) to a pamd .npz, an SMPL
    /// .npz or an SMPL-named .bvh, resampled.
    Convert {
        /// The motion to read.
        input: PathBuf,
        /// The file to write: .npz (pamd motion file, or SMPL with --format smpl) or .bvh.
        output: PathBuf,
        /// What to write (default: from the output's extension, .npz as pamd).
        #[arg(long, value_enum)]
        format: Option<OutFormat>,
        /// Output frame rate, frames per second.
        #[arg(long, default_value_t = 30.0, value_parser = parse_fps)]
        fps: f64,
        #[command(flatten)]
        read: DanceFileArgs,
        /// Replace the output if it exists.
        #[arg(long)]
        force: bool,
    },
}

/// What `motion convert` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum OutFormat {
    /// The project's own .npz: 151-float frames, contacts, provenance.
    Pamd,
    /// An AMASS-style SMPL .npz: axis-angle `poses`, `trans`, `mocap_framerate`, z-up.
    Smpl,
    /// BVH with the SMPL skeleton, y-up, centimetres.
    Bvh,
}

fn parse_fps(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    Fps::new(v).map(Fps::get).map_err(|e| e.to_string())
}

/// Run `pamd motion`.
pub fn run(args: MotionArgs) -> anyhow::Result<()> {
    match args.command {
        MotionCommand::Info { file, read } => {
            let m = load(&file, &read.options()?)
                .with_context(|| format!("reading {}", file.display()))?;
            print!("{}", describe(&m));
            Ok(())
        }
        MotionCommand::Convert {
            input,
            output,
            fps,
            format,
            read,
            force,
        } => {
            let format = match format {
                Some(OutFormat::Pamd) => SaveFormat::Pamd,
                Some(OutFormat::Smpl) => SaveFormat::SmplNpz,
                Some(OutFormat::Bvh) => SaveFormat::Bvh,
                None => SaveFormat::from_path(&output)?,
            };
            let target = OutFile::check(&output, &[&input], force)?;
            let m = load(&input, &read.options()?)
                .with_context(|| format!("reading {}", input.display()))?;
            let fps = Fps::new(fps)?;
            let mut out = to_fps(&m, fps);
            out.meta.generator.get_or_insert_with(|| {
                format!("pamd {} motion convert", env!("CARGO_PKG_VERSION"))
            });
            save_as(target.partial(), &out, format)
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
    let mut out = format!(
        "format:      {}\nframes:      {}\nfps:         {:.4}\nduration:    {:.3} s\nroot travel: {:.2} m over the floor, {:.2} m in 3D\nnon-finite:  {}\n",
        m.meta.source_format.as_deref().unwrap_or("unknown"),
        m.len(),
        m.fps.get(),
        m.duration().as_secs_f64(),
        floor,
        total,
        non_finite
    );
    if let Some(s) = &m.meta.source_skeleton {
        out += &format!(
            "skeleton:    {} names, {} joints\nunits:       {} (hip to ankle {:.2})\nup axis:     {}\nrest pose:   {}\n",
            s.family, s.joints, s.units, s.leg_length, s.up, s.rest
        );
        out += "mapping:     SMPL joint <- source joint\n";
        for (smpl, src) in &s.mapping {
            out += &format!("  {smpl:<11} <- {src}\n");
        }
        let missing: Vec<&str> = crate::motion::skeleton::NAMES
            .iter()
            .filter(|n| !s.mapping.iter().any(|(m, _)| m == *n))
            .copied()
            .collect();
        if !missing.is_empty() {
            out += &format!(
                "no source:   {} (they turn with their parents)\n",
                missing.join(", ")
            );
        }
        if !s.unmapped.is_empty() {
            out += &format!("ignored:     {}\n", s.unmapped.join(", "));
        }
    }
    out
}
