//! Dances played on the simulated servos: the output loop (soft start, rate limits, ease to
//! rest) at simulated time, and what the servos read back, as `pamd eval --record` reads a
//! recording.
use pamd::bus::sim::SimTransport;
use pamd::eval::tracking::RobotRecording;
use pamd::motion::Fps;
use pamd::playback::{Hooks, PlayConfig, Player, Recording, VirtualClock};
use pamd::retarget::RobotTrajectory;
use pamd::robot::Robot;
use std::sync::atomic::AtomicBool;

/// The trajectory of servo `angles` (frames × joints at 30 fps, radians) for `robot`.
pub fn trajectory(robot: &Robot, angles: &[f32]) -> RobotTrajectory {
    let n = robot.joints.len();
    let columns: Vec<Vec<f32>> = (0..n)
        .map(|j| angles.chunks(n).map(|frame| frame[j]).collect())
        .collect();
    let names = robot.joints.iter().map(|j| j.name.clone()).collect();
    RobotTrajectory::from_columns(Fps::CONTRACT, names, &columns)
}

/// `trajectory` played by the output loop on `robot`'s simulated servos at simulated time:
/// the recording of goals and read-back, named `source`.
pub fn play_on_sim(
    robot: &Robot,
    trajectory: &mut RobotTrajectory,
    source: &str,
) -> anyhow::Result<RobotRecording> {
    let config = PlayConfig::default();
    let ticks = ((trajectory.duration_s() + 25.0) * config.rate_hz) as usize;
    let mut recording = Recording::with_capacity(robot.joints.len(), ticks);
    let mut bus = robot.bus(SimTransport::new(robot.sim_bus()?))?;
    let stop = AtomicBool::new(false);
    let hooks = Hooks {
        stop: &stop,
        record: Some(&mut recording),
        on_dance_start: None,
    };
    Player::new(robot, ticks).run(&mut bus, &mut VirtualClock, trajectory, &config, hooks)?;
    Ok(recording.read_back(robot, config.rate_hz, source))
}
