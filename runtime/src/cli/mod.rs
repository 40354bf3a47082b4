//! The `pamd` command line.

mod audio_cmd;
mod bus_cmd;
mod calibrate;
mod dance_file;
mod demo;
mod eval_cmd;
mod features_cmd;
mod generate;
mod ids;
mod latency_cmd;
mod live;
mod motion_cmd;
mod out_file;
mod output;
mod play;
mod render;
mod robot_cmd;
mod sim_bus;

use clap::{Parser, Subcommand};

pub use ids::parse_ids;

/// `--protocol` values.
fn bus_cmd_protocol(s: &str) -> Result<bridge::Protocol, String> {
    s.parse()
        .map_err(|e: bridge::protocol::UnknownProtocol| format!("'{s}': {e}"))
}

/// `--threads N` (`pamd generate`, `pamd live`) as the model's threads: at least one.
fn model_threads(n: usize) -> anyhow::Result<crate::model::Threads> {
    anyhow::ensure!(n > 0, "--threads 0: expected at least one thread");
    Ok(crate::model::Threads(n))
}

/// `base`'s beat-sync bounds with `--beat-sync-rate` and `--beat-sync-shift` where given.
fn sync_bounds(
    base: crate::retime::BeatSync,
    rate: Option<f64>,
    shift: Option<usize>,
) -> anyhow::Result<crate::retime::BeatSync> {
    if let Some(rate) = rate {
        anyhow::ensure!(
            rate.is_finite() && rate >= 1.0,
            "--beat-sync-rate {rate}: expected a rate of 1 or more"
        );
    }
    Ok(crate::retime::BeatSync {
        max_rate: rate.unwrap_or(base.max_rate),
        max_shift_frames: shift.unwrap_or(base.max_shift_frames),
        ..base
    })
}

/// Makes a servo humanoid dance to music.
#[derive(Debug, Parser)]
#[command(name = "pamd", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Audio in: list input devices, describe files, record the live input path.
    Audio(audio_cmd::AudioArgs),
    /// Talk to servos on a serial port: scan, ping, read, write, torque, watch.
    Bus(bus_cmd::BusArgs),
    /// Serve simulated servos on a pseudo-terminal, for any client to drive as hardware.
    SimBus(sim_bus::SimBusArgs),
    /// The whole chain on built-in defaults: a synthesised groove, the shipped model, live mode
    /// on a simulated OP3, a picture and a score; no files, no hardware.
    Demo(demo::DemoArgs),
    /// List the servo models this build knows, with their units.
    Models,
    /// Replay a dance file on a robot: retarget, soft start, fixed-rate output, ease to rest.
    Play(play::PlayArgs),
    /// Dance to music as it plays: a capture device, or a file played as if live.
    Live(live::LiveArgs),
    /// Draw a dance and its robot: PNG key frames and servo plots, GIF, HTML, or write BVH.
    Render(render::RenderArgs),
    /// Dance files: show what a file holds, convert between formats and frame rates.
    Motion(motion_cmd::MotionArgs),
    /// List the shipped robots.
    Robots,
    /// Check a robot file, or print a shipped one.
    Robot(robot_cmd::RobotArgs),
    /// Measure a robot's zero offsets and ranges by hand (torque off) into a robot file.
    Calibrate(calibrate::CalibrateArgs),
    /// Measure how late the robot moves after the music it hears, for `pamd live --latency-ms`.
    CalibrateLatency(latency_cmd::LatencyArgs),
    /// EDGE's 35 music features of a song (30 fps) to .npy or .csv.
    Features(features_cmd::FeaturesArgs),
    /// Beats of a song from the online tracker, fed as if live.
    Beats(features_cmd::BeatsArgs),
    /// Generate a dance for a whole song with the shipped model, to .npz.
    Generate(generate::GenerateArgs),
    /// Score a dance against its song (BAS beside chance, PFC, diversity, plausibility), or
    /// check a robot recording (limits, speed, tracking).
    Eval(eval_cmd::EvalArgs),
}

impl Cli {
    /// Whether this command talks to servos (and so must never be cut short by a signal).
    pub fn drives_servos(&self) -> bool {
        matches!(
            self.command,
            Command::Bus(_)
                | Command::SimBus(_)
                | Command::Demo(_)
                | Command::Play(_)
                | Command::Live(_)
                | Command::Calibrate(_)
                | Command::CalibrateLatency(_)
        )
    }
}

/// Run the command line; the error chain is printed by `main`.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Audio(args) => audio_cmd::run(args),
        Command::Bus(args) => bus_cmd::run(args),
        Command::SimBus(args) => sim_bus::run(args),
        Command::Demo(args) => demo::run(args),
        Command::Play(args) => play::run(args),
        Command::Render(args) => render::run(args),
        Command::Live(args) => live::run(args),
        Command::Motion(args) => motion_cmd::run(args),
        Command::Robots => robot_cmd::list(),
        Command::Robot(args) => robot_cmd::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::CalibrateLatency(args) => latency_cmd::run(args),
        Command::Features(args) => features_cmd::run_features(args),
        Command::Beats(args) => features_cmd::run_beats(args),
        Command::Generate(args) => generate::run(args),
        Command::Eval(args) => eval_cmd::run(args),
        Command::Models => {
            println!(
                "{:<12} {:<5} {:>6} {:>11} {:>10} {:>9}",
                "model", "proto", "number", "ticks/360°", "max rpm", "torque Nm"
            );
            for m in bridge::control_table::MODELS {
                println!(
                    "{:<12} {:<5} {:>6} {:>11.1} {:>10.1} {:>9.2}",
                    m.name,
                    m.protocol.name(),
                    m.model_number,
                    m.position.ticks_per_rev(),
                    m.max_speed_rpm,
                    m.stall_torque_nm
                );
            }
            Ok(())
        }
    }
}
