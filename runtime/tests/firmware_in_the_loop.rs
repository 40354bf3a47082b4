//! Firmware in the loop: the runtime's [`LinkBus`] talks to the real firmware core over an
//! in-memory link; the firmware drives OP3's simulated servos through a simulated
//! half-duplex UART, all on one virtual clock (see `firmware_harness`).

mod common;
mod firmware_harness;

use bridge::link::{DeviceState, HostMessage, Keyframe, RobotConfig};
use bridge::{ServoId, Ticks};
use firmware_harness::{FilClock, FilPort};
use pamd::bus::link::{LinkBus, LinkError, LinkOptions};
use pamd::bus::sim::GoalRecord;
use pamd::bus::{Goal, ServoBus};
use pamd::playback::{EndReason, Hooks, LoopClock, PlayConfig, Player};
use pamd::robot::Robot;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

const TICK: Duration = Duration::from_millis(5);

fn op3() -> Robot {
    pamd::robot::load("op3").expect("op3 is shipped")
}

fn connect(robot: &Robot) -> LinkBus<FilPort> {
    let port = FilPort::new(robot.sim_bus().expect("op3 simulates"));
    LinkBus::connect(
        port,
        robot.link_setup(&LinkOptions::default()).expect("op3 fits"),
        LinkOptions::default(),
    )
    .expect("the firmware accepts op3")
}

fn goals_of(records: &[GoalRecord], id: ServoId) -> Vec<GoalRecord> {
    records.iter().filter(|r| r.id == id).copied().collect()
}

/// Every wire rule held: no byte sent without the direction pin, none cut off, no collision.
fn assert_clean_wire(bus: &mut LinkBus<FilPort>) {
    let w = bus.port_mut().wire.borrow();
    assert_eq!(
        w.bytes_without_direction, 0,
        "bytes written with the pin released"
    );
    assert_eq!(
        w.released_early, 0,
        "pin released before transmission complete"
    );
    assert_eq!(
        w.collided_bytes, 0,
        "servo replies collided with transmissions"
    );
    assert!(w.packets > 0);
}

#[test]
fn a_dance_through_the_firmware_reaches_the_servos_interpolated_and_within_limits() {
    let robot = op3();
    let mut bus = connect(&robot);
    // Two seconds of every joint swinging ±0.4 rad around rest at 0.5 Hz.
    let mut trajectory = common::swing(&robot, 2.0, 0.4, 0.5);
    let stop = AtomicBool::new(false);
    let report = Player::new(&robot, 1000)
        .run(
            &mut bus,
            &mut FilClock,
            &mut trajectory,
            &PlayConfig::default(),
            Hooks {
                stop: &stop,
                record: None,
                on_dance_start: None,
            },
        )
        .expect("playback runs");
    assert_eq!(report.ended, EndReason::Finished, "{report:?}");
    assert_eq!(report.read_failures, 0);
    assert_clean_wire(&mut bus);

    let keyframes = bus.keyframes_sent();
    let records = bus.port_mut().wire.borrow().bus.goals().to_vec();
    for j in &robot.joints {
        let (lo, hi) = j.tick_limits();
        let mine = goals_of(&records, j.id);
        // Interpolated at the 200 Hz bus rate: about two goal writes per 100 Hz keyframe.
        assert!(
            mine.len() as f64 > 1.8 * keyframes as f64,
            "{}: {} goals for {keyframes} keyframes",
            j.name,
            mine.len()
        );
        for r in &mine {
            assert!(r.accepted, "{}: servo refused {:?}", j.name, r);
            assert!(
                lo <= r.goal && r.goal <= hi,
                "{}: {:?} outside {lo:?}..{hi:?}",
                j.name,
                r
            );
        }
    }
    // The player's ease to rest reached the servos, then torque went off (the firmware
    // handles the torque message at its next poll).
    let t = bus.port_mut().time() + TICK;
    bus.port_mut().run_until(t, false);
    for j in &robot.joints {
        let last = goals_of(&records, j.id).last().copied().expect("goals");
        assert_eq!(last.goal, j.to_ticks(j.rest.to_radians()), "{}", j.name);
        let w = bus.port_mut().wire.borrow();
        assert!(
            !w.bus.servo(j.id).expect("on the bus").torque_on(),
            "{}",
            j.name
        );
    }
    let stats = bus.telemetry().expect("telemetry arrived").stats;
    assert_eq!(stats.crc_errors + stats.malformed, 0, "{stats:?}");
}

