//! The output loop under bus faults, on the simulated OP3 and the simulator's virtual clock,
//! which this test drives: faults are switched on at a chosen loop time.
//!
//! Up to 5 % lost or corrupted replies, or 10 ms of extra reply delay, must cost read-backs
//! only: the dance ends on time, no goal steps past a joint's speed limit, no goal leaves
//! the limits. 30 % loss, a vanished servo, an overload bit or a jammed joint is a fault:
//! the loop names it and is torque-off within a second of it.

mod common;

use bridge::control_table::names;
use pamd::bus::sim::{Faults, SimBus, SimTransport};
use pamd::bus::{ProtocolBus, ServoId};
use pamd::eval::tracking::check;
use pamd::playback::{
    EndReason, Fault, FaultAt, Hooks, PlayConfig, PlayError, PlayReport, Player, Recording,
};
use pamd::robot::Robot;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

type SimBusOnClock = ProtocolBus<SimTransport>;

const RATE_HZ: f64 = 100.0;
const DANCE_S: f64 = 6.0;
const FAULT_AT: Duration = Duration::from_secs(4);

fn op3() -> Robot {
    pamd::robot::load("op3").expect("op3 is shipped")
}

/// One run of the swing on a fresh simulated OP3 with `inject` applied at `at`.
struct Run {
    robot: Robot,
    report: PlayReport,
    recording: Recording,
    bus: SimBusOnClock,
    trajectory_s: f64,
}

fn play(seed: u64, at: Duration, inject: impl FnMut(&mut SimBus)) -> Run {
    play_on(seed, |_| {}, at, inject).expect("playback starts")
}

/// [`play`] on servos that `before` has given faults from the start.
fn play_on(
    seed: u64,
    mut before: impl FnMut(&mut SimBus),
    at: Duration,
    inject: impl FnMut(&mut SimBus),
) -> Result<Run, PlayError> {
    let robot = op3();
    let mut sim = robot.sim_bus().expect("op3 simulates");
    sim.seed(seed);
    before(&mut sim);
    let mut bus = robot.bus(SimTransport::new(sim)).expect("op3 bus");
    let mut trajectory = common::swing(&robot, DANCE_S, 0.4, 0.5);
    let trajectory_s = trajectory.duration_s();
    let ticks = ((trajectory_s + 25.0) * RATE_HZ) as usize;
    let mut recording = Recording::with_capacity(robot.joints.len(), ticks);
    let stop = AtomicBool::new(false);
    let mut clock = FaultAt::new(at, inject);
    let report = Player::new(&robot, ticks).run(
        &mut bus,
        &mut clock,
        &mut trajectory,
        &PlayConfig {
            rate_hz: RATE_HZ,
            ..PlayConfig::default()
        },
        Hooks {
            stop: &stop,
            record: Some(&mut recording),
            on_dance_start: None,
        },
    )?;
    Ok(Run {
        robot,
        report,
        recording,
        bus,
        trajectory_s,
    })
}

fn every_servo(f: impl Fn(&mut Faults)) -> impl FnMut(&mut SimBus) {
    move |bus: &mut SimBus| {
        let ids: Vec<ServoId> = bus.servos().iter().map(|s| s.id()).collect();
        for id in ids {
            f(&mut bus.servo_mut(id).expect("servo").faults);
        }
    }
}

fn one_servo(id: u8, f: impl Fn(&mut Faults)) -> impl FnMut(&mut SimBus) {
    move |bus: &mut SimBus| f(&mut bus.servo_mut(ServoId(id)).expect("servo").faults)
}

impl Run {
    /// Seconds between when the dance's last tick ran and when the plan had it end.
    fn dance_end_error_s(&self) -> f64 {
        let rec = self.recording.read_back(&self.robot, RATE_HZ, "test");
        let first = f64::from(rec.t_s[0]);
        let last_dance = rec
            .phase
            .iter()
            .rposition(|&p| p == 1)
            .expect("the dance played");
        let planned = first + self.report.soft_start_s + self.trajectory_s;
        f64::from(rec.t_s[last_dance]) - planned
    }

    /// Goal steps past a joint's speed limit over the time between them (a tick of rounding
    /// allowed), and goals outside the limits, as `pamd eval --record` counts them.
    fn violations(&self) -> (usize, usize) {
        let rec = self.recording.read_back(&self.robot, RATE_HZ, "test");
        let report = check(&rec, &self.robot).expect("the recording matches the robot");
        (report.steps_too_fast, report.goals_outside_limits)
    }

