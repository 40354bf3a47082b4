//! `pamd calibrate-latency`: how late the robot moves after the music it hears, for
//! `pamd live --latency-ms`.

use super::out_file::OutFile;
use super::output::{Output, run_player};
use crate::audio::file_source::{FileSource, PlaybackOptions};
use crate::audio::live::{LiveAudio, LiveEvent};
use crate::audio::source::AudioSource;
use crate::audio::wav::{WavFormat, write_wav};
use crate::clock::{Clock, MusicClock, SystemClock};
use crate::latency::{ClickDetector, ClickProbe, ClickTrack, measure};
use crate::playback::{Hooks, PlayConfig, Player, Recording};
use crate::robot::Robot;
use anyhow::{Context, bail};
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Options of `pamd calibrate-latency`.
#[derive(Debug, Args)]
#[command(
    after_help = "How it works: one joint swings with a turning point on every click it hears; the \
servos' read-back says how long after each click the joint really turned. The median is the \
robot's latency behind the music it hears (output loop, bus, servos); give it to `pamd live \
--latency-ms`. The microphone's own delay is not in it: the clicks are timed as heard.\n\n\
Examples:\n  \
    pamd calibrate-latency --robot op3 --sim                           # the built-in click track, simulated servos\n  \
    pamd calibrate-latency --robot op3 --write-clicks clicks.wav       # write the track to play on a speaker\n  \
    pamd calibrate-latency --robot op3 --port /dev/ttyUSB0 --device USB  # while a speaker plays clicks.wav"
)]
pub struct LatencyArgs {
    /// Robot: a shipped name (see `pamd robots`) or a robot TOML file.
    #[arg(long)]
    robot: String,
    /// Serial port of the servo bus.
    #[arg(long, conflicts_with = "sim")]
    port: Option<String>,
    /// Simulated servos in this process.
    #[arg(long)]
    sim: bool,
    /// Hear this click track file as if it were live (default with --sim: the built-in one).
    #[arg(long, conflicts_with = "device")]
    input: Option<PathBuf>,
    /// Capture device to hear the clicks on (exact name or a unique part of it).
    #[arg(long)]
    device: Option<String>,
    /// Write the built-in click track to this WAV file and stop.
    #[arg(long, value_name = "FILE")]
    write_clicks: Option<PathBuf>,
    /// Replace the --write-clicks file if it exists.
    #[arg(long)]
    force: bool,
    /// The joint that swings (default: the head's pan or tilt, else the first joint).
    #[arg(long)]
    joint: Option<String>,
    /// How far the joint swings each way, degrees.
    #[arg(long, default_value_t = 8.0)]
    amplitude_deg: f32,
    /// Simulator only: every servo follows its goals this many ms late, to check the
    /// procedure finds an output delay it was given.
    #[arg(long, value_name = "MS", requires = "sim", default_value_t = 0)]
    sim_lag_ms: u64,
    /// Output loop rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    rate: f64,
}

/// The joint `--joint` names, or the head's, or the first.
fn probe_joint(robot: &Robot, name: Option<&str>) -> anyhow::Result<usize> {
    let names = || robot.joints.iter().map(|j| j.name.as_str());
    match name {
        Some(n) => names().position(|j| j == n).with_context(|| {
            format!(
                "--joint {n}: robot '{}' has no such joint (it has {})",
                robot.name,
                names().collect::<Vec<_>>().join(", ")
            )
        }),
        None => Ok(names()
            .position(|j| j.contains("head") || j.contains("neck"))
            .unwrap_or(0)),
    }
}

