//! `pamd live`: hear music, dance to it, now.

use super::out_file::{OutFile, save_recording, stream_recording};
use super::output::{Output, run_player};
use crate::audio::capture::CaptureSource;
use crate::audio::file_source::{FileSource, PlaybackOptions};
use crate::audio::live::LiveAudio;
use crate::audio::source::AudioSource;
use crate::clock::{Clock, MusicClock, SystemClock};
use crate::eval::plausibility::{PoseScorer, threshold_of};
use crate::live::{
    LiveConfig, LiveMode, PlausibilityMode, PlausibilityMonitor, SyncOn, WindowGenerator,
};
use crate::playback::{EndReason, Hooks, PlayConfig, PlayReport, Player, Recording};
use crate::retarget::LegMode;
use crate::sampler::Solver;
use crate::units::Radians;
use anyhow::{Context, bail};
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Options of `pamd live`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
    pamd live --robot op3 --sim --input song.flac          # a file played as if live\n  \
    pamd live --robot op3 --port /dev/ttyUSB0 --device USB  # a microphone whose name contains USB\n  \
    pamd live --robot op3 --sim --input song.mp3 --mode delay --record live.npz")]
pub struct LiveArgs {
    /// Robot: a shipped name (see `pamd robots`) or a robot TOML file.
    #[arg(long)]
    robot: String,
    /// Serial port of the servo bus.
    #[arg(long, conflicts_with = "sim", required_unless_present = "sim")]
    port: Option<String>,
    /// Dance on simulated servos in this process.
    #[arg(long)]
    sim: bool,
    /// Play this file as if it were live input (at real-time pace, through the same path).
    #[arg(long, conflicts_with = "device")]
    input: Option<PathBuf>,
    /// Capture device (exact name or a unique part of it; see `pamd audio devices`).
    #[arg(long)]
    device: Option<String>,
    /// lookahead: in time with the music, coming features predicted from the beat grid;
    /// delay: on real features, a fixed delay behind the music.
    #[arg(long, value_enum, default_value_t = LiveMode::Lookahead)]
    mode: LiveMode,
    /// Delay mode: seconds behind the music (4.4 to 60; at least a window's 2.5 s of music
    /// beyond its new frames plus the features' 1.87 s latency; the rest is generation time).
    #[arg(long, default_value_t = 5.0)]
    delay: f64,
    /// How late the robot moves after its goals, ms, as `pamd calibrate-latency` measured
    /// it: every frame is sent this much earlier, so the robot moves on the beat.
    #[arg(long, value_name = "MS", default_value_t = 0.0)]
    latency_ms: f64,
    /// Leg mode of the retargeting (see `pamd play --help`).
    #[arg(long, value_enum, default_value_t = LegMode::Stance)]
    legs: LegMode,
    /// Keep the model's timing: do not move each hop's speed minima onto the beats.
    #[arg(long)]
    no_beat_sync: bool,
    /// Beat sync: the fastest local playback rate, its inverse the slowest (default: 2.25
    /// synced on the robot, 1.5 on the dance).
    #[arg(long, value_name = "RATE")]
    beat_sync_rate: Option<f64>,
    /// Beat sync: the farthest a speed minimum moves to meet a beat, frames (default: 12
    /// synced on the robot, 6 on the dance).
    #[arg(long, value_name = "FRAMES")]
    beat_sync_shift: Option<usize>,
    /// Whose speed minima beat sync moves onto the beats: the robot's body as retargeted,
    /// or the generated dance's own joints.
    #[arg(long, value_enum, value_name = "WHOSE", default_value_t = SyncOn::Robot)]
    beat_sync_on: SyncOn,
    /// Use the heard beats as the streaming tracker announced them, without re-tracking
    /// them with hindsight before each window.
    #[arg(long)]
    no_retrack: bool,
    /// Model directory (its manifest.toml); default: the shipped model.
    #[arg(long, env = "PAMD_MODEL")]
    model: Option<PathBuf>,
    /// Write what the servos were sent and where they were to this .npz.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Replace the --record file if it exists.
    #[arg(long)]
    force: bool,
    /// Output loop rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    rate: f64,
    /// Run the output loop under real-time scheduling (SCHED_FIFO; needs root,
    /// CAP_SYS_NICE or an rtprio limit). It does not help on a shared VM, where the host's
    /// CPU throttling dominates the jitter.
    #[arg(long)]
    realtime: bool,
    /// Seed of the sampler's noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// DDIM steps a window (default: the model's, 8 for the shipped one). More steps cost
    /// headroom in proportion and score no better on the shipped model.
    #[arg(long)]
    steps: Option<usize>,
    /// The update between denoising steps (default: the model's `sampler`, else ddim).
    #[arg(long, value_enum)]
    solver: Option<Solver>,
    /// Classifier-free guidance weight (default: the model's). Weight 1 runs one pass a
    /// step; 2 costs twice that but leaves fewer implausible frames in live mode's inpainted
    /// windows.
    #[arg(long)]
    guidance: Option<f32>,
    /// Score generated frames with the pose prior: count those past the threshold, or also
    /// pull them toward the last plausible pose before they reach the robot.
    #[arg(long, value_enum, default_value_t = PlausibilityMode::Count)]
    plausibility: PlausibilityMode,
    /// Pose-prior distance past which a frame is implausible, radians (default: the
    /// manifest's [pose_prior] threshold_rad, else the 99th percentile of real held-out
    /// dance-with-melody poses; see `pamd::eval::plausibility`).
    #[arg(long, value_name = "RAD")]
    plausibility_threshold: Option<f32>,
    /// Threads for the model's matrix products. One window's products are small: on a
    /// two-core machine a second thread costs headroom, as the other core runs the features
    /// and the output loop.
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

/// The monitor the options ask for, with the pose prior of the model in `dir`.
pub(super) fn monitor(
    dir: &std::path::Path,
    mode: PlausibilityMode,
    threshold: Option<f32>,
    threads: crate::model::Threads,
) -> anyhow::Result<Option<PlausibilityMonitor>> {
    if let Some(t) = threshold
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--plausibility-threshold {t}: expected a positive number of radians");
    }
    if mode == PlausibilityMode::Off {
        return Ok(None);
    }
    let manifest = crate::model::Manifest::load(dir)
        .with_context(|| format!("loading the pose prior's manifest in {}", dir.display()))?;
    let threshold = threshold.map_or_else(|| threshold_of(&manifest), Radians);
    let scorer = PoseScorer::load(&manifest, threads)
        .with_context(|| format!("loading the pose prior in {}", dir.display()))?;
    Ok(Some(PlausibilityMonitor::new(
        scorer,
        threshold,
        mode == PlausibilityMode::Pull,
    )))
}

