//! The fixed-rate output loop: soft start, dance, ease to rest, torque off.
//!
//! Every tick: wait for the deadline, sample the trajectory at that time, pass each joint
//! through its rate limiter, convert to ticks inside the joint's limits, sync-write, and
//! read positions back when [`ReadPace`] says so. The loop keeps the clock: a tick that
//! ran long skips the deadlines it missed rather than playing them late, so a slow bus
//! costs goal updates and read-backs, never the dance's timing. [`Health`] turns lost
//! servos, a lossy bus, hardware error bits and joints that cannot follow into a
//! [`Fault`]: the dance eases to rest within [`FAULT_EASE`] and torque goes off.
//! Nothing in a tick allocates or locks: buffers are sized when the player is built.

use super::health::{Fault, Health, HealthLimits};
use super::loop_clock::LoopClock;
use super::read_pace::ReadPace;
pub use super::record::Phase;
use super::record::Recording;
use super::stats::{Samples, Summary, micros};
use super::targets::{Target, Targets};
use super::vitals::{Vitals, read_vitals};
use crate::bus::registers::describe_hardware;
use crate::bus::{BusError, Goal, Reading, ServoBus, ServoId, Ticks};
use crate::robot::Robot;
use crate::robot::limits::RateLimiter;
use crate::units::Radians;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// How the loop runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlayConfig {
    /// Output rate, ticks per second.
    pub rate_hz: f64,
    /// Read present positions back every tick (tracking error, recording).
    pub read_back: bool,
    /// Consecutive failed writes that count as a lost bus.
    pub max_write_failures: u32,
    /// What counts as a fault while the servos move.
    pub health: HealthLimits,
    /// Turn torque off after easing to rest at the end (always done after a stop or fault).
    pub torque_off_at_end: bool,
    /// Run the loop's thread under `SCHED_FIFO` on the wall clock
    /// ([`super::realtime::RealTime`]); off by default, as it needs privileges.
    pub realtime: bool,
}

impl Default for PlayConfig {
    fn default() -> Self {
        PlayConfig {
            rate_hz: 100.0,
            read_back: true,
            max_write_failures: 10,
            health: HealthLimits::default(),
            torque_off_at_end: true,
            realtime: false,
        }
    }
}

/// Why playback ended.
#[derive(Debug, Clone, PartialEq)]
pub enum EndReason {
    /// The whole trajectory was played.
    Finished,
    /// The stop flag was raised (Ctrl-C).
    Stopped,
    /// A fault stopped it: the bus, or a servo that failed.
    Fault(Fault),
}

impl std::fmt::Display for EndReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EndReason::Finished => f.write_str("played to the end"),
            EndReason::Stopped => f.write_str("stopped by signal"),
            EndReason::Fault(fault) => fault.fmt(f),
        }
    }
}

/// What a playback did.
#[derive(Debug, Clone, PartialEq)]
pub struct PlayReport {
    /// Why it ended.
    pub ended: EndReason,
    /// Ticks run, all phases.
    pub ticks: u64,
    /// Loop time from torque on to the end, seconds.
    pub elapsed_s: f64,
    /// Seconds of soft start before the dance.
    pub soft_start_s: f64,
    /// How late each tick woke after its deadline, µs.
    pub wake_late_us: Summary,
    /// Bus time per tick (write and read back), µs.
    pub bus_us: Summary,
    /// |present − goal| over all joints during the dance, degrees: the position read right
    /// after each write against the goal just sent, so it includes the servos' lag.
    pub tracking_deg: Summary,
    /// Ticks whose bus work overran the period.
    pub overruns: u64,
    /// Deadlines skipped because the tick before ran past them.
    pub missed_deadlines: u64,
    /// Ticks that read positions back.
    pub reads: u64,
    /// Reads some servo did not answer.
    pub read_failures: u64,
    /// Servo replies missing from those reads.
    pub lost_replies: u64,
    /// The longest gap between read-backs, ticks (1: every tick).
    pub slowest_read_every: u32,
    /// Loop time the fault was found, seconds since the loop started.
    pub fault_at_s: Option<f64>,
    /// Failed goal writes.
    pub write_failures: u64,
    /// Dance ticks with no new targets (generation late), held at the last ones.
    pub late_ticks: u64,
}

