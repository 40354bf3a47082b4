//! Online, causal beat and tempo tracking for live mode, over the streaming onset envelope
//! (30 frames a second, column 0 of the features) and two sub-band fluxes ([`bands`]).
//!
//! Design: [`online_tempo`] re-estimates the tempo every few frames from the autocorrelation of the
//! last ~8.5 s of envelope (a four-harmonic comb, a log-normal prior around 120 BPM,
//! stickiness to the current tempo, and an octave check on the kick band); [`phase`] finds
//! where in that period recent onsets line up (the full band, then a kick/snare check
//! between the beat and the half-beat) and runs a phase-locked predictor that announces
//! each beat as its frame arrives, never later and never using the future. Confidence is the tempo comb's
//! strength times the phase contrast times how stable the tempo has been.
//! The offline DP tracker that EDGE's training features use is
//! [`crate::rhythm::beat_track`]; this one trades its hindsight for zero latency, and
//! [`retrack`] gives some of the hindsight back to live hops made after their music is heard.

pub mod bands;
pub mod beat_track;
pub mod grid;
pub mod online_tempo;
pub mod phase;
pub mod retrack;
pub mod tempogram;
pub mod units;

pub use bands::BandOnsets;
pub use online_tempo::{Octave, TempoConfig, TempoEstimate, TempoEstimator};
pub use phase::{BandEnvelopes, PhaseConfig, PhaseTracker};
pub use units::{Bpm, Seconds};

use std::collections::VecDeque;

/// Tracker settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// Envelope frames a second.
    pub frame_rate: f64,
    /// Tempo search.
    pub tempo: TempoConfig,
    /// Phase locking.
    pub phase: PhaseConfig,
    /// Frames between tempo re-estimates.
    pub tempo_every: usize,
    /// An envelope value above this (dB of mean band rise) marks the music's start.
    pub start_threshold: f32,
    /// Confidence from which a beat counts as confident.
    pub confident: f64,
    /// How far the onset envelope lags the sound, in frames: beats are announced and
    /// time-stamped this much earlier than where the envelope puts them. The default is about
    /// the median lag of the envelope's beat peaks behind the MIDI note-ons on the mma grooves
    /// of tests/python/beat_eval.py (librosa's framing of `onset_strength`).
    pub onset_lag_frames: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            frame_rate: crate::spectral::FRAME_RATE,
            tempo: TempoConfig::default(),
            phase: PhaseConfig::default(),
            tempo_every: 3,
            start_threshold: 1.0,
            confident: 0.35,
            onset_lag_frames: 1.4,
        }
    }
}

/// One beat, announced in the frame it falls in (lag-corrected).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beat {
    /// Fractional frame index of the beat.
    pub frame: f64,
    /// The same as a time from the stream's start.
    pub time: Seconds,
    /// The tempo when it was announced.
    pub tempo: Bpm,
    /// The tracker's confidence then, 0 to 1.
    pub confidence: f64,
}

/// The online tracker: one envelope value per frame in, beats out.
#[derive(Debug, Clone)]
pub struct BeatTracker {
    config: TrackerConfig,
    history: VecDeque<BandOnsets>,
    window: Vec<f32>,
    window_low: Vec<f32>,
    window_high: Vec<f32>,
    estimator: TempoEstimator,
    phase: PhaseTracker,
    tempo: Option<TempoEstimate>,
    recent_periods: VecDeque<f64>,
    frame: usize,
    beats: Vec<Beat>,
    music_start: Option<usize>,
    first_confident: Option<usize>,
}

impl Default for BeatTracker {
    fn default() -> Self {
        Self::new(TrackerConfig::default())
    }
}

impl BeatTracker {
    /// A tracker with nothing heard yet.
    pub fn new(config: TrackerConfig) -> Self {
        Self {
            history: VecDeque::with_capacity(config.tempo.window_frames + 1),
            window: Vec::with_capacity(config.tempo.window_frames),
            window_low: Vec::with_capacity(config.tempo.window_frames),
            window_high: Vec::with_capacity(config.tempo.window_frames),
            estimator: TempoEstimator::new(config.tempo, config.frame_rate),
            phase: PhaseTracker::new(config.phase),
            tempo: None,
            recent_periods: VecDeque::new(),
            frame: 0,
            beats: Vec::new(),
            music_start: None,
            first_confident: None,
            config,
        }
    }

    fn seconds(&self, frame: f64) -> Seconds {
        Seconds(frame / self.config.frame_rate)
    }

    /// Copies the history into the three per-band windows (no allocation: each holds
    /// `window_frames` from the start).
    fn fill_windows(&mut self) {
        self.window.clear();
        self.window_low.clear();
        self.window_high.clear();
        for b in &self.history {
            self.window.push(b.full);
            self.window_low.push(b.low);
            self.window_high.push(b.high);
        }
    }

