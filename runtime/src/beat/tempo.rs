//! Causal tempo estimation over the recent onset envelope.
//!
//! The last [`TempoConfig::window_frames`] of the envelope, less their mean, are
//! autocorrelated; each candidate tempo is scored by a comb over the first four multiples
//! of its period (so a period whose multiples also recur beats one that only matches
//! once; Davies & Plumbley 2007 use the same shift-invariant comb), weighted by a
//! log-normal prior around 120 BPM (Moelants 2002: preferred tempi cluster there), and
//! the estimate prefers staying near the current tempo unless another is clearly better.
//!
//! The comb cannot tell a tempo from its half when every other beat is accented (ska's
//! off-beat skank over a kick on every beat reads as half tempo in the full band). The
//! octave check looks at the kick/bass band instead: where its autocorrelation at half the
//! chosen period is about as high as at one or two periods, the low instruments play an
//! even pulse twice as fast, and that pulse is the beat (a kick on every beat; Goto 2001
//! takes the bass drum as the beat's evidence too). Its constants were checked by a sweep
//! over tests/python/beat_eval.py's files (ratio 0.7-0.8, smoothing 0.01-0.05 alike);
//! without the smoothing, single windows of the 72 BPM ballad double.

use super::units::Bpm;

/// Tempo search settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TempoConfig {
    /// Slowest tempo considered.
    pub min_bpm: f64,
    /// Fastest tempo considered.
    pub max_bpm: f64,
    /// Centre of the log-normal prior.
    pub prior_bpm: f64,
    /// Standard deviation of the prior, in octaves.
    pub prior_octaves: f64,
    /// Envelope frames autocorrelated.
    pub window_frames: usize,
    /// Bonus factor for candidates within 4% of the current tempo.
    pub stickiness: f64,
    /// The tempo is doubled when the kick band's autocorrelation at half the period reaches
    /// this share of the larger of its values at one and two periods: an even pulse at the
    /// faster rate (0.8: "about as high", allowing the second beat of a pair to be softer).
    pub double_ratio: f64,
    /// ...and is at least this (normalised, 0 to 1): the fast pulse must clearly recur.
    pub double_min_acf: f64,
    /// Weight of each new kick-band autocorrelation in its running mean: 0.02 at one
    /// estimate every 3 frames averages over ~150 frames (5 s), so one fill or break
    /// cannot flip the octave.
    pub low_acf_smoothing: f64,
}

impl Default for TempoConfig {
    fn default() -> Self {
        Self {
            min_bpm: 60.0,
            max_bpm: 200.0,
            prior_bpm: 120.0,
            prior_octaves: 1.0,
            window_frames: 256,
            stickiness: 0.15,
            double_ratio: 0.8,
            double_min_acf: 0.3,
            low_acf_smoothing: 0.02,
        }
    }
}

/// One tempo estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TempoEstimate {
    /// The tempo.
    pub bpm: Bpm,
    /// Its beat period in frames (fractional).
    pub period_frames: f64,
    /// The normalised comb strength, 0 (no periodicity) to 1.
    pub strength: f64,
}

/// Scores candidate tempi on an envelope window.
#[derive(Debug, Clone)]
pub struct TempoEstimator {
    config: TempoConfig,
    frame_rate: f64,
    acf: Vec<f64>,
    centred: Vec<f64>,
    /// The kick band's latest autocorrelation, then its running mean.
    low_acf: Vec<f64>,
    low_mean: Vec<f64>,
}

/// The normalised autocorrelation of `x` less its mean at lags `0..=max_lag` into `out`
/// (all zeros for a flat `x`), using `centred` as scratch.
fn autocorrelate(x: &[f32], max_lag: usize, centred: &mut Vec<f64>, out: &mut Vec<f64>) {
    let n = x.len();
    out.clear();
    if n == 0 {
        return;
    }
    let mean = x.iter().map(|&e| e as f64).sum::<f64>() / n as f64;
    centred.clear();
    centred.extend(x.iter().map(|&e| e as f64 - mean));
    for lag in 0..=max_lag.min(n - 1) {
        let s: f64 = (0..n - lag).map(|i| centred[i] * centred[i + lag]).sum();
        out.push(s / (n - lag) as f64);
    }
    let zero = out[0];
    for a in out.iter_mut() {
        *a = if zero > 1e-12 { *a / zero } else { 0.0 };
    }
}