/// Run `pamd calibrate-latency`.
pub fn run(args: LatencyArgs) -> anyhow::Result<()> {
    let track = ClickTrack::default();
    if let Some(path) = &args.write_clicks {
        let target = OutFile::check(path, &[], args.force)?;
        write_wav(
            target.partial(),
            track.rate_hz,
            1,
            WavFormat::Pcm16,
            &track.render(),
        )
        .with_context(|| format!("writing {}", path.display()))?;
        let path = target.commit()?;
        println!(
            "wrote {} ({} clicks at {} a minute); play it near the robot's microphone while `pamd calibrate-latency` listens",
            path.display(),
            track.clicks,
            track.bpm
        );
        return Ok(());
    }
    if !args.sim && args.port.is_none() {
        bail!("give --port DEVICE for the servo bus, or --sim");
    }
    if !(args.amplitude_deg.is_finite() && (1.0..=30.0).contains(&args.amplitude_deg)) {
        bail!(
            "--amplitude-deg {}: expected 1 to 30 degrees",
            args.amplitude_deg
        );
    }
    let robot = crate::robot::load(&args.robot)
        .with_context(|| format!("loading robot '{}'", args.robot))?;
    let joint = probe_joint(&robot, args.joint.as_deref())?;
    let clock: Arc<dyn Clock> = Arc::new(SystemClock::new());
    let source: Box<dyn AudioSource> = if args.input.is_none() && args.sim && args.device.is_none()
    {
        Box::new(FileSource::spawn(
            "the built-in click track".into(),
            track.render(),
            track.rate_hz,
            Arc::clone(&clock),
            PlaybackOptions::default(),
        ))
    } else {
        super::live::audio_source(
            args.input.as_deref(),
            args.device.as_deref(),
            Arc::clone(&clock),
        )?
    };
    let audio = LiveAudio::new(source).context("bringing the input to the feature rate")?;
    let rate = audio.rate_hz();
    let music = MusicClock::start(Arc::clone(&clock));
    let (events, audio_thread) = audio.spawn(512, 256, Duration::from_millis(5))?;
    let (clicks_tx, clicks_rx) = crossbeam_channel::bounded::<f64>(4096);
    let listener = std::thread::Builder::new()
        .name("pamd-clicks".into())
        .spawn(move || {
            let mut detector = ClickDetector::new(rate);
            let (mut heard, mut found) = (Vec::new(), Vec::new());
            while let Ok(LiveEvent::Chunk(chunk)) = events.recv() {
                detector.push(&chunk.samples, &mut found);
                for &t in &found {
                    let _ = clicks_tx.try_send(t);
                }
                heard.append(&mut found);
            }
            heard
        })?;
    let mut probe = ClickProbe::new(
        &robot,
        joint,
        args.amplitude_deg.to_radians(),
        music,
        clicks_rx,
    );
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("installing the signal handler")?;
    }
    let config = PlayConfig {
        rate_hz: args.rate,
        ..PlayConfig::default()
    };
    let ticks = (120.0 * args.rate) as usize;
    let mut recording = Recording::with_capacity(robot.joints.len(), ticks);
    let player = Player::new(&robot, ticks);
    let hooks = Hooks {
        stop: &stop,
        record: Some(&mut recording),
        on_dance_start: None,
    };
    eprintln!(
        "listening for clicks; {} swings {:.1}° each way on every one",
        robot.joints[joint].name,
        probe.amplitude().to_degrees()
    );
    let output = match Output::from_args(args.sim, false, args.port.as_deref()) {
        Output::Sim { fast, .. } => Output::Sim {
            fast,
            lag: Duration::from_millis(args.sim_lag_ms),
        },
        other => other,
    };
    let report = run_player(&robot, &output, player, &mut probe, &config, hooks)?;
    let _ = audio_thread.join();
    let clicks = listener.join().unwrap_or_default();
    super::output::ending(&report.ended)?;
    let start = probe
        .music_at_dance_start_s()
        .context("the output loop never started")?;
    let read = recording.read_back(&robot, args.rate, "calibrate-latency");
    let Some(latency) = measure(&read, joint, start, &clicks) else {
        bail!(
            "heard {} clicks but found too few turns of {} after them: is the click track playing near the microphone, and does the joint move?",
            clicks.len(),
            robot.joints[joint].name
        );
    };
    let ms = latency.median_s * 1000.0;
    println!(
        "{} turned a median {ms:.0} ms after each click (±{:.0} ms over {} turns, {} clicks heard)",
        robot.joints[joint].name,
        latency.spread_s * 1000.0,
        latency.delays_s.len(),
        clicks.len()
    );
    println!(
        "dance on the beat with: pamd live --robot {} ... --latency-ms {:.0}",
        args.robot,
        ms.max(0.0)
    );
    Ok(())
}