    /// Feeds the next frame's onset strengths; returns the beat that falls in it, if any.
    pub fn push(&mut self, onset: BandOnsets) -> Option<Beat> {
        let now = self.frame;
        self.frame += 1;
        if self.music_start.is_none() && onset.full > self.config.start_threshold {
            self.music_start = Some(now);
        }
        if self.history.len() == self.config.tempo.window_frames {
            self.history.pop_front();
        }
        self.history.push_back(onset);
        self.music_start?;
        self.fill_windows();
        if now.is_multiple_of(self.config.tempo_every) {
            let current = self.tempo.map(|t| t.period_frames);
            if let Some(est) = self
                .estimator
                .estimate(&self.window, &self.window_low, current)
            {
                self.tempo = Some(est);
                self.recent_periods.push_back(est.period_frames);
                if self.recent_periods.len() > 10 {
                    self.recent_periods.pop_front();
                }
            }
        }
        let tempo = self.tempo?;
        let lag = self.config.onset_lag_frames;
        let env = BandEnvelopes {
            full: &self.window,
            low: &self.window_low,
            high: &self.window_high,
        };
        let frame = self.phase.update(env, now, tempo.period_frames, lag)? - lag;
        let beat = Beat {
            frame,
            time: self.seconds(frame),
            tempo: tempo.bpm,
            confidence: self.confidence(),
        };
        if self.first_confident.is_none() && beat.confidence >= self.config.confident {
            self.first_confident = Some(self.beats.len());
        }
        self.beats.push(beat);
        Some(beat)
    }

    /// Forgets the tempo, the phase and the music's start, as after silence: the next music
    /// is tracked afresh, not held to the last song's tempo. The beats announced are kept.
    pub fn restart(&mut self) {
        self.history.clear();
        self.estimator = TempoEstimator::new(self.config.tempo, self.config.frame_rate);
        self.phase.reset();
        self.tempo = None;
        self.recent_periods.clear();
        self.music_start = None;
    }

    /// The current tempo, once one is found.
    pub fn tempo(&self) -> Option<Bpm> {
        self.tempo.map(|t| t.bpm)
    }

    /// Fraction of the current beat elapsed at the latest frame, 0 to 1.
    pub fn phase(&self) -> Option<f64> {
        let period = self.tempo?.period_frames;
        let next = self.phase.next_beat()?;
        let now = self.frame as f64 - 1.0;
        Some((1.0 - (next - now) / period).clamp(0.0, 1.0))
    }

    /// Comb strength x phase contrast x tempo stability, 0 to 1.
    pub fn confidence(&self) -> f64 {
        let Some(t) = self.tempo else { return 0.0 };
        let stable = self
            .recent_periods
            .iter()
            .filter(|p| (*p / t.period_frames - 1.0).abs() < 0.03)
            .count() as f64
            / 10.0;
        (t.strength * 2.0).min(1.0) * self.phase.contrast() * stable
    }

    /// Every beat announced so far.
    pub fn beats(&self) -> &[Beat] {
        &self.beats
    }

    /// Frames fed so far.
    pub fn frames(&self) -> usize {
        self.frame
    }

    /// When the music started: the first frame whose onset passed the start threshold.
    pub fn music_start(&self) -> Option<Seconds> {
        self.music_start.map(|f| self.seconds(f as f64))
    }

    /// The first beat whose confidence reached [`TrackerConfig::confident`].
    pub fn first_confident_beat(&self) -> Option<&Beat> {
        self.first_confident.map(|i| &self.beats[i])
    }

