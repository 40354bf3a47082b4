//! The host's clock as the MCU sees it. Every timestamped host message gives one sample of
//! device time minus host time, plus however long the message took to arrive. The smallest
//! sample over the last one to two blocks is the offset: it follows the two crystals'
//! drift (a 50 ppm difference is 3 ms a minute, the whole jitter margin in ten) while a
//! message that arrived late cannot pull it.

use crate::clock::Micros;

/// Samples per block: 0.64 s of keyframes at 100 Hz, over which drift moves the offset by
/// a fraction of a millisecond even at 200 ppm.
const BLOCK: u32 = 64;

/// Device-minus-host offset tracker.
#[derive(Debug, Clone, Copy, Default)]
pub struct HostClock {
    current: Option<i64>,
    previous: Option<i64>,
    count: u32,
}

impl HostClock {
    /// No samples yet.
    pub const fn new() -> Self {
        HostClock {
            current: None,
            previous: None,
            count: 0,
        }
    }

    /// Forget the offset (a new run starts from its first keyframe).
    pub fn reset(&mut self) {
        *self = HostClock::new();
    }

    /// A message stamped `host_us` (host time) arrived at device time `arrived`.
    pub fn observe(&mut self, arrived: Micros, host_us: u64) {
        let offset = arrived.0 as i64 - host_us as i64;
        self.current = Some(self.current.map_or(offset, |c| c.min(offset)));
        self.count += 1;
        if self.count >= BLOCK {
            self.previous = self.current.take();
            self.count = 0;
        }
    }

    /// Device time minus host time, µs, once a message has been seen.
    pub fn offset_us(&self) -> Option<i64> {
        match (self.current, self.previous) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_offset_follows_drift_and_ignores_late_messages() {
        let mut clock = HostClock::new();
        assert_eq!(clock.offset_us(), None);
        // Device 200 ppm fast, 1000 µs ahead at the start, messages 10 ms apart arriving
        // 100 µs after they were stamped, every seventh (the first among them) 5 ms late.
        let mut worst = 0i64;
        for k in 0..360_000u64 {
            let host = k * 10_000;
            let true_offset = 1000 + (host as f64 * 200e-6) as i64;
            let delay = if k % 7 == 0 { 5_000 } else { 100 };
            let arrived = Micros((host as i64 + true_offset + delay) as u64);
            clock.observe(arrived, host);
            // From the second message on, a late one is outvoted.
            if k > 0 {
                let error = clock.offset_us().unwrap() - (true_offset + 100);
                worst = worst.max(error.abs());
            }
        }
        // Behind by at most two blocks of drift: 128 × 10 ms × 200 ppm = 256 µs.
        assert!(worst <= 260, "offset off by {worst} µs");
    }

    #[test]
    fn a_slow_device_is_followed_at_once() {
        let mut clock = HostClock::new();
        clock.observe(Micros(10_000), 0);
        clock.observe(Micros(19_990), 10_000);
        assert_eq!(clock.offset_us(), Some(9_990));
    }
}