/// The audio source `--input` or `--device` names: a file played as if live on `clock`, or
/// a capture device (the default one without either).
pub(super) fn audio_source(
    input: Option<&std::path::Path>,
    device: Option<&str>,
    clock: Arc<dyn Clock>,
) -> anyhow::Result<Box<dyn AudioSource>> {
    Ok(match input {
        Some(path) => {
            let decoded = crate::audio::decode::decode_mono(path)
                .with_context(|| format!("reading {}", path.display()))?;
            Box::new(FileSource::spawn(
                path.display().to_string(),
                decoded.samples,
                decoded.info.sample_rate_hz,
                clock,
                PlaybackOptions::default(),
            ))
        }
        None => Box::new(CaptureSource::open(device).context("opening the capture device")?),
    })
}

/// Run `pamd live` with the model (`--model`, or the shipped one) making the dance.
pub fn run(args: LiveArgs) -> anyhow::Result<()> {
    // Checked before the model loads.
    let record_to = record_target(&args)?;
    let dir = args.model.clone().unwrap_or_else(crate::model::default_dir);
    let threads = super::model_threads(args.threads)?;
    let mut windows = crate::live::model_windows::ModelWindows::load(&dir, threads, args.seed)
        .with_context(|| {
            format!(
                "loading the model in {} (set --model or PAMD_MODEL)",
                dir.display()
            )
        })?;
    if let Some(w) = args.guidance {
        windows
            .set_guidance(w)
            .with_context(|| format!("--guidance {w}"))?;
    }
    if let Some(steps) = args.steps {
        windows
            .set_steps(steps)
            .with_context(|| format!("--steps {steps}"))?;
    }
    if let Some(solver) = args.solver {
        windows
            .set_solver(solver)
            .with_context(|| format!("--solver {}", solver.name()))?;
    }
    let monitor = monitor(
        &dir,
        args.plausibility,
        args.plausibility_threshold,
        threads,
    )?;
    run_with(args, record_to, Box::new(windows), monitor)
}