/// Playback could not start.
#[derive(Debug, thiserror::Error)]
pub enum PlayError {
    /// The servos could not be read or switched on; nothing was moved.
    #[error("{what}")]
    Bus {
        /// What was being done.
        what: &'static str,
        /// The bus error.
        source: BusError,
    },
    /// Servos did not answer any of the reads of where they are; nothing was moved.
    #[error(
        "servo{} {} answered none of {reads} reads of the present position; nothing was moved (check ids, baud rate, protocol, wiring and power)",
        if ids.len() == 1 { "" } else { "s" },
        ids.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
    )]
    NoAnswer {
        /// The silent servos.
        ids: Vec<ServoId>,
        /// Reads tried.
        reads: u32,
    },
    /// The trajectory does not match the robot.
    #[error("trajectory has joints {got:?}, robot {robot} has {expected:?}")]
    JointMismatch {
        /// Robot name.
        robot: String,
        /// The robot's joints.
        expected: Vec<String>,
        /// The trajectory's joints.
        got: Vec<String>,
    },
    /// The configuration is unusable.
    #[error("invalid playback configuration: {0}")]
    Config(String),
}

/// What the caller hands the loop besides the trajectory: the stop flag, an optional
/// recording, and a hook run just before the first dance tick (to start the music).
pub struct Hooks<'a> {
    /// Raised (e.g. by Ctrl-C) to stop: the loop eases to rest and turns torque off.
    pub stop: &'a AtomicBool,
    /// Where to record every tick.
    pub record: Option<&'a mut Recording>,
    /// Runs once, just before the first dance tick.
    pub on_dance_start: Option<&'a mut dyn FnMut()>,
}

impl std::fmt::Debug for Hooks<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hooks")
            .field("stop", &self.stop)
            .field("recording", &self.record.is_some())
            .finish()
    }
}

impl<'a> Hooks<'a> {
    /// Only a stop flag: no recording, nothing at the dance's start.
    pub fn stop_only(stop: &'a AtomicBool) -> Self {
        Hooks {
            stop,
            record: None,
            on_dance_start: None,
        }
    }
}

/// Live counters of a running loop, for a status line on another thread (lock-free).
#[derive(Debug, Default)]
pub struct LoopProgress {
    /// Ticks run.
    pub ticks: AtomicU64,
    /// How late the last tick woke, µs.
    pub last_late_us: AtomicU64,
    /// The latest wake-up so far, µs.
    pub max_late_us: AtomicU64,
    /// Dance ticks held because no new targets had come.
    pub held_ticks: AtomicU64,
    /// Deadlines skipped because a tick ran past them.
    pub missed_deadlines: AtomicU64,
    /// Ticks between read-backs now (1 on a healthy bus).
    pub read_every: AtomicU64,
    /// Servo replies lost so far.
    pub lost_replies: AtomicU64,
}

/// Longest ease to rest after a fault: the fault must end in torque off within a second
/// of being found, eased as far as the joints' limits allow in that time.
pub const FAULT_EASE: Duration = Duration::from_millis(400);

/// Reads of where the servos are before giving up on a silent one.
const START_READS: u32 = 10;

/// Longest time one rate-limiter step spans: after a stall the joints move on at their
/// limits from where they were rather than jump.
const MAX_STEP: Duration = Duration::from_millis(50);

/// Minimum-jerk blend from 0 to 1 over `s` in [0, 1].
fn min_jerk(s: f64) -> f32 {
    let s = s.clamp(0.0, 1.0);
    (s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)) as f32
}

/// A minimum-jerk move between two poses over a fixed time: the soft start and the ease
/// to rest. Gives its last pose once more at or after the end, then ends.
#[derive(Debug, Clone)]
struct Ease {
    from: Vec<f32>,
    to: Vec<f32>,
    seconds: f64,
    done: bool,
}

impl Ease {
    fn new(from: &[f32], to: &[f32], duration: Duration) -> Self {
        Ease {
            from: from.to_vec(),
            to: to.to_vec(),
            seconds: duration.as_secs_f64(),
            done: false,
        }
    }

    fn at(&mut self, t: f64, out: &mut [f32]) -> Target {
        if self.done {
            return Target::Ended;
        }
        self.done = t >= self.seconds;
        let s = min_jerk(t / self.seconds.max(1e-9));
        for ((o, a), b) in out.iter_mut().zip(&self.from).zip(&self.to) {
            *o = a + s * (b - a);
        }
        Target::Ready
    }
}

