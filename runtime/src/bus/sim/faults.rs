//! Faults a simulated servo can be told to show: lost or damaged replies, late replies,
//! vanishing from the bus, an overload, a jammed horn, heat, a sagging supply.

use std::time::Duration;

/// Fault settings of one simulated servo.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults {
    /// Drop this many of the next replies (the instruction still executes).
    pub drop_next: u32,
    /// Probability of dropping any reply.
    pub drop_rate: f64,
    /// Corrupt the checksum of this many of the next replies.
    pub corrupt_next: u32,
    /// Probability of corrupting any reply's checksum.
    pub corrupt_rate: f64,
    /// Extra delay before each reply.
    pub delay: Duration,
    /// The servo is gone: it neither executes nor answers anything.
    pub vanished: bool,
    /// The servo reports an overload: error bits in every reply, torque off.
    pub overload: bool,
    /// The servo is jammed: it answers as usual but its horn does not move.
    pub stuck: bool,
    /// The servo reads this temperature, °C, instead of a cool one.
    pub temperature_c: Option<i32>,
    /// The servo reads this input voltage, 0.1 V, instead of its nominal one.
    pub voltage_dv: Option<i32>,
    /// The motor follows each goal this long after it was written: the output delay of a
    /// real setup (a buffering controller, a slow servo), for measuring latency.
    pub lag: Duration,
}

/// What to do with one reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum ReplyFate {
    Send,
    Drop,
    Corrupt,
}

impl Faults {
    pub(super) fn fate(&mut self, rng: &mut Rng) -> ReplyFate {
        if self.drop_next > 0 {
            self.drop_next -= 1;
            return ReplyFate::Drop;
        }
        if self.drop_rate > 0.0 && rng.chance(self.drop_rate) {
            return ReplyFate::Drop;
        }
        if self.corrupt_next > 0 {
            self.corrupt_next -= 1;
            return ReplyFate::Corrupt;
        }
        if self.corrupt_rate > 0.0 && rng.chance(self.corrupt_rate) {
            return ReplyFate::Corrupt;
        }
        ReplyFate::Send
    }
}

/// A small deterministic generator (xorshift64*), so fault runs repeat exactly.
#[derive(Debug, Clone)]
pub(super) struct Rng(u64);

impl Rng {
    pub(super) fn new(seed: u64) -> Self {
        Rng(seed.max(1))
    }

    fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    pub(super) fn chance(&mut self, p: f64) -> bool {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        unit < p
    }
}
