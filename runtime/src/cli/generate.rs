//! `pamd generate`: a dance for a whole song, offline, written as the project's `.npz`
//! (so `pamd play` and `pamd render` take it).

use super::out_file::OutFile;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use crate::audio::load_mono;
use crate::features;
use crate::model::{Manifest, default_dir};
use crate::motion::Metadata;
use crate::retime::{BeatSync, WHOLE_DANCE_SKATE_WEIGHT};
use crate::sampler::{
    OfflineJob, OfflineOptions, Sampling, Solver, WholeSync, ddim_eta, guidance_weight,
};

/// `pamd generate` arguments.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// The song (wav, flac, mp3, ogg/vorbis).
    song: PathBuf,
    /// Where to write the dance (`.npz`, or `.bvh`).
    #[arg(short, long)]
    output: PathBuf,
    /// Replace the output if it exists.
    #[arg(long)]
    force: bool,
    /// DDIM steps (default: the manifest's).
    #[arg(long)]
    steps: Option<usize>,
    /// Classifier-free guidance weight (default: the manifest's).
    #[arg(long)]
    guidance: Option<f32>,
    /// DDIM eta, 0 for deterministic sampling (default: the manifest's).
    #[arg(long)]
    eta: Option<f32>,
    /// The update between denoising steps (default: the manifest's `sampler`, else ddim).
    #[arg(long, value_enum)]
    solver: Option<Solver>,
    /// Noise seed: the same seed, song and model give the same dance.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Dance only the first SECONDS of the song.
    #[arg(long, value_name = "SECONDS")]
    length: Option<f64>,
    /// The model folder holding manifest.toml (default: the repository's models/small).
    #[arg(long, env = "PAMD_MODEL")]
    model: Option<PathBuf>,
    /// Threads for inference.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Skip the foot-contact refiner.
    #[arg(long)]
    no_refine: bool,
    /// Keep the model's timing: do not move the dance's speed minima onto the beats.
    #[arg(long)]
    no_beat_sync: bool,
    /// Beat sync: the fastest local playback rate, its inverse the slowest (default: 1.5,
    /// or 2.25 with --beat-sync-robot).
    #[arg(long, value_name = "RATE")]
    beat_sync_rate: Option<f64>,
    /// Beat sync: the farthest a speed minimum moves to meet a beat, frames (default: 6, or
    /// 12 with --beat-sync-robot).
    #[arg(long, value_name = "FRAMES")]
    beat_sync_shift: Option<usize>,
    /// Beat sync: how much slower the dance plays at a beat it met than around it, 0 to 0.5.
    #[arg(long, value_name = "SHARE", default_value_t = BeatSync::default().accent)]
    beat_sync_accent: f64,
    /// Beat sync: match beats once, without measuring where the retimed speed minima land
    /// and nudging the knots that missed.
    #[arg(long)]
    beat_sync_open_loop: bool,
    /// Beat sync: the matched beats given up for each frame of foot skating a retiming adds,
    /// in frames of the dance's own mean skating (0: match the most beats).
    #[arg(long, value_name = "BEATS", default_value_t = WHOLE_DANCE_SKATE_WEIGHT)]
    beat_sync_skate: f64,
    /// Beat sync: time the dance by what this robot (a shipped name or a robot file) shows
    /// of it, retargeted, so its beats land on the music when it is played there; the
    /// dance's own joints otherwise.
    #[arg(long, value_name = "ROBOT")]
    beat_sync_robot: Option<String>,
}