/// What a tick is handed besides the player: the bus, its clock and the run's settings.
struct Io<'a, B, C> {
    bus: &'a mut B,
    clock: &'a mut C,
    config: &'a PlayConfig,
    stop: &'a AtomicBool,
    record: Option<&'a mut Recording>,
}

/// The output loop for one robot; holds every buffer a tick needs.
#[derive(Debug)]
pub struct Player<'r> {
    robot: &'r Robot,
    ids: Vec<ServoId>,
    limiters: Vec<RateLimiter>,
    goals: Vec<Goal>,
    present: Vec<Ticks>,
    readings: Vec<Reading>,
    targets: Vec<f32>,
    rest: Vec<f32>,
    safe: Vec<f32>,
    tick: u64,
    period: Duration,
    /// Deadline of the last tick.
    next: Duration,
    /// When the last tick wrote its goals.
    last_write: Duration,
    /// Whether reads and faults are watched (not while easing out of a fault).
    watching: bool,
    pace: ReadPace,
    health: Option<Health>,
    vitals: Option<Vitals>,
    progress: Arc<LoopProgress>,
    write_failures_in_row: u32,
    wake: Samples,
    bus_time: Samples,
    tracking: Samples,
    report: PlayReport,
}

impl<'r> Player<'r> {
    /// A player for `robot`, with statistics room for `expected_ticks`.
    pub fn new(robot: &'r Robot, expected_ticks: usize) -> Self {
        let n = robot.joints.len();
        Player {
            robot,
            ids: robot.joints.iter().map(|j| j.id).collect(),
            limiters: robot
                .joints
                .iter()
                .map(|j| j.rate_limiter(Radians(0.0)))
                .collect(),
            goals: robot
                .joints
                .iter()
                .map(|j| Goal {
                    id: j.id,
                    position: Ticks(0),
                })
                .collect(),
            present: vec![Ticks(0); n],
            readings: vec![Reading::Missing; n],
            targets: vec![0.0; n],
            rest: robot.joints.iter().map(|j| j.rest.to_radians().0).collect(),
            safe: robot.joints.iter().map(|j| j.safe.to_radians().0).collect(),
            tick: 0,
            period: Duration::from_millis(10),
            next: Duration::ZERO,
            last_write: Duration::ZERO,
            watching: true,
            pace: ReadPace::new(100.0),
            health: None,
            vitals: None,
            progress: Arc::new(LoopProgress::default()),
            write_failures_in_row: 0,
            wake: Samples::with_capacity(expected_ticks),
            bus_time: Samples::with_capacity(expected_ticks),
            tracking: Samples::with_capacity(expected_ticks * n),
            report: PlayReport {
                ended: EndReason::Finished,
                ticks: 0,
                elapsed_s: 0.0,
                soft_start_s: 0.0,
                wake_late_us: Summary::default(),
                bus_us: Summary::default(),
                tracking_deg: Summary::default(),
                overruns: 0,
                missed_deadlines: 0,
                reads: 0,
                read_failures: 0,
                lost_replies: 0,
                slowest_read_every: 1,
                fault_at_s: None,
                write_failures: 0,
                late_ticks: 0,
            },
        }
    }

    /// A handle on the loop's live counters (take it before [`Player::run`]).
    pub fn progress(&self) -> Arc<LoopProgress> {
        Arc::clone(&self.progress)
    }