/// Run `pamd live` with `generator` making the dance and `monitor`, if any, judging it,
/// recording to `record_to` (the checked `--record`).
pub fn run_with(
    args: LiveArgs,
    record_to: Option<OutFile>,
    generator: Box<dyn WindowGenerator>,
    monitor: Option<PlausibilityMonitor>,
) -> anyhow::Result<()> {
    let threshold = monitor.as_ref().map(|m| m.threshold());
    if !(crate::live::MIN_DELAY_S..=crate::live::MAX_DELAY_S).contains(&args.delay) {
        bail!(
            "--delay must be {:.2} to {} s (a window needs 2.5 s of music beyond the frames it adds, and the features come 1.87 s behind the audio), got {}",
            crate::live::MIN_DELAY_S,
            crate::live::MAX_DELAY_S,
            args.delay
        );
    }
    let latency_s = args.latency_ms / 1000.0;
    if !(0.0..=crate::live::MAX_LATENCY_S).contains(&latency_s) {
        bail!(
            "--latency-ms must be 0 to {:.0} ms, got {}",
            crate::live::MAX_LATENCY_S * 1000.0,
            args.latency_ms
        );
    }
    if args.mode == LiveMode::Delay && args.delay - latency_s < crate::live::MIN_DELAY_S {
        bail!(
            "--delay {} with --latency-ms {}: the frames would be sent {:.2} s behind the music, under the {:.2} s a window needs; raise --delay",
            args.delay,
            args.latency_ms,
            args.delay - latency_s,
            crate::live::MIN_DELAY_S
        );
    }
    let sync = super::sync_bounds(
        args.beat_sync_on.bounds(),
        args.beat_sync_rate,
        args.beat_sync_shift,
    )?;
    let robot = crate::robot::load(&args.robot)
        .with_context(|| format!("loading robot '{}'", args.robot))?;
    args.legs.check(&robot)?;
    let clock: Arc<dyn Clock> = Arc::new(SystemClock::new());
    let source = audio_source(
        args.input.as_deref(),
        args.device.as_deref(),
        Arc::clone(&clock),
    )?;
    let audio = LiveAudio::new(source).context("bringing the input to the feature rate")?;
    let config = LiveConfig {
        mode: args.mode,
        delay_s: args.delay,
        legs: args.legs,
        beat_sync: (!args.no_beat_sync).then_some(sync),
        sync_on: args.beat_sync_on,
        retrack_beats: !args.no_retrack,
        loop_rate_hz: args.rate,
        latency_s,
        ..LiveConfig::default()
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("installing the signal handler")?;
    }
    let play = PlayConfig {
        rate_hz: args.rate,
        realtime: args.realtime,
        ..PlayConfig::default()
    };
    let source = args
        .input
        .as_ref()
        .map_or_else(|| "live input".to_string(), |p| p.display().to_string());
    let mut recording = None;
    let record_to = match record_to {
        Some(target) => {
            let rec = recording.insert(Recording::with_capacity(
                robot.joints.len(),
                1800 * args.rate as usize,
            ));
            Some(stream_recording(rec, target, &robot, args.rate, &source)?)
        }
        None => None,
    };
    let player = Player::new(&robot, 600 * args.rate as usize);
    let status_stop = Arc::new(AtomicBool::new(false));
    let mut pipeline = crate::live::start_monitored(
        audio,
        generator,
        monitor,
        robot.clone(),
        config,
        MusicClock::start(clock),
    )
    .context("starting the live threads")?;
    let status = crate::live::status::spawn(
        Arc::clone(&pipeline.stats),
        player.progress(),
        args.mode,
        args.delay,
        Arc::clone(&status_stop),
    )?;
    let hooks = Hooks {
        stop: &stop,
        record: recording.as_mut(),
        on_dance_start: None,
    };
    let output = Output::from_args(args.sim, false, args.port.as_deref());
    let report: PlayReport =
        run_player(&robot, &output, player, &mut pipeline.targets, &play, hooks)?;
    status_stop.store(true, Ordering::Relaxed);
    let _ = status.join();
    let failure = pipeline.targets.failure().map(ToString::to_string);
    let held_after_first = pipeline.targets.held_after_first();
    let music_at_start = pipeline.targets.music_at_dance_start_s().unwrap_or(0.0);
    let frame_at_start = pipeline.targets.frame_time_at_dance_start_s();
    let stats = Arc::clone(&pipeline.stats);
    pipeline.join();
    eprintln!(
        "danced {:.1} s from {music_at_start:.1} s into the music; held {} ticks for the first window and {held_after_first} after it; loop jitter p50 {:.0} µs p99 {:.0} µs max {:.0} µs",
        report.ticks as f64 / args.rate,
        report.late_ticks - held_after_first,
        report.wake_late_us.p50,
        report.wake_late_us.p99,
        report.wake_late_us.max
    );
    if let Some(line) = crate::live::status::music_summary(&stats) {
        eprintln!("music: {line}");
    }
    if let Some(line) = crate::live::status::sync_summary(&stats) {
        eprintln!("beat sync: {line}");
    }
    if let Some(t) = threshold
        && let Some(line) = crate::live::status::plausibility_summary(&stats, t.0)
    {
        eprintln!("{line}");
    }
    if let (Some(rec), Some(s)) = (&mut recording, frame_at_start) {
        rec.set_music_at_dance_start(s);
    }
    if let (Some(target), Some(rec)) = (record_to, &mut recording) {
        save_recording(rec, target, &robot, args.rate, &source)?;
    }
    if let Some(line) = super::output::bus_summary(&report) {
        eprintln!("bus: {line}");
    }
    match (&report.ended, failure) {
        (EndReason::Finished, Some(why)) => {
            bail!("live input or generation stopped: {why}; eased to rest and turned torque off")
        }
        (ended, _) => super::output::ending(ended),
    }
}

/// The `--record` file, checked against the command's inputs.
fn record_target(args: &LiveArgs) -> anyhow::Result<Option<OutFile>> {
    let mut inputs = vec![std::path::Path::new(&args.robot)];
    inputs.extend(args.input.as_deref());
    args.record
        .as_deref()
        .map(|p| OutFile::check(p, &inputs, args.force))
        .transpose()
}