/// Send hand-made keyframes (bypassing the host clamp) and run the firmware.
fn keyframe(host_time: Duration, goals: &[i32]) -> HostMessage {
    HostMessage::Keyframe(Keyframe {
        host_time_us: host_time.as_micros() as u64,
        goals_ticks: goals.iter().copied().collect(),
    })
}

fn config(bus: &LinkBus<FilPort>) -> RobotConfig {
    bus.config().clone()
}

fn torque_on_and_settle(bus: &mut LinkBus<FilPort>) {
    let ids: Vec<ServoId> = bus.config().servos.iter().map(|s| ServoId(s.id)).collect();
    bus.set_torque(&ids, true).expect("torque on");
    let t = bus.port_mut().time() + Duration::from_millis(20);
    bus.port_mut().run_until(t, false);
}

#[test]
fn the_mcu_interpolates_between_keyframes_and_enforces_the_limits_itself() {
    let robot = op3();
    let mut bus = connect(&robot);
    let cfg = config(&bus);
    torque_on_and_settle(&mut bus);
    let margin = Duration::from_micros(u64::from(cfg.jitter_margin_us));

    // Servo 0 ramps +100 ticks per 100 ms (well inside its speed limit) in keyframes 10 ms
    // apart, which the 200 Hz bus splits in two; servo 1 is sent 500 ticks past its
    // maximum, which only the firmware's clamp stands between.
    let ids: Vec<ServoId> = cfg.servos.iter().map(|s| ServoId(s.id)).collect();
    let mut held = vec![Ticks(0); ids.len()];
    bus.read_positions(&ids, &mut held).expect("telemetry");
    let base: Vec<i32> = held.iter().map(|t| t.0).collect();
    let t0 = bus.port_mut().time() + Duration::from_millis(10);
    let step = Duration::from_millis(100);
    let every = Duration::from_millis(10);
    // Each keyframe is sent at the host time it carries, as the host's player does (the
    // firmware reads the host's clock from them).
    bus.port_mut().run_until(t0, false);
    let start = bus.port_mut().time();
    for k in 0..=30 {
        let mut g = base.clone();
        g[0] += 10 * k;
        if k >= 10 {
            g[1] = cfg.servos[1].max_ticks + 500;
        }
        let t = t0 + every * k as u32;
        bus.port_mut().run_until(t, false);
        bus.send(&keyframe(t, &g)).expect("send");
        bus.port_mut().firmware.poll();
    }
    let end = t0 + step * 4 + margin + Duration::from_millis(300);
    while bus.port_mut().time() < end {
        bus.heartbeat().expect("heartbeat");
        let t = bus.port_mut().time() + Duration::from_millis(50);
        bus.port_mut().run_until(t, false);
    }
    assert_clean_wire(&mut bus);

    let records = bus.port_mut().wire.borrow().bus.goals().to_vec();
    let s0 = &cfg.servos[0];
    let ramp: Vec<GoalRecord> = goals_of(&records, ServoId(s0.id))
        .into_iter()
        .filter(|r| r.time > start)
        .collect();
    // Keyframe k, sent at host time t0 + k·step, plays a margin later.
    let slope = 100.0 / step.as_secs_f64(); // ticks per second
    let wire = pamd::bus::transport::wire_time(14 + 5 * cfg.servos.len(), cfg.baud);
    let mut checked = 0;
    for r in &ramp {
        let sampled = r.time.saturating_sub(wire + Duration::from_micros(200));
        let Some(into) = sampled.checked_sub(start + margin) else {
            continue;
        };
        if into > step * 3 {
            continue;
        }
        let expected = f64::from(base[0]) + slope * into.as_secs_f64();
        let err = (f64::from(r.goal.0) - expected).abs();
        // A goal is computed at its tick, ≤ 1 ms before it lands: slope × 1 ms = 0.1 tick.
        assert!(
            err <= 2.0,
            "goal {} at {:?}, expected {expected:.1}",
            r.goal.0,
            r.time
        );
        checked += 1;
    }
    // 300 ms of ramp at 200 Hz.
    assert!(checked >= 55, "only {checked} interpolated goals checked");

    let s1 = &cfg.servos[1];
    let clamped = goals_of(&records, ServoId(s1.id));
    assert!(clamped.iter().all(|r| r.goal.0 <= s1.max_ticks));
    assert_eq!(clamped.last().map(|r| r.goal.0), Some(s1.max_ticks));
    // Speed limit: consecutive goals never step more than max speed × one tick.
    let max_step =
        (u64::from(s1.max_speed_ticks_per_s) * TICK.as_micros() as u64 / 1_000_000).max(1) as i32;
    for w in clamped.windows(2) {
        assert!((w[1].goal.0 - w[0].goal.0).abs() <= max_step, "{w:?}");
    }
    bus.receive(Duration::from_millis(30)).expect("telemetry");
    let t = bus.telemetry().expect("telemetry");
    assert!(t.stats.goals_limited > 0, "{:?}", t.stats);
    assert_eq!(t.stats.keyframes_dropped, 0, "{:?}", t.stats);
    assert_eq!(t.state, DeviceState::Playing);
}