    /// Play `trajectory` on `bus` from the servos' present positions, then ease to rest.
    /// Returns once torque is off (or held, if configured), whatever happened on the way.
    pub fn run<B: ServoBus, C: LoopClock<B>>(
        mut self,
        bus: &mut B,
        clock: &mut C,
        trajectory: &mut dyn Targets,
        config: &PlayConfig,
        hooks: Hooks<'_>,
    ) -> Result<PlayReport, PlayError> {
        let Hooks {
            stop,
            record,
            on_dance_start,
        } = hooks;
        if !(config.rate_hz >= 1.0 && config.rate_hz <= 2000.0) {
            return Err(PlayError::Config(format!(
                "rate {} Hz is outside 1..=2000",
                config.rate_hz
            )));
        }
        let names: Vec<String> = self.robot.joints.iter().map(|j| j.name.clone()).collect();
        if trajectory.joints() != names.as_slice() {
            return Err(PlayError::JointMismatch {
                robot: self.robot.name.clone(),
                expected: names,
                got: trajectory.joints().to_vec(),
            });
        }
        self.period = Duration::from_secs_f64(1.0 / config.rate_hz);
        self.pace = ReadPace::new(config.rate_hz);

        // Start from where the servos are: hold them there, then switch torque on.
        self.read_start(bus)?;
        let mut here = vec![0.0; self.ids.len()];
        for (i, joint) in self.robot.joints.iter().enumerate() {
            let (min, max) = joint.limits_radians();
            here[i] = joint.from_ticks(self.present[i]).0.clamp(min, max);
            self.limiters[i] = joint.rate_limiter(Radians(here[i]));
            self.goals[i].position = joint.to_ticks(Radians(here[i]));
        }
        let models: Vec<_> = self.robot.joints.iter().map(|j| (j.id, j.model)).collect();
        self.vitals = Some(Vitals::new(bus, &models, Duration::ZERO));
        bus.write_goals(&self.goals)
            .map_err(|source| PlayError::Bus {
                what: "holding present positions",
                source,
            })?;
        bus.set_torque(&self.ids, true)
            .map_err(|source| PlayError::Bus {
                what: "switching torque on",
                source,
            })?;

        let start = clock.now(bus);
        self.next = start;
        self.last_write = start;
        self.health = Some(Health::new(&self.ids, &names, config.health, start));
        let mut io = Io {
            bus,
            clock,
            config,
            stop,
            record,
        };

        let mut first = vec![0.0; self.targets.len()];
        if !trajectory.first(&mut first) {
            first.clone_from(&self.safe);
        }
        let soft = self.ease_duration(&here, &first);
        self.report.soft_start_s = soft.as_secs_f64();
        let mut ease = Ease::new(&here, &first, soft);
        let mut ended = self.phase(&mut io, Phase::SoftStart, self.next, &mut |t, out| {
            ease.at(t, out)
        });
        if ended.is_none() {
            if let Some(f) = on_dance_start {
                f();
            }
            let origin = self.next + self.period;
            ended = self.phase(&mut io, Phase::Dance, origin, &mut |t, out| {
                trajectory.at(t, out)
            });
        }
        let mut ended = ended.unwrap_or(EndReason::Finished);
        if matches!(ended, EndReason::Fault(_)) {
            self.report.fault_at_s = Some(self.next.saturating_sub(start).as_secs_f64());
        }

        // Ease to rest from wherever the limiters are (briefly after a fault), then torque
        // off; a fault found on the way cuts the ease short.
        let rest = std::mem::take(&mut self.rest);
        loop {
            if matches!(ended, EndReason::Fault(Fault::Writes { .. })) {
                break;
            }
            let faulted = matches!(ended, EndReason::Fault(_));
            self.watching = !faulted;
            let from: Vec<f32> = self.limiters.iter().map(RateLimiter::position).collect();
            let mut duration = self.ease_duration(&from, &rest);
            if faulted {
                duration = duration.min(FAULT_EASE);
            }
            let mut ease = Ease::new(&from, &rest, duration);
            match self.phase(&mut io, Phase::ToRest, self.next, &mut |t, out| {
                ease.at(t, out)
            }) {
                Some(EndReason::Fault(fault)) if !faulted => {
                    self.report.fault_at_s = Some(self.next.saturating_sub(start).as_secs_f64());
                    ended = EndReason::Fault(fault);
                }
                _ => break,
            }
        }
        if config.torque_off_at_end || ended != EndReason::Finished {
            // Best effort: on a dead bus there is nothing more to do than say so.
            let _ = io.bus.set_torque(&self.ids, false);
        }

        self.report.ended = ended;
        self.report.ticks = self.tick;
        self.report.elapsed_s = io.clock.now(io.bus).saturating_sub(start).as_secs_f64();
        self.report.slowest_read_every = self.pace.slowest();
        self.report.lost_replies = self.health.as_ref().map_or(0, Health::lost_replies);
        self.report.wake_late_us = self.wake.summary();
        self.report.bus_us = self.bus_time.summary();
        self.report.tracking_deg = self.tracking.summary();
        Ok(self.report)
    }

