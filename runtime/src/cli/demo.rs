//! `pamd demo`: the whole chain on built-in defaults, with no files and no hardware.
//!
//! A drum-and-bass groove synthesised in code (its beats known exactly) is played as if
//! live into live mode: streaming features and beats, the shipped model generating a window
//! a hop, retargeting onto a simulated ROBOTIS OP3, the 100 Hz output loop. Then a picture of
//! the dance and a score: tempo found against the true tempo, beat alignment against the
//! true beats of what the robot did (its servos' read-back) and of the generated dance, and
//! goals outside the joint limits.

use super::out_file::OutFile;
use super::output::{Output, run_player};
use crate::audio::groove::Groove;
use crate::audio::live::LiveAudio;
use crate::clock::{Clock, MusicClock, SystemClock};
use crate::eval::bas::{beat_alignment, seconds_to_frames};
use crate::live::{LiveConfig, LiveMode};
use crate::motion::{Fps, Metadata, Motion, fk};
use crate::playback::{EndReason, Hooks, PlayConfig, Player, Recording};
use crate::retarget::{Options, Retargeter};
use anyhow::{Context, bail};
use clap::Args;
use glam::Vec3;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Options of `pamd demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Tempo of the synthesised groove, BPM.
    #[arg(long, default_value_t = 120.0)]
    bpm: f32,
    /// Length of the groove, 4/4 bars.
    #[arg(long, default_value_t = 8)]
    bars: u32,
    /// Robot to dance (a shipped name or a robot file).
    #[arg(long, default_value = "op3")]
    robot: String,
    /// Where to write the picture of the dance (replaced on every run).
    #[arg(short, long, default_value = "pamd-demo.png")]
    output: PathBuf,
}

/// Run the demo.
pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    if !(40.0..=240.0).contains(&args.bpm) || !(2..=64).contains(&args.bars) {
        bail!(
            "--bpm must be in 40..=240 and --bars in 2..=64, got {} and {}",
            args.bpm,
            args.bars
        );
    }
    let picture = OutFile::check(&args.output, &[], true)?;
    let robot = crate::robot::load(&args.robot)
        .with_context(|| format!("loading robot '{}'", args.robot))?;
    let groove = Groove {
        bpm: args.bpm,
        bars: args.bars,
        rate_hz: 22_050,
    };
    println!(
        "groove: {} bars of drums and bass at {} BPM ({:.1} s), played as if live into live mode;",
        args.bars,
        args.bpm,
        groove.duration_s()
    );
    println!(
        "model: models/small on one thread; robot: simulated {} ({} servos)",
        robot.name,
        robot.joints.len()
    );
    let dir = crate::model::default_dir();
    let windows = crate::live::model_windows::ModelWindows::load(&dir, crate::model::Threads(1), 0)
        .with_context(|| format!("loading the shipped model in {}", dir.display()))?;
    let clock: Arc<dyn Clock> = Arc::new(SystemClock::new());
    let source = groove.play_as_live(Arc::clone(&clock));
    let audio = LiveAudio::new(Box::new(source))?;
    let config = LiveConfig {
        mode: LiveMode::Lookahead,
        ..LiveConfig::default()
    };
    let play = PlayConfig::default();
    let ticks = ((groove.duration_s() + 30.0) * play.rate_hz) as usize;
    let mut recording = Recording::with_capacity(robot.joints.len(), ticks);
    let player = Player::new(&robot, ticks);
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&stop))
        .context("installing the Ctrl-C handler")?;
    let status_stop = Arc::new(AtomicBool::new(false));
    let monitor = super::live::monitor(
        &dir,
        crate::live::PlausibilityMode::Count,
        None,
        crate::model::Threads::ONE,
    )?;
    let threshold = monitor.as_ref().map(|m| m.threshold());
    let mut pipeline = crate::live::start_monitored(
        audio,
        Box::new(windows),
        monitor,
        robot.clone(),
        config,
        MusicClock::start(clock),
    )?;
    let status = crate::live::status::spawn(
        Arc::clone(&pipeline.stats),
        player.progress(),
        config.mode,
        0.0,
        Arc::clone(&status_stop),
    )?;
    let hooks = Hooks {
        stop: &stop,
        record: Some(&mut recording),
        on_dance_start: None,
    };
    let report = run_player(
        &robot,
        &Output::Sim {
            fast: false,
            lag: std::time::Duration::ZERO,
        },
        player,
        &mut pipeline.targets,
        &play,
        hooks,
    )?;
    status_stop.store(true, Ordering::Relaxed);
    let _ = status.join();
    let tempo = pipeline.stats.tempo();
    let stats = Arc::clone(&pipeline.stats);
    let failure = pipeline.targets.failure().map(ToString::to_string);
    let held_after_first = pipeline.targets.held_after_first();
    let music_at_start = pipeline.targets.music_at_dance_start_s().unwrap_or(0.0);
    let dance = pipeline.join();
    if let Some(why) = failure {
        bail!("live mode stopped: {why}");
    }
    if report.ended != EndReason::Finished {
        bail!("the demo ended early: {}", report.ended);
    }

    // Score: tempo, beat alignment of what the robot did and of the generated dance, limits.
    let beats = groove.beat_times_s();
    let beat_frames = seconds_to_frames(&beats, crate::features::FRAME_RATE);
    let points: Vec<[Vec3; crate::motion::skeleton::JOINTS]> =
        dance.iter().map(fk::joint_positions).collect();
    let bas = beat_alignment(&points, &beat_frames, crate::eval::dance::CHANCE_SEED);
    recording.set_music_at_dance_start(music_at_start);
    let robot_bas = crate::eval::robot_beats::robot_alignment(
        &recording.read_back(&robot, play.rate_hz, "pamd demo"),
        &robot,
        &beat_frames,
        crate::eval::dance::CHANCE_SEED,
    )?;
    let mut outside = 0usize;
    for i in 0..recording.len() {
        for (g, joint) in recording.goal_row(i).iter().zip(&robot.joints) {
            let (lo, hi) = joint.tick_limits();
            if (*g as i32) < lo.0 || (*g as i32) > hi.0 {
                outside += 1;
            }
        }
    }
    let motion = Motion {
        fps: Fps::CONTRACT,
        poses: dance,
        contacts: None,
        meta: Metadata::default(),
    };
    let trajectory = Retargeter::new(&robot, Options::default()).motion(&motion);
    let scene = super::render::scene(
        "pamd demo: groove at the stated tempo".into(),
        &motion,
        &robot,
        &trajectory,
        beats.clone(),
    );
    crate::render::png(&scene, picture.partial())
        .with_context(|| format!("writing {}", args.output.display()))?;
    picture.commit()?;

    println!(
        "tempo found     {} (true {} BPM)",
        tempo.map_or("none".into(), |t| format!("{t:.1} BPM")),
        args.bpm
    );
    println!(
        "dance           {:.1} s generated in {} windows",
        motion.poses.len() as f64 / 30.0,
        pipeline_windows(&motion)
    );
    println!(
        "beat alignment  robot BAS {:.3} against the groove's {} exact beats (chance {:.3}: the same beats at random offsets), from the servos' read-back; the generated dance's {:.3} (chance {:.3})",
        robot_bas.score,
        beats.len(),
        robot_bas.chance,
        bas.score,
        bas.chance
    );
    println!(
        "limits          {outside} goals outside the joint limits, {} ticks",
        recording.len()
    );
    println!(
        "output loop     jitter p50 {:.0} µs  p99 {:.0} µs  max {:.0} µs; danced from {music_at_start:.1} s into the music, {} ticks held for the first window, {held_after_first} after it",
        report.wake_late_us.p50,
        report.wake_late_us.p99,
        report.wake_late_us.max,
        report.late_ticks - held_after_first
    );
    if let Some(line) = crate::live::status::sync_summary(&stats) {
        println!("beat sync       {line}");
    }
    if let Some(t) = threshold {
        println!(
            "plausibility    {} of {} generated frames past the pose prior's {:.3} rad",
            stats.implausible_frames.load(Ordering::Relaxed),
            stats.scored_frames.load(Ordering::Relaxed),
            t.0
        );
    }
    println!("picture         {}", args.output.display());
    if outside > 0 {
        bail!("{outside} goals left the joint limits");
    }
    Ok(())
}

/// Windows a dance of this length took (150 frames, then 75 a window).
fn pipeline_windows(motion: &Motion) -> usize {
    1 + motion.poses.len().saturating_sub(150).div_ceil(75)
}
