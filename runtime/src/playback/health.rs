//! What the output loop watches while it plays: servos that stop answering, a bus that
//! loses replies, error bits a servo reports, and joints that cannot follow their goals.
//! Each is a [`Fault`]: the loop stops the dance safely and the command exits non-zero.

use crate::bus::{Reading, ServoError, ServoId};
use std::fmt;
use std::time::Duration;

/// When the loop calls something a fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HealthLimits {
    /// A servo missing from this many reads in a row...
    pub silent_reads: u32,
    /// ...and for at least this long has stopped answering. Six reads keep a bus that loses
    /// one reply in twenty from tripping it (0.05⁶ per servo and read).
    pub silent_for: Duration,
    /// More than this fraction of the last [`HealthLimits::loss_window`] replies lost is a
    /// failing bus: a quarter, which a bus losing one reply in ten reaches by chance about
    /// once in 10⁷ windows (5.5 standard deviations), and one losing three in ten at once.
    pub max_loss: f64,
    /// Replies the loss fraction is taken over.
    pub loss_window: usize,
    /// A joint further than this from its goal, degrees...
    pub max_tracking_deg: f64,
    /// ...for this long cannot follow it (blocked, overloaded, a slipped horn).
    pub tracking_for: Duration,
}

impl Default for HealthLimits {
    fn default() -> Self {
        HealthLimits {
            silent_reads: 6,
            silent_for: Duration::from_millis(300),
            max_loss: 0.25,
            loss_window: 120,
            max_tracking_deg: 15.0,
            tracking_for: Duration::from_millis(500),
        }
    }
}

/// Why the loop stopped a dance.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// Goal writes kept failing: the bus is gone.
    Writes {
        /// Failures in a row.
        failures: u32,
        /// The last one.
        error: String,
    },
    /// A servo stopped answering.
    Silent {
        /// The servo.
        id: ServoId,
        /// Its joint.
        joint: String,
        /// Reads in a row it missed.
        reads: u32,
        /// Since its last answer, seconds.
        for_s: f64,
    },
    /// The bus lost too many replies.
    Lossy {
        /// Replies lost...
        lost: usize,
        /// ...of this many.
        of: usize,
    },
    /// A servo reported a hardware error.
    Hardware {
        /// The servo.
        id: ServoId,
        /// Its joint.
        joint: String,
        /// The error, named.
        what: String,
    },
    /// A servo came near its temperature shutdown.
    Hot {
        /// The servo.
        id: ServoId,
        /// Its joint.
        joint: String,
        /// What it read, °C.
        celsius: i32,
        /// Its limit, °C.
        limit_c: i32,
    },
    /// The supply sagged to the servos' cut-off.
    LowVoltage {
        /// The servo that read it.
        id: ServoId,
        /// Its joint.
        joint: String,
        /// What it read, volts.
        volts: f64,
        /// Its minimum input voltage, volts.
        cutoff_v: f64,
    },
    /// A joint stayed far from its goal.
    Tracking {
        /// The servo.
        id: ServoId,
        /// Its joint.
        joint: String,
        /// The error at the last read, degrees.
        error_deg: f64,
        /// How long it had been over the limit, seconds.
        for_s: f64,
    },
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::Writes { failures, error } => write!(
                f,
                "the bus took no goals: {failures} writes in a row failed (last: {error})"
            ),
            Fault::Silent {
                id,
                joint,
                reads,
                for_s,
            } => write!(
                f,
                "servo {id} ({joint}) stopped answering: no reply to {reads} reads in a row over {for_s:.2} s"
            ),
            Fault::Lossy { lost, of } => write!(
                f,
                "the bus lost {lost} of the last {of} replies ({:.0}%): check the wiring, the baud rate and the power",
                100.0 * *lost as f64 / (*of).max(1) as f64
            ),
            Fault::Hardware { id, joint, what } => {
                write!(f, "servo {id} ({joint}) reported a hardware error: {what}")
            }
            Fault::Hot {
                id,
                joint,
                celsius,
                limit_c,
            } => write!(
                f,
                "servo {id} ({joint}) is at {celsius} °C, near its {limit_c} °C shutdown: let it cool before dancing on"
            ),
            Fault::LowVoltage {
                id,
                joint,
                volts,
                cutoff_v,
            } => write!(
                f,
                "servo {id} ({joint}) reads {volts:.1} V, near its {cutoff_v:.1} V cut-off: charge or replace the battery"
            ),
            Fault::Tracking {
                id,
                joint,
                error_deg,
                for_s,
            } => write!(
                f,
                "servo {id} ({joint}) stayed {error_deg:.1}° from its goal for {for_s:.2} s (blocked, overloaded or slipping)"
            ),
        }
    }
}