    /// Time from the music's start to the first confident beat.
    pub fn time_to_confident_beat(&self) -> Option<Seconds> {
        let start = self.music_start()?;
        let beat = self.first_confident_beat()?;
        Some(Seconds(beat.time.0 - start.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn click_track(bpm: f64, seconds: f64, offset_frames: f64) -> Vec<f32> {
        let period = 1800.0 / bpm;
        (0..(seconds * 30.0) as usize)
            .map(|i| {
                let x = (i as f64 - offset_frames) / period;
                if x >= 0.0 && (x - x.round()).abs() * period < 0.5 {
                    8.0
                } else {
                    0.3
                }
            })
            .collect()
    }

    #[test]
    fn locks_onto_a_click_track_with_the_right_tempo_and_phase() {
        // The kick band's octave: librosa's tempogram reads 170 BPM as 85 (its whole lags
        // split the off-grid period), and the default follows it.
        let mut config = TrackerConfig::default();
        config.tempo.octave = online_tempo::Octave::KickBand;
        for bpm in [80.0, 120.0, 170.0] {
            let mut tr = BeatTracker::new(config);
            for v in click_track(bpm, 20.0, 10.0) {
                tr.push(BandOnsets::uniform(v));
            }
            let tempo = tr.tempo().unwrap().0;
            assert!((tempo / bpm - 1.0).abs() < 0.02, "{bpm}: {tempo}");
            let period = 1800.0 / bpm;
            let late: Vec<_> = tr.beats().iter().filter(|b| b.frame > 300.0).collect();
            assert!(late.len() as f64 >= 10.0 * 300.0 / period / 10.0 - 1.0);
            // Beats are stamped `onset_lag_frames` before the envelope's peaks.
            let lag = TrackerConfig::default().onset_lag_frames;
            for b in late {
                let x = (b.frame + lag - 10.0) / period;
                assert!(
                    (x - x.round()).abs() * period < 1.0,
                    "{bpm}: beat at {}",
                    b.frame
                );
            }
            let ttc = tr.time_to_confident_beat().unwrap();
            assert!(ttc.0 < 8.0, "{bpm}: {ttc:?}");
        }
    }

    /// Frames of a 112.5 BPM pattern (period 16 frames, beats from frame 10): each event's
    /// strength in the kick band, the mid band (230-690 Hz, in the full band only) and the
    /// high band, at the beat and at the half-beat, over a 0.1 floor.
    fn pattern(beat: [f32; 3], half: [f32; 3]) -> Vec<BandOnsets> {
        let (n_low, n_mid, n_high) = (9.0, 21.0, 98.0);
        let frame = |[low, mid, high]: [f32; 3]| BandOnsets {
            full: 0.1 + (low * n_low + mid * n_mid + high * n_high) / 128.0,
            low: 0.1 + low,
            high: 0.1 + high,
        };
        (0..900)
            .map(|i| match (i as i64 - 10).rem_euclid(16) {
                0 if i >= 10 => frame(beat),
                8 => frame(half),
                _ => frame([0.0; 3]),
            })
            .collect()
    }

    /// How many of the beats after frame 300 sit within a frame of a kick (frame 10 + 16k,
    /// less the announced lag), of how many.
    fn on_the_beat(frames: &[BandOnsets]) -> (usize, usize) {
        let mut tr = BeatTracker::default();
        for &f in frames {
            tr.push(f);
        }
        let lag = TrackerConfig::default().onset_lag_frames;
        let late: Vec<_> = tr.beats().iter().filter(|b| b.frame > 300.0).collect();
        let on = late
            .iter()
            .filter(|b| {
                let x = (b.frame + lag - 10.0) / 16.0;
                (x - x.round()).abs() * 16.0 < 1.0
            })
            .count();
        (on, late.len())
    }

    #[test]
    fn a_louder_off_beat_hat_does_not_pull_the_beat_off_the_kick() {
        // Kick on the beat, a hat (or thrash snare) on every half-beat: the full band's
        // loudest pulse is the half-beat.
        let frames = pattern([8.0, 0.0, 0.0], [0.0, 0.0, 3.0]);
        let (on, n) = on_the_beat(&frames);
        assert!(n >= 30 && on == n, "{on} of {n} beats on the kick");
        // Without the band detail the same full band locks to the hat.
        let flat: Vec<_> = frames.iter().map(|f| BandOnsets::uniform(f.full)).collect();
        let (on, n) = on_the_beat(&flat);
        assert!(
            n >= 30 && on == 0,
            "{on} of {n} beats on the kick with the full band only"
        );
    }

    #[test]
    fn a_syncopated_bass_under_even_hats_keeps_the_full_bands_beat() {
        // Bossa-like: the bass on the half-beats, hats on every eighth a little louder on
        // the beat, comping (mid band) on the beat.
        let frames = pattern([0.0, 3.0, 1.2], [4.0, 0.0, 1.0]);
        let (on, n) = on_the_beat(&frames);
        assert!(n >= 30 && on == n, "{on} of {n} beats on the beat");
    }

    #[test]
    fn after_a_restart_the_next_tempo_is_found_afresh() {
        let mut tr = BeatTracker::default();
        for v in click_track(90.0, 20.0, 3.0) {
            tr.push(BandOnsets::uniform(v));
        }
        assert!((tr.tempo().unwrap().0 / 90.0 - 1.0).abs() < 0.02);
        let before = tr.beats().len();
        tr.restart();
        assert!(tr.tempo().is_none() && tr.music_start().is_none());
        for v in click_track(130.0, 12.0, 5.0) {
            tr.push(BandOnsets::uniform(v));
        }
        let tempo = tr.tempo().unwrap().0;
        assert!((tempo / 130.0 - 1.0).abs() < 0.02, "{tempo}");
        assert!(tr.beats().len() > before);
    }

    #[test]
    fn silence_gives_no_beats() {
        let mut tr = BeatTracker::default();
        for _ in 0..600 {
            assert!(tr.push(BandOnsets::ZERO).is_none());
        }
        assert!(tr.tempo().is_none() && tr.music_start().is_none());
    }
}
