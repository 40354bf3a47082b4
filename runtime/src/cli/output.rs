//! Where `pamd play` and `pamd live` send their goals: simulated servos in this process, a
//! serial port, or the MCU firmware's link; one place opens each and runs the output loop.

use crate::bus::link::{LinkBus, LinkOptions, SerialLink, link_device};
use crate::bus::serial::SerialTransport;
use crate::bus::sim::SimTransport;
use crate::playback::realtime::{LOOP_PRIORITY, RealTime};
use crate::playback::{
    EndReason, Fault, Hooks, PlayConfig, PlayReport, Player, SimWallClock, Targets, VirtualClock,
    WallClock,
};
use crate::robot::Robot;
use anyhow::Context;

/// The output the command line chose.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Output {
    /// Simulated servos in this process; `fast` runs on simulated time.
    Sim {
        /// Run as fast as the machine goes instead of in real time.
        fast: bool,
        /// Every servo follows its goals this late ([`crate::bus::sim::Faults::lag`]).
        lag: std::time::Duration,
    },
    /// `--port link:DEVICE`: the MCU firmware's link.
    Link(String),
    /// `--port DEVICE`: the servo bus on a serial adapter (or a `pamd sim-bus` pty).
    Serial(String),
}

impl Output {
    /// From `--sim`, `--fast` and `--port`.
    pub fn from_args(sim: bool, fast: bool, port: Option<&str>) -> Self {
        match port {
            _ if sim => Output::Sim {
                fast,
                lag: std::time::Duration::ZERO,
            },
            Some(p) => match link_device(p) {
                Some(device) => Output::Link(device.to_string()),
                None => Output::Serial(p.to_string()),
            },
            None => Output::Sim {
                fast,
                lag: std::time::Duration::ZERO,
            },
        }
    }
}

/// Real-time scheduling for the loop on the wall clock where asked for, or a note saying
/// why it runs without.
fn realtime(config: &PlayConfig) -> Option<RealTime> {
    if !config.realtime {
        return None;
    }
    match RealTime::promote(LOOP_PRIORITY) {
        Ok(rt) => Some(rt),
        Err(e) => {
            eprintln!(
                "note: the output loop runs at normal priority ({e}); allow real-time scheduling (root, CAP_SYS_NICE or an rtprio limit) for steadier timing"
            );
            None
        }
    }
}

/// Open `output` for `robot` and run `player` on it until the dance ends (on the wall
/// clock under real-time scheduling if `config.realtime` and the system allows it).
pub fn run_player(
    robot: &Robot,
    output: &Output,
    player: Player<'_>,
    targets: &mut dyn Targets,
    config: &PlayConfig,
    hooks: Hooks<'_>,
) -> anyhow::Result<PlayReport> {
    Ok(match output {
        Output::Sim { fast, lag } => {
            let mut sim = robot.sim_bus().context("building the simulated servos")?;
            // Nothing reads the goal log here, and a demo may play for hours.
            sim.set_goal_log(false);
            for j in &robot.joints {
                if let Some(servo) = sim.servo_mut(j.id) {
                    servo.faults.lag = *lag;
                }
            }
            let transport = SimTransport::new(sim);
            let mut bus = robot
                .bus(transport)
                .context("setting goal limits on the simulated bus")?;
            if *fast {
                player.run(&mut bus, &mut VirtualClock, targets, config, hooks)?
            } else {
                let _rt = realtime(config);
                player.run(&mut bus, &mut SimWallClock::start(), targets, config, hooks)?
            }
        }
        Output::Link(device) => {
            let link = SerialLink::open(device)
                .with_context(|| format!("opening the firmware link on {device}"))?;
            let options = LinkOptions::default();
            let setup = robot
                .link_setup(&options)
                .context("the robot file does not fit the firmware link")?;
            let mut bus = LinkBus::connect(link, setup, options)
                .with_context(|| format!("configuring the firmware on {device}"))?;
            let _rt = realtime(config);
            player.run(&mut bus, &mut WallClock::start(), targets, config, hooks)?
        }
        Output::Serial(port) => {
            let transport = SerialTransport::open(port, robot.baud)
                .with_context(|| format!("opening {port} at {} baud", robot.baud))?;
            let mut bus = robot
                .bus(transport)
                .with_context(|| format!("setting goal limits on {port}"))?;
            let _rt = realtime(config);
            player.run(&mut bus, &mut WallClock::start(), targets, config, hooks)?
        }
    })
}

/// The command's result from how the loop ended: an error (so a non-zero exit) for a
/// stop or a fault, saying what was done about it.
pub fn ending(ended: &EndReason) -> anyhow::Result<()> {
    match ended {
        EndReason::Finished => Ok(()),
        EndReason::Stopped => {
            anyhow::bail!("stopped by signal; eased to rest and turned torque off")
        }
        EndReason::Fault(fault @ Fault::Writes { .. }) => {
            anyhow::bail!("{fault}; turned torque off as far as the bus allowed")
        }
        EndReason::Fault(fault) => anyhow::bail!("{fault}; eased to rest and turned torque off"),
    }
}

/// A line on what a slow or lossy bus cost, `None` when it kept up.
pub fn bus_summary(r: &PlayReport) -> Option<String> {
    (r.missed_deadlines > 0 || r.lost_replies > 0 || r.slowest_read_every > 1).then(|| {
        format!(
            "{} deadlines skipped to keep time; {} of {} reads missed a servo ({} replies lost); read back every {} ticks at the slowest",
            r.missed_deadlines, r.read_failures, r.reads, r.lost_replies, r.slowest_read_every
        )
    })
}