/// The last replies, lost or not, in a fixed ring.
#[derive(Debug, Clone)]
struct LossWindow {
    ring: Vec<bool>,
    next: usize,
    filled: usize,
    lost: usize,
}

impl LossWindow {
    fn new(len: usize) -> Self {
        LossWindow {
            ring: vec![false; len.max(1)],
            next: 0,
            filled: 0,
            lost: 0,
        }
    }

    fn push(&mut self, lost: bool) {
        if self.filled == self.ring.len() {
            if self.ring[self.next] {
                self.lost -= 1;
            }
        } else {
            self.filled += 1;
        }
        self.ring[self.next] = lost;
        self.lost += usize::from(lost);
        self.next = (self.next + 1) % self.ring.len();
    }
}

/// The watcher: per-servo answer and tracking history, sized when built (no allocation
/// while it watches, except to describe a fault).
#[derive(Debug, Clone)]
pub struct Health {
    limits: HealthLimits,
    ids: Vec<ServoId>,
    joints: Vec<String>,
    last_answer: Vec<Duration>,
    missed: Vec<u32>,
    over_since: Vec<Option<Duration>>,
    window: LossWindow,
    lost_replies: u64,
}

impl Health {
    /// Watch servos `ids` (driving `joints`), every one of which answered at `now`.
    pub fn new(ids: &[ServoId], joints: &[String], limits: HealthLimits, now: Duration) -> Self {
        Health {
            limits,
            ids: ids.to_vec(),
            joints: joints.to_vec(),
            last_answer: vec![now; ids.len()],
            missed: vec![0; ids.len()],
            over_since: vec![None; ids.len()],
            window: LossWindow::new(limits.loss_window),
            lost_replies: 0,
        }
    }

    /// Replies lost so far.
    pub fn lost_replies(&self) -> u64 {
        self.lost_replies
    }

    /// Take servo `i`'s reading at `now`, with how far it was from its goal where it
    /// answered, degrees.
    pub fn observe(
        &mut self,
        i: usize,
        now: Duration,
        reading: &Reading,
        tracking_deg: Option<f64>,
    ) -> Result<(), Fault> {
        if let Some(e) = reading.error().filter(ServoError::is_hardware) {
            return Err(Fault::Hardware {
                id: self.ids[i],
                joint: self.joints[i].clone(),
                what: e.to_string(),
            });
        }
        let Some(error_deg) = tracking_deg.filter(|_| reading.ticks().is_some()) else {
            self.window.push(true);
            self.lost_replies += 1;
            self.missed[i] += 1;
            let silent = now.saturating_sub(self.last_answer[i]);
            if self.missed[i] >= self.limits.silent_reads && silent >= self.limits.silent_for {
                return Err(Fault::Silent {
                    id: self.ids[i],
                    joint: self.joints[i].clone(),
                    reads: self.missed[i],
                    for_s: silent.as_secs_f64(),
                });
            }
            return Ok(());
        };
        self.window.push(false);
        self.missed[i] = 0;
        self.last_answer[i] = now;
        if error_deg <= self.limits.max_tracking_deg {
            self.over_since[i] = None;
            return Ok(());
        }
        let since = *self.over_since[i].get_or_insert(now);
        let held = now.saturating_sub(since);
        if held >= self.limits.tracking_for {
            return Err(Fault::Tracking {
                id: self.ids[i],
                joint: self.joints[i].clone(),
                error_deg,
                for_s: held.as_secs_f64(),
            });
        }
        Ok(())
    }