#[test]
fn the_watchdog_eases_to_the_safe_pose_after_200_ms_of_silence_then_turns_torque_off() {
    let robot = op3();
    let mut bus = connect(&robot);
    let cfg = config(&bus);
    torque_on_and_settle(&mut bus);
    // Hold where the servos are, through the host path.
    let ids: Vec<ServoId> = cfg.servos.iter().map(|s| ServoId(s.id)).collect();
    let mut held = vec![Ticks(0); ids.len()];
    bus.read_positions(&ids, &mut held).expect("telemetry");
    let goals: Vec<Goal> = ids
        .iter()
        .zip(&held)
        .map(|(&id, &position)| Goal { id, position })
        .collect();
    for _ in 0..30 {
        bus.write_goals(&goals).expect("keyframe");
        let t = bus.port_mut().time() + Duration::from_millis(10);
        bus.port_mut().run_until(t, false);
    }
    let last_frame = bus.port_mut().sent.last().expect("frames sent").at;
    // Silence: let two seconds of simulated time pass with no host frame.
    bus.port_mut()
        .run_until(last_frame + Duration::from_secs(2), false);
    assert_clean_wire(&mut bus);

    let records = bus.port_mut().wire.borrow().bus.goals().to_vec();
    let watchdog = Duration::from_millis(u64::from(cfg.watchdog_ms));
    let ease = Duration::from_millis(u64::from(cfg.ease_ms));
    let mut moved = 0;
    for s in &cfg.servos {
        let id = ServoId(s.id);
        let mine: Vec<GoalRecord> = goals_of(&records, id)
            .into_iter()
            .filter(|r| r.time > last_frame)
            .collect();
        let hold = mine.first().expect("goals after the last frame").goal;
        if hold.0 != s.safe_ticks {
            let first_move = mine
                .iter()
                .find(|r| r.goal != hold)
                .unwrap_or_else(|| panic!("servo {id} never moved towards safe"));
            let silent_for = first_move.time - last_frame;
            assert!(
                silent_for > watchdog && silent_for <= watchdog + TICK + Duration::from_millis(1),
                "servo {id}: easing began {silent_for:?} after the last host frame"
            );
            moved += 1;
        }
        let reached = mine
            .iter()
            .find(|r| r.goal.0 == s.safe_ticks)
            .unwrap_or_else(|| panic!("servo {id} never reached safe {}", s.safe_ticks));
        // The ease takes `ease`, or longer where the speed limit cannot cover the distance.
        let distance = f64::from((hold.0 - s.safe_ticks).abs());
        let at_speed = Duration::from_secs_f64(distance / f64::from(s.max_speed_ticks_per_s));
        assert!(
            reached.time - last_frame <= watchdog + ease.max(at_speed) + TICK * 3,
            "servo {id} reached safe {:?} after the last frame",
            reached.time - last_frame
        );
        let sim = bus.port_mut().wire.borrow();
        let servo = sim.bus.servo(id).expect("servo on the bus");
        assert!(!servo.torque_on(), "servo {id}: torque still on");
    }
    assert!(
        moved >= cfg.servos.len() / 2,
        "only {moved} servos were off the safe pose"
    );
    assert_eq!(bus.port_mut().firmware.state(), DeviceState::Safe);
    // The host sees it: a goal write now fails instead of silently doing nothing.
    bus.receive(Duration::from_millis(30)).expect("telemetry");
    assert!(bus.write_goals(&goals).is_err());
}

#[test]
fn a_baud_the_uart_cannot_make_is_refused_at_configuration() {
    let robot = op3();
    let mut sim = robot.sim_bus().expect("op3 simulates");
    // Simulated servos at 1 Mbps while the robot file says 2 Mbps.
    sim = {
        let mut other = pamd::bus::sim::SimBus::new(sim.protocol(), 1_000_000, true);
        for s in sim.servos() {
            other.add(s.id(), s.model()).expect("same models");
        }
        other
    };
    let err = LinkBus::connect(
        FilPort::new(sim),
        robot.link_setup(&LinkOptions::default()).expect("op3 fits"),
        LinkOptions::default(),
    )
    .expect_err("baud mismatch");
    assert!(matches!(err, LinkError::Rejected(_)), "{err}");
}

