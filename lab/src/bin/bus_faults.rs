//! The output loop against bus faults: a dance played on the simulated OP3 at simulated time
//! while its servos drop, corrupt or delay replies, vanish, overload or jam, each fault
//! switched on partway through, over several seeds. One row per fault and rate.
//!
//!     cargo run --release -p pamd-lab --bin bus_faults -- [--seeds N] [--at S] DANCE
//!
//! Columns: how the runs ended; for those that played to the end, how far the dance's last
//! tick was from its plan (worst over the seeds), deadlines skipped, reads that missed a
//! servo and replies lost (means), the slowest read-back spacing and the goal steps past a
//! joint's speed limit as `pamd eval --record` counts them (worst); for faults, the time from
//! the fault's onset to torque off (worst).

use anyhow::{Context, bail};
use pamd::bus::ServoId;
use pamd::bus::sim::{Faults, SimBus, SimTransport};
use pamd::eval::tracking::{RobotRecording, check};
use pamd::motion::io::{LoadOptions, load};
use pamd::motion::{Fps, resample};
use pamd::playback::{EndReason, FaultAt, Hooks, PlayConfig, PlayReport, Player, Recording};
use pamd::retarget::{Options, Retargeter, RobotTrajectory};
use pamd::robot::Robot;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// A fault: a name, its rate or size, and what it does to the servos.
struct Case {
    name: &'static str,
    level: &'static str,
    apply: fn(&mut SimBus),
}

fn every(bus: &mut SimBus, f: impl Fn(&mut Faults)) {
    let ids: Vec<ServoId> = bus.servos().iter().map(|s| s.id()).collect();
    for id in ids {
        if let Some(s) = bus.servo_mut(id) {
            f(&mut s.faults);
        }
    }
}

fn one(bus: &mut SimBus, id: u8, f: impl Fn(&mut Faults)) {
    if let Some(s) = bus.servo_mut(ServoId(id)) {
        f(&mut s.faults);
    }
}

const CASES: &[Case] = &[
    Case {
        name: "none",
        level: "-",
        apply: |_| {},
    },
    Case {
        name: "drop",
        level: "1%",
        apply: |b| every(b, |f| f.drop_rate = 0.01),
    },
    Case {
        name: "drop",
        level: "5%",
        apply: |b| every(b, |f| f.drop_rate = 0.05),
    },
    Case {
        name: "drop",
        level: "10%",
        apply: |b| every(b, |f| f.drop_rate = 0.10),
    },
    Case {
        name: "drop",
        level: "30%",
        apply: |b| every(b, |f| f.drop_rate = 0.30),
    },
    Case {
        name: "corrupt",
        level: "5%",
        apply: |b| every(b, |f| f.corrupt_rate = 0.05),
    },
    Case {
        name: "corrupt",
        level: "30%",
        apply: |b| every(b, |f| f.corrupt_rate = 0.30),
    },
    Case {
        name: "delay",
        level: "10 ms",
        apply: |b| every(b, |f| f.delay = Duration::from_millis(10)),
    },
    Case {
        name: "delay",
        level: "30 ms",
        apply: |b| every(b, |f| f.delay = Duration::from_millis(30)),
    },
    Case {
        name: "vanish",
        level: "servo 5",
        apply: |b| one(b, 5, |f| f.vanished = true),
    },
    Case {
        name: "overload",
        level: "servo 5",
        apply: |b| one(b, 5, |f| f.overload = true),
    },
    Case {
        name: "jam",
        level: "servo 3",
        apply: |b| one(b, 3, |f| f.stuck = true),
    },
    Case {
        name: "hot",
        level: "76 °C",
        apply: |b| one(b, 9, |f| f.temperature_c = Some(76)),
    },
    Case {
        name: "supply",
        level: "9.7 V",
        apply: |b| every(b, |f| f.voltage_dv = Some(97)),
    },
];

/// One run: the report, the recording read back, and when the run ended.
struct Run {
    report: PlayReport,
    recording: RobotRecording,
    ended_at: Duration,
}

fn run(
    robot: &Robot,
    trajectory: &RobotTrajectory,
    seed: u64,
    at: Duration,
    apply: fn(&mut SimBus),
) -> anyhow::Result<Run> {
    let mut sim = robot.sim_bus()?;
    sim.seed(seed);
    let mut bus = robot.bus(SimTransport::new(sim))?;
    let mut trajectory = trajectory.clone();
    let ticks = ((trajectory.duration_s() + 25.0) * 100.0) as usize;
    let mut recording = Recording::with_capacity(robot.joints.len(), ticks);
    let stop = AtomicBool::new(false);
    let report = Player::new(robot, ticks).run(
        &mut bus,
        &mut FaultAt::new(at, apply),
        &mut trajectory,
        &PlayConfig::default(),
        Hooks {
            stop: &stop,
            record: Some(&mut recording),
            on_dance_start: None,
        },
    )?;
    Ok(Run {
        report,
        recording: recording.read_back(robot, 100.0, "bus_faults"),
        ended_at: bus.transport_mut().now(),
    })
}

