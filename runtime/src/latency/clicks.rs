//! The click track of the latency procedure, and the clicks heard in the input: each
//! click's onset to the sample, where the input first rises well above its floor.

use std::f32::consts::TAU;

/// A click track: a short 2 kHz tick on every beat, after a second of silence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClickTrack {
    /// Clicks a minute.
    pub bpm: f64,
    /// Clicks in all.
    pub clicks: usize,
    /// Sample rate, Hz.
    pub rate_hz: u32,
}

impl Default for ClickTrack {
    /// 100 clicks a minute for 40 clicks (25 s): slow enough for a servo to turn between
    /// clicks, enough clicks for a median.
    fn default() -> Self {
        ClickTrack {
            bpm: 100.0,
            clicks: 40,
            rate_hz: 44_100,
        }
    }
}

/// Silence before the first click, seconds.
const LEAD_S: f64 = 1.0;

/// Length of one click, seconds.
const CLICK_S: f64 = 0.008;

impl ClickTrack {
    /// Seconds between clicks.
    pub fn period_s(&self) -> f64 {
        60.0 / self.bpm
    }

    /// When each click starts, seconds from the track's start.
    pub fn times(&self) -> Vec<f64> {
        (0..self.clicks)
            .map(|k| LEAD_S + k as f64 * self.period_s())
            .collect()
    }

    /// The track, mono, with a second of silence after the last click.
    pub fn render(&self) -> Vec<f32> {
        let rate = f64::from(self.rate_hz);
        let len = ((LEAD_S + self.clicks as f64 * self.period_s() + 1.0) * rate) as usize;
        let mut out = vec![0.0f32; len];
        let click = (CLICK_S * rate) as usize;
        for t in self.times() {
            let start = (t * rate).round() as usize;
            for (i, s) in out[start..].iter_mut().take(click).enumerate() {
                let x = i as f32 / rate as f32;
                let decay = (-x / 0.002).exp();
                *s = 0.8 * decay * (TAU * 2000.0 * x).sin().signum();
            }
        }
        out
    }
}

/// Clicks in a stream of samples: a click starts where a sample's magnitude passes both
/// an absolute level and 8 times the input's running RMS floor, at least 0.15 s after the
/// last click.
#[derive(Debug, Clone)]
pub struct ClickDetector {
    rate_hz: f64,
    /// Mean square of the input outside clicks (an exponential average).
    floor: f32,
    samples: u64,
    last_click: Option<u64>,
}

/// A click must reach this magnitude: -40 dBFS.
const MIN_LEVEL: f32 = 0.01;

/// Clicks at least this far apart, seconds.
const REFRACTORY_S: f64 = 0.15;

impl ClickDetector {
    /// A detector for samples at `rate_hz`.
    pub fn new(rate_hz: u32) -> Self {
        ClickDetector {
            rate_hz: f64::from(rate_hz),
            floor: 0.0,
            samples: 0,
            last_click: None,
        }
    }

    /// Takes `samples`; the start of each click they hold, seconds from the stream's start,
    /// goes onto `out`.
    pub fn push(&mut self, samples: &[f32], out: &mut Vec<f64>) {
        let refractory = (REFRACTORY_S * self.rate_hz) as u64;
        for &s in samples {
            let i = self.samples;
            self.samples += 1;
            let quiet = self.last_click.is_none_or(|c| i >= c + refractory);
            let level = s.abs();
            if quiet && level > MIN_LEVEL && level * level > 64.0 * self.floor {
                self.last_click = Some(i);
                out.push(i as f64 / self.rate_hz);
            } else if quiet {
                self.floor += (level * level - self.floor) * 1e-3;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_click_to_the_sample_over_noise() {
        let track = ClickTrack {
            rate_hz: 15_360,
            ..ClickTrack::default()
        };
        let mut samples = track.render();
        let mut x = 7u32;
        for s in &mut samples {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            *s += (x as f32 / u32::MAX as f32 - 0.5) * 0.01;
        }
        let mut detector = ClickDetector::new(track.rate_hz);
        let mut found = Vec::new();
        for chunk in samples.chunks(512) {
            detector.push(chunk, &mut found);
        }
        let want = track.times();
        assert_eq!(found.len(), want.len(), "{found:?}");
        for (f, w) in found.iter().zip(&want) {
            assert!((f - w).abs() < 2.0 / 15_360.0, "click at {f}, not {w}");
        }
    }
}
