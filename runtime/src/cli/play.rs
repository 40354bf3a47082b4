//! `pamd play`: replay a dance file on a robot, real or simulated.

use super::out_file::{OutFile, save_recording, stream_recording};
use super::output::{Output, bus_summary, run_player};
use crate::motion::io::load;
use crate::motion::{Fps, resample};
use crate::playback::Hooks;
use crate::playback::music::{Music, MusicError};
use crate::playback::{PlayConfig, PlayReport, Player, Recording};
use crate::retarget::{LegMode, Options, Retargeter, RobotTrajectory};
use crate::robot::Robot;
use anyhow::{Context, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Options of `pamd play`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
    pamd play dance.npz --robot op3 --sim\n  \
    pamd play DANCE_C_1.npz --robot op3 --sim --music DANCE_C_1.flac --record run.npz\n  \
    pamd play dance.bvh --robot ./my_robot.toml --port /dev/ttyUSB0\n  \
    pamd play dance.npz --robot op3 --port link:/dev/ttyACM0")]
pub struct PlayArgs {
    /// Dance file: pamd .npz, SMPL/AMASS .npz, AIST++ or EDGE .pkl, BVH of any humanoid
    /// skeleton, glTF/GLB (FBX: export it from Blender as glTF).
    file: PathBuf,
    /// Robot: a shipped name (see `pamd robots`) or a robot TOML file.
    #[arg(long)]
    robot: String,
    /// Serial port of the servo bus (USB adapter or a `pamd sim-bus` pty), or `link:DEVICE`
    /// for servos behind the pamd firmware (e.g. `link:/dev/ttyACM0` for a Pico).
    #[arg(long, conflicts_with = "sim", required_unless_present = "sim")]
    port: Option<String>,
    /// Play on simulated servos in this process.
    #[arg(long)]
    sim: bool,
    /// With --sim: run on simulated time, as fast as the machine goes (no music).
    #[arg(long, requires = "sim", conflicts_with = "music")]
    fast: bool,
    /// Music to play in sync through the default audio output.
    #[arg(long)]
    music: Option<PathBuf>,
    /// Output loop rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    rate: f64,
    /// Run the output loop under real-time scheduling (SCHED_FIFO; needs root,
    /// CAP_SYS_NICE or an rtprio limit). It does not help on a shared VM, where the host's
    /// CPU throttling dominates the jitter.
    #[arg(long)]
    realtime: bool,
    /// Leg mode: stance keeps the feet planted and bounces; balance follows the dancer's
    /// weight shifts, bounce and foot lifts over the centre of mass; full copies the
    /// dancer's legs (and falls on a real robot).
    #[arg(long, value_enum, default_value_t = LegMode::Stance)]
    legs: LegMode,
    /// Write what the servos were sent and where they were to this .npz.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Replace the --record file if it exists.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    read: super::dance_file::DanceFileArgs,
    /// Keep torque on at the end (the robot holds its rest pose).
    #[arg(long)]
    hold: bool,
    /// Play only this many seconds of the dance.
    #[arg(long)]
    seconds: Option<f64>,
}

/// Run `pamd play`.
pub fn run(args: PlayArgs) -> anyhow::Result<()> {
    // clap counts --sim's default as present, so its `requires` does not catch this.
    if args.fast && !args.sim {
        bail!("--fast runs on simulated time and needs --sim; a real bus plays in real time");
    }
    let mut inputs = vec![args.file.as_path(), Path::new(&args.robot)];
    inputs.extend(args.music.as_deref());
    let record_to = args
        .record
        .as_deref()
        .map(|p| OutFile::check(p, &inputs, args.force))
        .transpose()?;
    let robot = crate::robot::load(&args.robot)
        .with_context(|| format!("loading robot '{}'", args.robot))?;
    let mut trajectory = retarget_file(&args, &robot)?;
    eprintln!(
        "{}: {:.1} s of dance, {} frames at {} onto {} ({} joints, {:?} legs)",
        args.file.display(),
        trajectory.duration_s(),
        trajectory.frames(),
        trajectory.fps(),
        robot.name,
        robot.joints.len(),
        args.legs
    );
    let config = PlayConfig {
        rate_hz: args.rate,
        torque_off_at_end: !args.hold,
        realtime: args.realtime,
        ..PlayConfig::default()
    };
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&stop))
        .context("installing the Ctrl-C handler")?;
    signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&stop))
        .context("installing the SIGTERM handler")?;

    let expected_ticks = ((trajectory.duration_s() + 25.0) * args.rate) as usize;
    let source = args.file.display().to_string();
    let mut recording = None;
    let record_to = match record_to {
        Some(target) => {
            let rec =
                recording.insert(Recording::with_capacity(robot.joints.len(), expected_ticks));
            Some(stream_recording(rec, target, &robot, args.rate, &source)?)
        }
        None => None,
    };
    let music = match &args.music {
        Some(path) => match Music::open(path) {
            Ok(m) => Some(m),
            Err(MusicError::Audio(e)) => {
                return Err(e).with_context(|| format!("--music {}", path.display()));
            }
            Err(e) => {
                eprintln!("warning: {}: {e:#}; dancing without sound", path.display());
                None
            }
        },
        None => None,
    };
    let mut on_dance = || {
        if let Some(m) = &music {
            m.start();
        }
    };

    let output = Output::from_args(args.sim, args.fast, args.port.as_deref());
    let hooks = Hooks {
        stop: &stop,
        record: recording.as_mut(),
        on_dance_start: Some(&mut on_dance),
    };
    let player = Player::new(&robot, expected_ticks);
    let report = run_player(&robot, &output, player, &mut trajectory, &config, hooks)?;
    if let Some(m) = &music {
        m.stop();
    }
    print_report(&report, args.rate);
    if let (Some(target), Some(rec)) = (record_to, &mut recording) {
        save_recording(rec, target, &robot, args.rate, &source)?;
    }
    super::output::ending(&report.ended)
}