    /// Every goal the servos received was accepted and inside the joint's limits.
    fn assert_goals_inside_limits(&mut self) {
        let sim = self.bus.transport_mut().bus();
        assert!(!sim.goals().is_empty());
        for record in sim.goals() {
            let joint = self
                .robot
                .joints
                .iter()
                .find(|j| j.id == record.id)
                .expect("a robot servo");
            let (lo, hi) = joint.tick_limits();
            assert!(
                record.accepted && lo <= record.goal && record.goal <= hi,
                "{}: {record:?} outside {lo:?}..{hi:?}",
                joint.name
            );
        }
    }

    /// Seconds from `at` to the end of the run (torque off is its last act).
    fn stopped_after_s(&mut self, at: Duration) -> f64 {
        self.bus
            .transport_mut()
            .now()
            .saturating_sub(at)
            .as_secs_f64()
    }

    /// Whether every servo (that still listens) has torque off.
    fn torque_off(&mut self) -> bool {
        let sim = self.bus.transport_mut().bus();
        sim.servos()
            .iter()
            .filter(|s| !s.faults.vanished)
            .all(|s| s.get(names::TORQUE_ENABLE) == Some(0))
    }
}

/// A bus that degrades but keeps working: the dance plays to the end on time.
fn assert_keeps_time(what: &str, mut run: Run) {
    let r = &run.report;
    assert_eq!(r.ended, EndReason::Finished, "{what}: {r:?}");
    let late = run.dance_end_error_s();
    eprintln!(
        "{what}: ended {late:+.3} s off plan, {} deadlines skipped, {} of {} reads missed a servo, {} replies lost, read every {} at the slowest",
        r.missed_deadlines, r.read_failures, r.reads, r.lost_replies, r.slowest_read_every
    );
    assert!(
        late.abs() <= 0.5,
        "{what}: the dance ended {late:+.2} s off its plan"
    );
    assert_eq!(
        run.violations(),
        (0, 0),
        "{what}: (goal steps too fast, goals outside the limits)"
    );
    run.assert_goals_inside_limits();
    assert!(run.torque_off(), "{what}: torque left on");
}

#[test]
fn a_healthy_bus_reads_every_tick_and_keeps_time() {
    let run = play(1, Duration::MAX, |_| {});
    let r = &run.report;
    assert_eq!(r.missed_deadlines, 0, "{r:?}");
    assert_eq!(r.read_failures, 0, "{r:?}");
    assert_eq!(r.slowest_read_every, 1, "{r:?}");
    assert_keeps_time("healthy", run);
}

#[test]
fn lost_replies_up_to_five_percent_cost_read_backs_not_time() {
    for rate in [0.01, 0.05] {
        for seed in [1, 2, 3] {
            let run = play(
                seed,
                Duration::ZERO,
                every_servo(move |f| f.drop_rate = rate),
            );
            assert!(run.report.lost_replies > 0, "no reply was lost at {rate}");
            assert_keeps_time(&format!("drop {rate} seed {seed}"), run);
        }
    }
}

#[test]
fn corrupted_replies_up_to_five_percent_cost_read_backs_not_time() {
    for seed in [1, 2] {
        let run = play(seed, Duration::ZERO, every_servo(|f| f.corrupt_rate = 0.05));
        assert!(run.report.lost_replies > 0);
        assert_keeps_time(&format!("corrupt 0.05 seed {seed}"), run);
    }
}

#[test]
fn late_replies_up_to_ten_milliseconds_cost_read_backs_not_time() {
    for ms in [3, 10] {
        let run = play(
            1,
            Duration::ZERO,
            every_servo(move |f| f.delay = Duration::from_millis(ms)),
        );
        if ms == 10 {
            // A read now lasts longer than a tick: it spaced out.
            assert!(run.report.slowest_read_every > 1, "{:?}", run.report);
        }
        assert_keeps_time(&format!("delay {ms} ms"), run);
    }
}