/// Runs `pamd generate`.
pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    let target = OutFile::check(&args.output, &[&args.song], args.force)?;
    let dir = args.model.clone().unwrap_or_else(default_dir);
    if let Some(l) = args.length
        && !(l.is_finite() && l > 0.0)
    {
        bail!("--length {l}: expected a positive number of seconds");
    }
    if let Some(w) = args.guidance {
        guidance_weight(w).with_context(|| format!("--guidance {w}"))?;
    }
    if let Some(e) = args.eta {
        ddim_eta(e).with_context(|| format!("--eta {e}"))?;
    }
    if !(0.0..=0.5).contains(&args.beat_sync_accent) {
        bail!(
            "--beat-sync-accent {}: expected a share from 0 to 0.5",
            args.beat_sync_accent
        );
    }
    if !(args.beat_sync_skate.is_finite() && args.beat_sync_skate >= 0.0) {
        bail!(
            "--beat-sync-skate {}: expected a weight of 0 or more",
            args.beat_sync_skate
        );
    }
    let robot = match &args.beat_sync_robot {
        Some(name) => Some(
            crate::robot::load(name)
                .with_context(|| format!("--beat-sync-robot: loading robot '{name}'"))?,
        ),
        None => None,
    };
    let bounds = if robot.is_some() {
        BeatSync::robot()
    } else {
        BeatSync::default()
    };
    let bounds = super::sync_bounds(bounds, args.beat_sync_rate, args.beat_sync_shift)?;
    let threads = super::model_threads(args.threads)?;
    let samples = load_mono(&args.song, features::SAMPLE_RATE)
        .with_context(|| format!("reading {}", args.song.display()))?;
    let options = OfflineOptions {
        max_frames: None,
        seed: args.seed,
        threads,
        sampling: Sampling {
            steps: args.steps,
            guidance: args.guidance,
            eta: args.eta,
            solver: args.solver,
            refine: !args.no_refine,
        },
        beat_sync: (!args.no_beat_sync).then_some(WholeSync {
            sync: BeatSync {
                accent: args.beat_sync_accent,
                closed_loop: !args.beat_sync_open_loop,
                skate_weight: args.beat_sync_skate,
                ..bounds
            },
            robot,
        }),
    };
    let fps = Manifest::load(&dir)
        .with_context(|| {
            format!(
                "loading the model in {} (set --model or PAMD_MODEL to another folder)",
                dir.display()
            )
        })?
        .fps;
    let options = OfflineOptions {
        max_frames: args.length.map(|s| (s * fps).round() as usize),
        ..options
    };
    let job = OfflineJob::new(&dir, samples, options)
        .with_context(|| format!("planning a dance of {}", args.song.display()))?;
    eprintln!(
        "{}: {:.1} s of dance in {} window(s) of {} frames",
        args.song.display(),
        job.frames() as f64 / fps,
        job.windows(),
        job.manifest().window
    );
    let bar = ProgressBar::new(job.sampling().ddim.steps as u64);
    bar.set_style(
        ProgressStyle::with_template("denoising {bar:30} {pos}/{len} steps [{elapsed}<{eta}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let meta = Metadata {
        source_file: Some(args.song.display().to_string()),
        generator: Some(format!("pamd generate {}", env!("CARGO_PKG_VERSION"))),
        model: Some(model_label(&dir)),
        seed: Some(args.seed),
        ..Metadata::default()
    };
    let dance = job
        .run(meta, |done, _| bar.set_position(done as u64))
        .context("generating the dance")?;
    bar.finish_and_clear();
    if let Some(s) = &dance.synced {
        eprintln!(
            "beat sync: {} of {} beats met by a speed minimum ({:.3} s)",
            s.matched,
            s.beats,
            dance.times.beat_sync.as_secs_f64()
        );
    }
    let motion = &dance.motion;
    crate::motion::io::save(target.partial(), motion)
        .with_context(|| format!("writing {}", args.output.display()))?;
    target.commit()?;
    let t = dance.times;
    let seconds = motion.len() as f64 / motion.fps.get();
    eprintln!(
        "wrote {} ({} frames, {seconds:.1} s): features {:.2} s, model load {:.2} s, encoder {:.2} s, {} steps {:.2} s, refiner {:.2} s; {:.1}x real time",
        args.output.display(),
        motion.len(),
        t.features.as_secs_f64(),
        t.load.as_secs_f64(),
        t.stages.encoder.as_secs_f64(),
        dance.options.ddim.steps,
        t.stages.steps.as_secs_f64(),
        t.stages.refiner.as_secs_f64(),
        seconds / (t.compute() - t.beat_sync).as_secs_f64().max(1e-9)
    );
    Ok(())
}

fn model_label(dir: &Path) -> String {
    dir.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string())
}