    /// After a read: a fault if the bus has lost too many of its last replies.
    pub fn check_loss(&self) -> Result<(), Fault> {
        let w = &self.window;
        if w.filled == w.ring.len() && w.lost as f64 > self.limits.max_loss * w.filled as f64 {
            return Err(Fault::Lossy {
                lost: w.lost,
                of: w.filled,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bridge::dxl1::StatusBits;

    fn health() -> Health {
        Health::new(
            &[ServoId(1), ServoId(2)],
            &["a".into(), "b".into()],
            HealthLimits::default(),
            Duration::ZERO,
        )
    }

    fn at(ms: u64) -> Duration {
        Duration::from_millis(ms)
    }

    const HERE: Reading = Reading::Position {
        ticks: bridge::Ticks(0),
        error: None,
    };

    #[test]
    fn a_servo_is_silent_only_after_enough_reads_and_time() {
        let mut h = health();
        for k in 1..=5 {
            h.observe(0, at(100 * k), &Reading::Missing, None).unwrap();
        }
        // Six misses, but under 0.3 s since the last answer: not yet.
        let mut quick = health();
        for k in 1..=6 {
            quick
                .observe(0, at(10 * k), &Reading::Missing, None)
                .unwrap();
        }
        let fault = h.observe(0, at(600), &Reading::Missing, None).unwrap_err();
        assert!(matches!(
            fault,
            Fault::Silent {
                id: ServoId(1),
                reads: 6,
                ..
            }
        ));
        assert!(fault.to_string().contains("servo 1 (a) stopped answering"));
    }

    #[test]
    fn an_answer_resets_the_silence() {
        let mut h = health();
        for k in 1..=5 {
            h.observe(0, at(100 * k), &Reading::Missing, None).unwrap();
        }
        h.observe(0, at(550), &HERE, Some(0.0)).unwrap();
        h.observe(0, at(600), &Reading::Missing, None).unwrap();
    }

    #[test]
    fn the_loss_window_trips_past_its_fraction_once_full() {
        let mut h = health();
        for k in 0..120u64 {
            let lost = k % 3 == 0; // 33 %
            let r = if lost { Reading::Missing } else { HERE };
            let _ = h.observe((k % 2) as usize, at(k), &r, (!lost).then_some(0.0));
            if k < 119 {
                assert!(h.check_loss().is_ok(), "tripped before the window filled");
            }
        }
        assert_eq!(h.check_loss(), Err(Fault::Lossy { lost: 40, of: 120 }));
    }

    #[test]
    fn tracking_error_must_be_held() {
        let mut h = health();
        h.observe(1, at(0), &HERE, Some(20.0)).unwrap();
        h.observe(1, at(400), &HERE, Some(20.0)).unwrap();
        h.observe(1, at(450), &HERE, Some(5.0)).unwrap();
        h.observe(1, at(500), &HERE, Some(20.0)).unwrap();
        h.observe(1, at(900), &HERE, Some(20.0)).unwrap();
        let fault = h.observe(1, at(1000), &HERE, Some(21.5)).unwrap_err();
        assert!(
            fault.to_string().contains("servo 2 (b) stayed 21.5°"),
            "{fault}"
        );
    }

    #[test]
    fn hardware_bits_are_a_fault_at_once_and_other_bits_are_not() {
        let mut h = health();
        let range = Reading::Position {
            ticks: bridge::Ticks(0),
            error: Some(ServoError::Dxl1(StatusBits(StatusBits::RANGE))),
        };
        h.observe(0, at(0), &range, Some(0.0)).unwrap();
        let overload = Reading::Position {
            ticks: bridge::Ticks(0),
            error: Some(ServoError::Dxl1(StatusBits(StatusBits::OVERLOAD))),
        };
        let fault = h.observe(0, at(10), &overload, Some(0.0)).unwrap_err();
        assert!(fault.to_string().contains("overload"), "{fault}");
    }
}
