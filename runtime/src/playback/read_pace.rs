//! How often the output loop reads positions back: every tick while reads are quick, less
//! often while they take longer than a tick (lost or late replies), so that a slow bus
//! costs read-backs, never the dance's timing.

use std::time::Duration;

/// Fewest read-backs a second, however slow the reads.
const MIN_READS_HZ: f64 = 8.0;

/// The read-back schedule.
#[derive(Debug, Clone, Copy)]
pub struct ReadPace {
    period: Duration,
    every: u32,
    max_every: u32,
    since: u32,
    slowest: u32,
}

impl ReadPace {
    /// Read every tick of a loop at `rate_hz` to start with.
    pub fn new(rate_hz: f64) -> Self {
        ReadPace {
            period: Duration::from_secs_f64(1.0 / rate_hz),
            every: 1,
            max_every: (rate_hz / MIN_READS_HZ).floor().max(1.0) as u32,
            since: 0,
            slowest: 1,
        }
    }

    /// Whether this tick reads back (call once per tick).
    pub fn due(&mut self) -> bool {
        self.since += 1;
        if self.since >= self.every {
            self.since = 0;
            true
        } else {
            false
        }
    }

    /// A read took `took`: read again after as many ticks as it lasted, so reading takes
    /// at most about half the loop's time.
    pub fn took(&mut self, took: Duration) {
        let ticks = took.as_secs_f64() / self.period.as_secs_f64();
        self.every = (ticks.ceil() as u32).clamp(1, self.max_every);
        self.slowest = self.slowest.max(self.every);
    }

    /// Ticks between read-backs now.
    pub fn every(&self) -> u32 {
        self.every
    }

    /// The longest gap between read-backs so far, ticks.
    pub fn slowest(&self) -> u32 {
        self.slowest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quick_reads_read_every_tick_and_slow_ones_space_out() {
        let mut pace = ReadPace::new(100.0);
        assert!((0..5).all(|_| pace.due()));
        pace.took(Duration::from_millis(33));
        assert_eq!(pace.every(), 4);
        let due: Vec<bool> = (0..8).map(|_| pace.due()).collect();
        assert_eq!(due, [false, false, false, true, false, false, false, true]);
        pace.took(Duration::from_millis(2));
        assert!(pace.due());
        assert_eq!(pace.slowest(), 4);
    }

    #[test]
    fn reads_never_fall_below_the_floor_rate() {
        let mut pace = ReadPace::new(100.0);
        pace.took(Duration::from_secs(5));
        assert_eq!(pace.every(), 12);
    }
}