/// `acf` at fractional lag `lag`, linearly interpolated; 0 beyond its end.
fn interpolate(acf: &[f64], lag: f64) -> f64 {
    let i = lag.floor() as usize;
    if i + 1 >= acf.len() {
        return 0.0;
    }
    let f = lag - i as f64;
    acf[i] * (1.0 - f) + acf[i + 1] * f
}

impl TempoEstimator {
    /// An estimator for envelopes at `frame_rate` frames a second.
    pub fn new(config: TempoConfig, frame_rate: f64) -> Self {
        Self {
            config,
            frame_rate,
            acf: Vec::new(),
            centred: Vec::new(),
            low_acf: Vec::new(),
            low_mean: Vec::new(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &TempoConfig {
        &self.config
    }

    fn acf_at(&self, lag: f64) -> f64 {
        interpolate(&self.acf, lag)
    }

    /// The best tempo for the full-band envelope `env` and the kick band `low` over the
    /// same frames (both oldest first), given the current estimate's period if any.
    pub fn estimate(
        &mut self,
        env: &[f32],
        low: &[f32],
        current: Option<f64>,
    ) -> Option<TempoEstimate> {
        let c = self.config;
        let max_period = 60.0 * self.frame_rate / c.min_bpm;
        let max_lag = (4.0 * max_period).ceil() as usize + 2;
        self.update_low_mean(low, max_lag);
        if env.len() < 2 * max_period as usize {
            return None;
        }
        autocorrelate(env, max_lag, &mut self.centred, &mut self.acf);
        if self.acf.first().is_none_or(|&a| a <= 0.0) {
            return None;
        }
        let mut best: Option<(f64, TempoEstimate)> = None;
        let mut bpm = c.min_bpm;
        while bpm <= c.max_bpm {
            let period = 60.0 * self.frame_rate / bpm;
            let comb: f64 = (1..=4).map(|p| self.acf_at(p as f64 * period)).sum::<f64>() / 4.0;
            let prior = (-0.5 * ((bpm / c.prior_bpm).log2() / c.prior_octaves).powi(2)).exp();
            let sticky = match current {
                Some(cur) if (period / cur - 1.0).abs() < 0.04 => 1.0 + c.stickiness,
                _ => 1.0,
            };
            let score = comb.max(0.0) * prior * sticky;
            if best.as_ref().is_none_or(|(s, _)| score > *s) {
                best = Some((
                    score,
                    TempoEstimate {
                        bpm: Bpm(bpm),
                        period_frames: period,
                        strength: comb.clamp(0.0, 1.0),
                    },
                ));
            }
            bpm += 0.25;
        }
        let (_, mut est) = best.filter(|(s, _)| *s > 0.0)?;
        est.period_frames = self.refine(est.period_frames);
        if self.low_pulses_twice_as_fast(est.period_frames) {
            est.period_frames /= 2.0;
        }
        est.bpm = Bpm::from_period(est.period_frames, self.frame_rate);
        Some(est)
    }

    /// Folds the kick band's autocorrelation over this window into its running mean.
    fn update_low_mean(&mut self, low: &[f32], max_lag: usize) {
        autocorrelate(low, max_lag, &mut self.centred, &mut self.low_acf);
        let w = self.config.low_acf_smoothing;
        if self.low_mean.len() == self.low_acf.len() {
            for (m, &a) in self.low_mean.iter_mut().zip(&self.low_acf) {
                *m = (1.0 - w) * *m + w * a;
            }
        } else {
            self.low_mean.clear();
            self.low_mean.extend_from_slice(&self.low_acf);
        }
    }

    /// Whether the kick band recurs at half of `period` about as strongly as at one or two
    /// periods, with the doubled tempo still in range.
    fn low_pulses_twice_as_fast(&self, period: f64) -> bool {
        let c = &self.config;
        if Bpm::from_period(period / 2.0, self.frame_rate).0 > c.max_bpm {
            return false;
        }
        let half = interpolate(&self.low_mean, period / 2.0);
        let whole =
            interpolate(&self.low_mean, period).max(interpolate(&self.low_mean, 2.0 * period));
        half > c.double_min_acf && half >= c.double_ratio * whole
    }

    /// Sub-frame period: the parabolic peak of the autocorrelation near each of the first
    /// four multiples of `period`, combined as `sum(peak_p) / sum(p)` (the linear
    /// interpolation the comb uses can only peak on whole lags, which quantises the tempo).
    fn refine(&self, period: f64) -> f64 {
        let (mut lags, mut weights) = (0.0, 0.0);
        for p in 1..=4 {
            let guess = (p as f64 * period).round() as usize;
            let Some(k) = (guess.saturating_sub(1)..=guess + 1)
                .filter(|&k| k >= 1 && k + 1 < self.acf.len())
                .max_by(|&a, &b| self.acf[a].total_cmp(&self.acf[b]))
            else {
                continue;
            };
            let (a, b, c) = (self.acf[k - 1], self.acf[k], self.acf[k + 1]);
            let denom = a - 2.0 * b + c;
            if b <= 0.0 || denom >= 0.0 {
                continue;
            }
            let offset = (0.5 * (a - c) / denom).clamp(-0.5, 0.5);
            let lag = k as f64 + offset;
            if (lag / (p as f64 * period) - 1.0).abs() > 0.05 {
                continue;
            }
            lags += lag;
            weights += p as f64;
        }
        if weights > 0.0 {
            lags / weights
        } else {
            period
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pulses(period: f64, frames: usize) -> Vec<f32> {
        (0..frames)
            .map(|i| {
                let d = (i as f64 / period).fract();
                if d < 1.0 / period { 1.0 } else { 0.0 }
            })
            .collect()
    }

    #[test]
    fn finds_pulse_tempi_across_the_range() {
        for bpm in [75.0, 100.0, 128.0, 150.0] {
            let period = 1800.0 / bpm;
            let mut est = TempoEstimator::new(TempoConfig::default(), 30.0);
            let env = pulses(period, 256);
            let e = est.estimate(&env, &env, None).unwrap();
            assert!((e.bpm.0 / bpm - 1.0).abs() < 0.03, "{bpm}: {e:?}");
        }
    }

    #[test]
    fn flat_input_has_no_tempo() {
        let mut est = TempoEstimator::new(TempoConfig::default(), 30.0);
        assert!(est.estimate(&[1.0; 256], &[1.0; 256], None).is_none());
    }

    /// Accents on every other beat of a 180 BPM pulse: the full band's comb prefers 90.
    fn accented(period: f64, frames: usize) -> Vec<f32> {
        (0..frames)
            .map(|i| {
                let beat = i as f64 / period;
                if beat.fract() < 1.0 / period {
                    if (beat as usize).is_multiple_of(2) {
                        1.0
                    } else {
                        0.15
                    }
                } else {
                    0.0
                }
            })
            .collect()
    }

    #[test]
    fn an_even_kick_pulse_doubles_a_half_tempo_reading() {
        let fast = 10.0; // 180 BPM at 30 fps
        let full = accented(fast, 256);
        let mut alone = TempoEstimator::new(TempoConfig::default(), 30.0);
        // The kick band silent: only the full band speaks, and it says 90.
        let e = alone.estimate(&full, &[0.0; 256], None).unwrap();
        assert!((e.bpm.0 / 90.0 - 1.0).abs() < 0.03, "{e:?}");
        // The kick on every beat of 180.
        let kick = pulses(fast, 256);
        let mut est = TempoEstimator::new(TempoConfig::default(), 30.0);
        let e = est.estimate(&full, &kick, None).unwrap();
        assert!((e.bpm.0 / 180.0 - 1.0).abs() < 0.03, "{e:?}");
    }

    #[test]
    fn a_kick_on_every_other_half_beat_keeps_the_tempo() {
        // 90 BPM with the kick on the beats only: no doubling.
        let period = 20.0;
        let full = accented(period / 2.0, 256);
        let kick = pulses(period, 256);
        let mut est = TempoEstimator::new(TempoConfig::default(), 30.0);
        let e = est.estimate(&full, &kick, None).unwrap();
        assert!((e.bpm.0 / 90.0 - 1.0).abs() < 0.03, "{e:?}");
    }
}