/// The player's clock on the firmware-in-the-loop, noting how many keyframes the firmware
/// holds at each tick while it plays.
struct WatchBuffer {
    levels: (usize, usize),
    playing: bool,
    /// When the firmware's underrun or dropped-keyframe counts went up once it played, and to
    /// what.
    misses: Vec<(Duration, u32, u32)>,
    /// The counts when it started playing.
    before: Option<(u32, u32)>,
}

impl LoopClock<LinkBus<FilPort>> for WatchBuffer {
    fn now(&mut self, bus: &mut LinkBus<FilPort>) -> Duration {
        FilClock.now(bus)
    }

    fn wait_until(&mut self, bus: &mut LinkBus<FilPort>, deadline: Duration) {
        FilClock.wait_until(bus, deadline);
        let now = bus.port_mut().time();
        let firmware = &bus.port_mut().firmware;
        let stats = firmware.stats();
        let counts = (stats.underruns, stats.keyframes_dropped);
        // The hold written before torque goes on is dropped by design: count from playing.
        if let Some(before) = self.before {
            let last = self.misses.last().map_or(before, |m| (m.1, m.2));
            if counts != last {
                self.misses.push((now, counts.0, counts.1));
            }
        }
        if firmware.state() == DeviceState::Playing {
            self.before.get_or_insert(counts);
            let level = firmware.buffer_level();
            if self.playing {
                self.levels = (self.levels.0.min(level), self.levels.1.max(level));
            }
            // Count from the second keyframe on: the first fills the margin.
            self.playing = true;
        }
    }
}

/// The firmware re-anchors the host's clock on every keyframe: with the MCU's crystal 200
/// ppm fast or slow, an hour of dance plays a jitter margin behind the host from start to
/// end. Before, it anchored once: fast, the margin was gone after 150 s (underruns); slow,
/// the robot fell 0.72 s behind and the buffer overflowed after 51 minutes.
#[test]
fn an_hour_on_a_drifting_mcu_clock_stays_a_margin_behind_the_host() {
    let seconds: f64 = std::env::var("PAMD_DRIFT_TEST_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3600.0);
    // One thread per crystal: an hour of simulated bus is a minute and a half of debug build.
    let runs: Vec<_> = [200.0, -200.0]
        .into_iter()
        .map(|ppm| std::thread::spawn(move || play_an_hour_drifting(ppm, seconds)))
        .collect();
    for run in runs {
        run.join().expect("the drift run panicked");
    }
}

fn play_an_hour_drifting(ppm: f64, seconds: f64) {
    let robot = op3();
    let port = FilPort::drifting(robot.sim_bus().expect("op3 simulates"), ppm);
    let options = LinkOptions::default();
    let mut bus = LinkBus::connect(port, robot.link_setup(&options).expect("op3 fits"), options)
        .expect("the firmware accepts op3");
    // A slow swing, 0.2 rad at 0.08 Hz, for the hour.
    let mut trajectory = common::swing(&robot, seconds, 0.2, 0.08);
    let stop = AtomicBool::new(false);
    let mut clock = WatchBuffer {
        levels: (usize::MAX, 0),
        playing: false,
        misses: Vec::new(),
        before: None,
    };
    let report = Player::new(&robot, 1000)
        .run(
            &mut bus,
            &mut clock,
            &mut trajectory,
            &PlayConfig::default(),
            Hooks::stop_only(&stop),
        )
        .expect("playback runs");
    assert_eq!(report.ended, EndReason::Finished, "{ppm} ppm: {report:?}");
    // No keyframe held short or dropped while the dance played (the last ticks of the
    // ease to rest, after the final keyframe, hold by design).
    let dance_end = Duration::from_secs_f64(report.soft_start_s + seconds);
    let during: Vec<_> = clock.misses.iter().filter(|m| m.0 <= dance_end).collect();
    assert!(
        during.is_empty(),
        "{ppm} ppm: {} misses while dancing, the first at {:?}",
        during.len(),
        during.first().map(|m| m.0)
    );
    // 30 ms of margin at 100 Hz is three keyframes; drift must not move that.
    let (low, high) = clock.levels;
    assert!(
        (2..=5).contains(&low) && (2..=5).contains(&high),
        "{ppm} ppm: the firmware held {low}..={high} keyframes"
    );
}