/// A fault at [`FAULT_AT`]: stopped, named, torque off within a second.
fn assert_stops_for(what: &str, mut run: Run, expect: impl Fn(&Fault) -> bool) -> String {
    let EndReason::Fault(fault) = &run.report.ended else {
        panic!("{what}: not a fault: {:?}", run.report);
    };
    assert!(expect(fault), "{what}: the wrong fault: {fault}");
    let message = fault.to_string();
    let after = run.stopped_after_s(FAULT_AT);
    eprintln!("{what}: torque off {after:.3} s after the fault: {message}");
    assert!(
        after <= 1.0,
        "{what}: torque off {after:.2} s after the fault"
    );
    assert!(run.torque_off(), "{what}: torque left on");
    run.assert_goals_inside_limits();
    assert_eq!(
        run.violations(),
        (0, 0),
        "{what}: (goal steps too fast, goals outside the limits)"
    );
    message
}

#[test]
fn thirty_percent_loss_is_a_bus_fault() {
    for seed in [1, 2, 3] {
        let run = play(seed, FAULT_AT, every_servo(|f| f.drop_rate = 0.3));
        assert_stops_for("drop 0.3", run, |f| {
            matches!(f, Fault::Lossy { .. } | Fault::Silent { .. })
        });
    }
}

#[test]
fn a_vanished_servo_is_named() {
    let run = play(1, FAULT_AT, one_servo(5, |f| f.vanished = true));
    let message = assert_stops_for("vanished", run, |f| {
        matches!(f, Fault::Silent { id: ServoId(5), .. })
    });
    assert!(message.contains("servo 5"), "{message}");
}

#[test]
fn an_overload_bit_is_named_with_its_cause() {
    let run = play(1, FAULT_AT, one_servo(5, |f| f.overload = true));
    let message = assert_stops_for("overload", run, |f| {
        matches!(f, Fault::Hardware { id: ServoId(5), .. })
    });
    assert!(message.contains("overload error"), "{message}");
}

#[test]
fn a_jammed_joint_is_a_tracking_fault() {
    // A jam shows only as the joint not following: no error bits.
    let mut run = play(1, FAULT_AT, one_servo(7, |f| f.stuck = true));
    // The fault is the held error, found tracking_for after it passed the limit.
    let found = run.report.fault_at_s.expect("a fault time");
    let EndReason::Fault(Fault::Tracking { id, error_deg, .. }) = run.report.ended.clone() else {
        panic!("not a tracking fault: {:?}", run.report);
    };
    assert_eq!(id, ServoId(7));
    assert!(error_deg > 15.0);
    let after = run.stopped_after_s(Duration::from_secs_f64(found));
    assert!(after <= 1.0, "torque off {after:.2} s after the fault");
    assert!(run.torque_off());
}

#[test]
fn a_lossy_bus_still_starts_and_a_silent_servo_is_named_before_anything_moves() {
    // Before: one sync read with three tries, which 5 % loss on 20 servos fails one time in four.
    for seed in 1..=8 {
        let run = play_on(
            seed,
            every_servo(|f| f.drop_rate = 0.05),
            Duration::MAX,
            |_| {},
        );
        assert!(run.is_ok(), "seed {seed}: {:?}", run.err());
    }
    let refused = play_on(
        1,
        one_servo(7, |f| f.vanished = true),
        Duration::MAX,
        |_| {},
    );
    match refused {
        Err(e @ PlayError::NoAnswer { .. }) => {
            let message = e.to_string();
            assert!(
                message.starts_with("servo 7 answered none of 10 reads"),
                "{message}"
            );
        }
        other => panic!(
            "not refused for the silent servo: {:?}",
            other.map(|r| r.report)
        ),
    }
}

#[test]
fn a_hot_servo_stops_the_dance_before_its_shutdown() {
    // The XM430's temperature limit is 80 °C; the loop stops 5 °C under it.
    let run = play(1, FAULT_AT, one_servo(9, |f| f.temperature_c = Some(76)));
    let message = assert_stops_for("hot", run, |f| {
        matches!(
            f,
            Fault::Hot {
                id: ServoId(9),
                celsius: 76,
                limit_c: 80,
                ..
            }
        )
    });
    assert!(message.contains("servo 9"), "{message}");
}

#[test]
fn a_sagging_supply_stops_the_dance() {
    // The XM430 cuts off under 9.5 V; the supply drops to 9.7 V.
    let run = play(1, FAULT_AT, every_servo(|f| f.voltage_dv = Some(97)));
    assert_stops_for("low voltage", run, |f| {
        matches!(f, Fault::LowVoltage { .. })
    });
    // A healthy 12 V never trips it (the other tests run at 12 V).
}
