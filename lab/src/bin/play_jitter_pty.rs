//! Output-loop jitter on the pty simulator: the real player (wall clock, serial port) drives
//! a robot's simulated servos served on a pseudo-terminal, and prints wake-up lateness and
//! bus time per tick.
//!
//!     cargo run --release -p pamd-lab --bin play_jitter_pty -- [ROBOT] [SECONDS] [DANCE]
//!
//! Defaults: op3, 60 s, a synthetic sway; DANCE is any file `pamd play` reads.

use pamd::bus::serial::SerialTransport;
use pamd::bus::sim::pty::PtyServer;
use pamd::motion::{Fps, io, resample};
use pamd::playback::{Hooks, PlayConfig, Player, WallClock};
use pamd::retarget::{Options, Retargeter, RobotTrajectory};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn sway(robot: &pamd::robot::Robot, seconds: f64) -> RobotTrajectory {
    let fps = 30.0;
    let frames = (seconds * fps) as usize + 1;
    let columns: Vec<Vec<f32>> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let (lo, hi) = joint.limits_radians();
            let (mid, amp) = (0.5 * (lo + hi), 0.2 * (hi - lo));
            (0..frames)
                .map(|f| {
                    mid + amp
                        * (std::f32::consts::TAU * 0.5 * f as f32 / fps as f32 + j as f32).sin()
                })
                .collect()
        })
        .collect();
    RobotTrajectory::from_columns(
        Fps::CONTRACT,
        robot.joints.iter().map(|j| j.name.clone()).collect(),
        &columns,
    )
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let robot = pamd::robot::load(args.first().map_or("op3", String::as_str))?;
    let seconds: f64 = args.get(1).map_or(Ok(60.0), |s| s.parse())?;
    let mut trajectory = match args.get(2) {
        Some(path) => {
            let mut motion = io::load(
                path.as_ref(),
                &io::LoadOptions {
                    trim_non_finite: true,
                    ..io::LoadOptions::default()
                },
            )?;
            motion = resample::to_fps(&motion, Fps::CONTRACT);
            motion.poses.truncate((seconds * 30.0) as usize + 1);
            Retargeter::new(&robot, Options::default()).motion(&motion)
        }
        None => sway(&robot, seconds),
    };

    let mut server = PtyServer::open(robot.sim_bus()?)?;
    let path = server.path().to_string_lossy().into_owned();
    let stop_server = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop_server);
    let thread = std::thread::spawn(move || server.serve(&flag, |_| {}));

    let transport = SerialTransport::open(&path, robot.baud)?;
    let mut bus = robot.bus(transport)?;
    let config = PlayConfig::default();
    let ticks = ((trajectory.duration_s() + 25.0) * config.rate_hz) as usize;
    let report = Player::new(&robot, ticks).run(
        &mut bus,
        &mut WallClock::start(),
        &mut trajectory,
        &config,
        Hooks::stop_only(&AtomicBool::new(false)),
    )?;
    stop_server.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = thread.join();

    println!(
        "robot {} ({} servos, {} at {} baud) over {path}",
        robot.name,
        robot.joints.len(),
        robot.protocol.name(),
        robot.baud
    );
    println!(
        "{:<22} {:>9} {:>9} {:>9} {:>9}",
        "per tick (µs)", "mean", "p50", "p99", "max"
    );
    for (name, s) in [
        ("wake-up lateness", report.wake_late_us),
        ("bus write + read", report.bus_us),
    ] {
        println!(
            "{name:<22} {:>9.0} {:>9.0} {:>9.0} {:>9.0}",
            s.mean, s.p50, s.p99, s.max
        );
    }
    println!(
        "ticks {}  overruns {}  write failures {}  read failures {}  tracking p99 {:.2}°",
        report.ticks,
        report.overruns,
        report.write_failures,
        report.read_failures,
        report.tracking_deg.p99
    );
    Ok(())
}
