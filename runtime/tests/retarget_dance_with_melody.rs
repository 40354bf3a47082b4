//! Every dance-with-melody file, retargeted onto every shipped robot and played on the
//! simulated bus: no goal outside a joint's limits and no step faster than its velocity
//! limit, counted from the simulator's own record of what it received.

mod common;

use pamd::bus::sim::SimTransport;
use pamd::motion::io::{LoadOptions, load};
use pamd::motion::{Fps, resample};
use pamd::playback::{EndReason, Hooks, PlayConfig, Player, VirtualClock};
use pamd::retarget::{LegMode, Options, Retargeter};
use pamd::robot::Robot;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

fn dance_files(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("listing dance-with-melody")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "npz"))
        .collect();
    files.sort();
    files
}

/// Seconds of each file to play on the bus (whole files with PAMD_PLAY_SECONDS=0); every
/// file is retargeted whole either way.
fn play_seconds() -> Option<f64> {
    match std::env::var("PAMD_PLAY_SECONDS") {
        Ok(s) if s.trim() == "0" => None,
        Ok(s) => Some(s.trim().parse().expect("PAMD_PLAY_SECONDS is a number")),
        Err(_) => Some(20.0),
    }
}

struct Violations {
    outside: usize,
    too_fast: usize,
    refused: usize,
    goals: usize,
}

fn play_and_count(robot: &Robot, trajectory: &pamd::retarget::RobotTrajectory) -> Violations {
    let rate = 100.0;
    let mut bus = robot
        .bus(SimTransport::new(
            robot.sim_bus().expect("simulated servos"),
        ))
        .expect("goal limits");
    let stop = AtomicBool::new(false);
    let ticks = ((trajectory.duration_s() + 25.0) * rate) as usize;
    let config = PlayConfig {
        rate_hz: rate,
        read_back: false,
        ..PlayConfig::default()
    };
    let report = Player::new(robot, ticks)
        .run(
            &mut bus,
            &mut VirtualClock,
            &mut trajectory.clone(),
            &config,
            Hooks::stop_only(&stop),
        )
        .expect("playback starts");
    assert_eq!(report.ended, EndReason::Finished, "{}", robot.name);

    let records = bus.transport_mut().bus_mut().take_goals();
    let joints: HashMap<u8, &pamd::robot::Joint> =
        robot.joints.iter().map(|j| (j.id.0, j)).collect();
    let mut last: HashMap<u8, (std::time::Duration, i32)> = HashMap::new();
    let mut v = Violations {
        outside: 0,
        too_fast: 0,
        refused: 0,
        goals: records.len(),
    };
    for r in &records {
        let joint = joints[&r.id.0];
        let (lo, hi) = joint.tick_limits();
        if r.goal.0 < lo.0 || r.goal.0 > hi.0 {
            v.outside += 1;
        }
        if !r.accepted {
            v.refused += 1;
        }
        if let Some((t0, g0)) = last.insert(r.id.0, (r.time, r.goal.0)) {
            let dt = (r.time - t0).as_secs_f64();
            let ticks_per_deg = f64::from(joint.model.position.ticks_per_rev()) / 360.0;
            // One tick of rounding on each end is allowed.
            let limit = f64::from(joint.max_velocity.0) * ticks_per_deg * dt + 2.0;
            if f64::from((r.goal.0 - g0).abs()) > limit {
                v.too_fast += 1;
            }
        }
    }
    v
}

#[test]
fn every_dance_plays_safely_on_every_shipped_robot() {
    let Some(dir) = common::dance_with_melody("every_dance_plays_safely_on_every_shipped_robot")
    else {
        return;
    };
    let robots: Vec<Robot> = pamd::robot::shipped()
        .iter()
        .map(|(name, _)| pamd::robot::load(name).expect("shipped robot loads"))
        .collect();
    let thirty = Fps::CONTRACT;
    let seconds = play_seconds();
    let mut rows = Vec::new();
    for file in dance_files(&dir) {
        let motion = match load(&file, &LoadOptions::default()) {
            Ok(m) => m,
            Err(e) => {
                // Only files with non-finite frames may fail, and they must say where.
                let msg = e.to_string();
                assert!(msg.contains("frame"), "{}: {msg}", file.display());
                load(
                    &file,
                    &LoadOptions {
                        trim_non_finite: true,
                        ..LoadOptions::default()
                    },
                )
                .expect("loads when trimmed")
            }
        };
        let motion = resample::to_fps(&motion, thirty);
        let mut excerpt = motion.clone();
        if let Some(s) = seconds {
            excerpt.poses.truncate((s * 30.0) as usize);
        }
        for robot in &robots {
            for mode in [LegMode::Stance, LegMode::Full] {
                let retargeter = Retargeter::new(
                    robot,
                    Options {
                        leg_mode: mode,
                        ..Options::default()
                    },
                );
                let trajectory = retargeter.motion(&motion);
                for (j, joint) in robot.joints.iter().enumerate() {
                    let (min, max) = joint.limits_radians();
                    let column = trajectory.column(j);
                    assert!(
                        column
                            .iter()
                            .all(|a| a.is_finite() && *a >= min && *a <= max),
                        "{} on {} ({mode:?}): {} leaves its limits",
                        file.display(),
                        robot.name,
                        joint.name
                    );
                }
                if mode == LegMode::Stance {
                    let played = if seconds.is_some() {
                        retargeter.motion(&excerpt)
                    } else {
                        trajectory
                    };
                    let v = play_and_count(robot, &played);
                    rows.push(format!(
                        "{:<12} {:<18} {:>8} goals  {} outside  {} too fast  {} refused",
                        file.file_stem().unwrap().to_string_lossy(),
                        robot.name,
                        v.goals,
                        v.outside,
                        v.too_fast,
                        v.refused
                    ));
                    assert_eq!(
                        (v.outside, v.too_fast, v.refused),
                        (0, 0, 0),
                        "{}",
                        rows.last().unwrap()
                    );
                }
            }
        }
    }
    eprintln!("{}", rows.join("\n"));
    assert!(
        rows.len() >= 61 * robots.len(),
        "{} files x robots played",
        rows.len()
    );
}