    /// Where every servo is before anything moves: reads until each has answered once, so
    /// a lossy bus still starts (one sync read of 20 servos at 5 % loss fails two times in three).
    fn read_start<B: ServoBus>(&mut self, bus: &mut B) -> Result<(), PlayError> {
        let mut known = vec![false; self.ids.len()];
        for _ in 0..START_READS {
            bus.read_each(&self.ids, &mut self.readings)
                .map_err(|source| PlayError::Bus {
                    what: "reading present positions",
                    source,
                })?;
            for ((reading, present), known) in
                self.readings.iter().zip(&mut self.present).zip(&mut known)
            {
                if let Some(ticks) = reading.ticks() {
                    *present = ticks;
                    *known = true;
                }
            }
            if known.iter().all(|&k| k) {
                return Ok(());
            }
        }
        Err(PlayError::NoAnswer {
            ids: self
                .ids
                .iter()
                .zip(&known)
                .filter(|&(_, &k)| !k)
                .map(|(&id, _)| id)
                .collect(),
            reads: START_READS,
        })
    }

    /// Run ticks of `phase` until `source` ends it, a stop is asked for (not while easing
    /// to rest) or a fault is found. `source` gets the time since `origin`, the deadline
    /// the phase's time counts from. `None` when the phase ran to its end.
    fn phase<B: ServoBus, C: LoopClock<B>>(
        &mut self,
        io: &mut Io<'_, B, C>,
        phase: Phase,
        origin: Duration,
        source: &mut dyn FnMut(f64, &mut [f32]) -> Target,
    ) -> Option<EndReason> {
        loop {
            if phase != Phase::ToRest && io.stop.load(Ordering::Relaxed) {
                return Some(EndReason::Stopped);
            }
            let now = io.clock.now(io.bus);
            self.schedule_next(now);
            let t = self.next.saturating_sub(origin).as_secs_f64();
            match source(t, &mut self.targets) {
                Target::Ready => {}
                // Hold: the limiters keep easing toward the last targets.
                Target::Late => {
                    self.report.late_ticks += 1;
                    self.progress.held_ticks.fetch_add(1, Ordering::Relaxed);
                }
                Target::Ended => return None,
            }
            if let Err(fault) = self.tick(io, phase) {
                return Some(EndReason::Fault(fault));
            }
        }
    }

    /// Move to the next deadline; if the last tick ran past whole periods, skip the
    /// deadlines it missed (the dance keeps the clock instead of playing them late).
    fn schedule_next(&mut self, now: Duration) {
        self.next += self.period;
        if now >= self.next + self.period {
            let behind = (now - self.next).as_nanos() / self.period.as_nanos().max(1);
            let skipped = u32::try_from(behind).unwrap_or(u32::MAX);
            self.next += self.period * skipped;
            self.report.missed_deadlines += u64::from(skipped);
            self.progress
                .missed_deadlines
                .fetch_add(u64::from(skipped), Ordering::Relaxed);
        }
    }

    /// Time to move from `from` to `to` at a quarter of each joint's speed limit with a
    /// minimum-jerk profile (peak speed 1.875 × mean), at least one second.
    fn ease_duration(&self, from: &[f32], to: &[f32]) -> Duration {
        let mut seconds = 1.0f64;
        for ((a, b), joint) in from.iter().zip(to).zip(&self.robot.joints) {
            let v = f64::from(joint.max_velocity.to_radians_per_second().0).max(1e-3);
            seconds = seconds.max(1.875 * f64::from((b - a).abs()) / (0.25 * v));
        }
        Duration::from_secs_f64(seconds.min(10.0))
    }