/// Read a dance file, keeping only its first `seconds` when given (`--seconds`).
pub fn load_excerpt(
    file: &std::path::Path,
    read: &super::dance_file::DanceFileArgs,
    seconds: Option<f64>,
) -> anyhow::Result<crate::motion::Motion> {
    let mut motion =
        load(file, &read.options()?).with_context(|| format!("reading {}", file.display()))?;
    if let Some(seconds) = seconds {
        if seconds.is_nan() || seconds <= 0.0 {
            bail!("--seconds must be positive, got {seconds}");
        }
        let keep = ((seconds * motion.fps.get()).ceil() as usize + 1).min(motion.poses.len());
        motion.poses.truncate(keep);
    }
    Ok(motion)
}

/// Load, resample to 30 fps and retarget a dance file.
pub fn retarget_file(args: &PlayArgs, robot: &Robot) -> anyhow::Result<RobotTrajectory> {
    let motion = load_excerpt(&args.file, &args.read, args.seconds)?;
    let motion = resample::to_fps(&motion, Fps::CONTRACT);
    if motion.poses.len() < 2 {
        bail!(
            "{}: the dance has fewer than two frames",
            args.file.display()
        );
    }
    args.legs.check(robot)?;
    let retargeter = Retargeter::new(
        robot,
        Options {
            leg_mode: args.legs,
            ..Options::default()
        },
    );
    Ok(retargeter.motion(&motion))
}

fn print_report(r: &PlayReport, rate: f64) {
    println!("soft start    {:.2} s", r.soft_start_s);
    println!(
        "ticks         {} at {rate} Hz over {:.1} s",
        r.ticks, r.elapsed_s
    );
    println!(
        "loop jitter   p50 {:.0} µs  p99 {:.0} µs  max {:.0} µs",
        r.wake_late_us.p50, r.wake_late_us.p99, r.wake_late_us.max
    );
    println!(
        "bus per tick  mean {:.0} µs  p99 {:.0} µs  max {:.0} µs  overruns {}",
        r.bus_us.mean, r.bus_us.p99, r.bus_us.max, r.overruns
    );
    println!(
        "tracking      mean {:.2}°  p99 {:.2}°  max {:.2}°",
        r.tracking_deg.mean, r.tracking_deg.p99, r.tracking_deg.max
    );
    println!(
        "bus failures  {} writes, {} of {} reads missed a servo ({} replies lost)",
        r.write_failures, r.read_failures, r.reads, r.lost_replies
    );
    if let Some(line) = bus_summary(r) {
        println!("bus slow      {line}");
    }
    if let (Some(at), crate::playback::EndReason::Fault(fault)) = (r.fault_at_s, &r.ended) {
        println!("fault         at {at:.2} s: {fault}");
    }
}