/// Seconds between the dance's last tick and when its plan had it end.
fn off_plan_s(run: &Run, duration_s: f64) -> Option<f64> {
    let rec = &run.recording;
    let last = rec.phase.iter().rposition(|&p| p == 1)?;
    let planned = f64::from(rec.t_s[0]) + run.report.soft_start_s + duration_s;
    Some(f64::from(rec.t_s[last]) - planned)
}

/// Goal steps past a joint's speed limit, as `pamd eval --record` counts them.
fn too_fast(run: &Run, robot: &Robot) -> anyhow::Result<usize> {
    Ok(check(&run.recording, robot)?.steps_too_fast)
}

fn main() -> anyhow::Result<()> {
    let mut seeds = 5u64;
    let mut at_s = 10.0f64;
    let mut dance: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seeds" => seeds = args.next().context("--seeds N")?.parse()?,
            "--at" => at_s = args.next().context("--at SECONDS")?.parse()?,
            _ if a.starts_with('-') => bail!("unknown option {a}"),
            _ => dance = Some(PathBuf::from(a)),
        }
    }
    let Some(dance) = dance else {
        bail!("usage: bus_faults [--seeds N] [--at SECONDS] DANCE");
    };
    let robot = pamd::robot::load("op3")?;
    let motion = load(
        &dance,
        &LoadOptions {
            trim_non_finite: true,
            ..LoadOptions::default()
        },
    )
    .with_context(|| format!("reading {}", dance.display()))?;
    let motion = resample::to_fps(&motion, Fps::CONTRACT);
    let trajectory = Retargeter::new(&robot, Options::default()).motion(&motion);
    let duration_s = trajectory.duration_s();
    println!(
        "{}: {duration_s:.1} s on the simulated OP3, faults from {at_s} s, {seeds} seeds",
        dance.display()
    );
    println!(
        "{:<9} {:>8} {:>9} {:>9} {:>8} {:>11} {:>8} {:>6} {:>8} {:>12}",
        "fault",
        "level",
        "finished",
        "off plan",
        "skipped",
        "reads miss",
        "lost",
        "every",
        "too fast",
        "to torque off"
    );
    for case in CASES {
        let at = if case.name == "none" {
            Duration::MAX
        } else {
            Duration::from_secs_f64(at_s)
        };
        let mut finished = 0;
        let (mut off, mut skipped, mut missed, mut lost, mut every, mut fast, mut stop) =
            (0.0f64, 0.0, 0.0, 0.0, 1u32, 0usize, None::<f64>);
        let mut reason = String::new();
        for seed in 1..=seeds {
            let r = run(&robot, &trajectory, seed, at, case.apply)?;
            match &r.report.ended {
                EndReason::Finished => {
                    finished += 1;
                    let e = off_plan_s(&r, duration_s).unwrap_or(f64::NAN);
                    if e.abs() > off.abs() {
                        off = e;
                    }
                }
                EndReason::Fault(f) => {
                    let after = r.ended_at.saturating_sub(at).as_secs_f64();
                    stop = Some(stop.map_or(after, |s: f64| s.max(after)));
                    reason = f.to_string();
                }
                EndReason::Stopped => {}
            }
            skipped += r.report.missed_deadlines as f64 / seeds as f64;
            missed += r.report.read_failures as f64 / seeds as f64;
            lost += r.report.lost_replies as f64 / seeds as f64;
            every = every.max(r.report.slowest_read_every);
            fast = fast.max(too_fast(&r, &robot)?);
        }
        println!(
            "{:<9} {:>8} {:>9} {:>9} {:>8.0} {:>11.0} {:>8.0} {:>6} {:>8} {:>12}",
            case.name,
            case.level,
            format!("{finished}/{seeds}"),
            if finished > 0 {
                format!("{off:+.3} s")
            } else {
                "-".into()
            },
            skipped,
            missed,
            lost,
            every,
            fast,
            stop.map_or("-".into(), |s| format!("{s:.2} s")),
        );
        if !reason.is_empty() {
            println!("          {reason}");
        }
    }
    Ok(())
}