    fn tick<B: ServoBus, C: LoopClock<B>>(
        &mut self,
        io: &mut Io<'_, B, C>,
        phase: Phase,
    ) -> Result<(), Fault> {
        io.clock.wait_until(io.bus, self.next);
        let woke = io.clock.now(io.bus);
        let late = micros(woke.saturating_sub(self.next));
        self.wake.push(late);
        self.tick += 1;
        self.progress.ticks.store(self.tick, Ordering::Relaxed);
        self.progress
            .last_late_us
            .store(late as u64, Ordering::Relaxed);
        self.progress
            .max_late_us
            .fetch_max(late as u64, Ordering::Relaxed);

        // Each joint moves at most its limits over the time since the last write.
        let dt = woke
            .saturating_sub(self.last_write)
            .clamp(Duration::from_micros(100), MAX_STEP)
            .as_secs_f32();
        self.last_write = woke;
        for (i, joint) in self.robot.joints.iter().enumerate() {
            let angle = self.limiters[i].step(self.targets[i], dt);
            self.goals[i].position = joint.to_ticks(Radians(angle));
        }
        match io.bus.write_goals(&self.goals) {
            Ok(()) => self.write_failures_in_row = 0,
            Err(e) => {
                self.report.write_failures += 1;
                self.write_failures_in_row += 1;
                if self.write_failures_in_row >= io.config.max_write_failures {
                    return Err(Fault::Writes {
                        failures: self.write_failures_in_row,
                        error: e.to_string(),
                    });
                }
            }
        }

        let read = io.config.read_back && self.watching && self.pace.due();
        let mut result = Ok(());
        if read {
            let asked = io.clock.now(io.bus);
            if io.bus.read_each(&self.ids, &mut self.readings).is_err() {
                // The transport failed: every servo missed this read.
                self.readings.fill(Reading::Missing);
            }
            let answered = io.clock.now(io.bus);
            self.pace.took(answered.saturating_sub(asked));
            self.progress
                .read_every
                .store(u64::from(self.pace.every()), Ordering::Relaxed);
            result = self.watch(io.bus, answered, phase);
        } else {
            self.readings.fill(Reading::Missing);
        }

        // On a slow bus, only on ticks that did not read positions back.
        if result.is_ok() && self.watching && (!read || self.pace.every() == 1) {
            result = self.check_vitals(io);
        }

        let spent = io.clock.now(io.bus).saturating_sub(woke);
        self.bus_time.push(micros(spent));
        if spent > self.period {
            self.report.overruns += 1;
        }
        if let Some(rec) = io.record.as_deref_mut() {
            rec.push(woke, phase, &self.goals, &self.readings);
        }
        result
    }

    /// Read the next servo's temperature and voltage when its turn has come.
    fn check_vitals<B: ServoBus, C: LoopClock<B>>(
        &mut self,
        io: &mut Io<'_, B, C>,
    ) -> Result<(), Fault> {
        let now = io.clock.now(io.bus);
        let Some(vitals) = self.vitals.as_mut() else {
            return Ok(());
        };
        let Some(i) = vitals.due(now, self.pace.every() > 1) else {
            return Ok(());
        };
        let joint = &self.robot.joints[i];
        let (celsius, decivolts) = read_vitals(io.bus, joint.id, joint.model);
        if celsius.is_none() && decivolts.is_none() {
            vitals.unanswered(io.clock.now(io.bus));
        }
        vitals.observe(i, joint.id, &joint.name, celsius, decivolts)
    }

    /// Check this tick's readings: tracking statistics, then every fault rule.
    fn watch<B: ServoBus>(
        &mut self,
        bus: &mut B,
        now: Duration,
        phase: Phase,
    ) -> Result<(), Fault> {
        let Some(health) = self.health.as_mut() else {
            return Ok(());
        };
        self.report.reads += 1;
        let mut missing = false;
        for (i, joint) in self.robot.joints.iter().enumerate() {
            let reading = self.readings[i];
            let tracking = reading.ticks().map(|p| {
                let deg_per_tick = 360.0 / f64::from(joint.model.position.ticks_per_rev());
                f64::from((self.goals[i].position.0 - p.0).abs()) * deg_per_tick
            });
            missing |= tracking.is_none();
            if let (Some(deg), Phase::Dance) = (tracking, phase) {
                self.tracking.push(deg);
            }
            if let Err(fault) = health.observe(i, now, &reading, tracking) {
                return Err(match (fault, reading.error()) {
                    (
                        Fault::Hardware {
                            id, joint: name, ..
                        },
                        Some(error),
                    ) => Fault::Hardware {
                        id,
                        joint: name,
                        what: describe_hardware(bus, id, joint.model, error),
                    },
                    (fault, _) => fault,
                });
            }
        }
        if missing {
            self.report.read_failures += 1;
        }
        self.progress
            .lost_replies
            .store(health.lost_replies(), Ordering::Relaxed);
        health.check_loss()
    }
}
