//! Whether music is playing, from the input's level and the pulse of its onsets: live mode
//! idles when the music stops, is too quiet, or has no beat, and dances again when it comes
//! back.
//!
//! Two gates, one feature frame (a hop of [`HOP`] samples, 1/30 s) at a time:
//! - **level**: the RMS of the last third of a second against the louder of an absolute
//!   floor and the music's own recent level less a margin. A gap between songs falls far
//!   under the music; a quiet verse does not.
//! - **pulse**: the strongest normalised autocorrelation of the last 4 s of onset envelope
//!   at a beat's lag (40 to 180 BPM), in the full band or in the kick band (under ~230 Hz).
//!   Music's onsets repeat at the beat; a crowd's, a room's and a servo's do not, however
//!   loud; and voices, claps and servo whine sit mostly above the kick band, where dance
//!   music keeps its beat.
//!
//! The gates hold for a moment before they switch ([`PresenceConfig`]), so one dropped beat
//! or a cough does not start or stop the dance.

use crate::features::HOP;
use crate::spectral::FRAME_RATE;

/// What the input holds now.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Presence {
    /// Nothing heard yet that passed the gates.
    #[default]
    Listening,
    /// Music with a beat.
    Music,
    /// Too quiet: under the floor or far under the music's level.
    Silent,
    /// Loud enough, but its onsets have no beat.
    NoBeat,
}

impl Presence {
    /// Whether the robot dances to it.
    pub fn is_music(self) -> bool {
        self == Presence::Music
    }

    /// A word for the status line.
    pub fn describe(self) -> &'static str {
        match self {
            Presence::Listening => "listening",
            Presence::Music => "music",
            Presence::Silent => "no music",
            Presence::NoBeat => "no beat",
        }
    }

    /// A small code for a lock-free counter ([`Self::from_code`]).
    pub fn code(self) -> u64 {
        match self {
            Presence::Listening => 0,
            Presence::Music => 1,
            Presence::Silent => 2,
            Presence::NoBeat => 3,
        }
    }

    /// The presence of [`Self::code`]; unknown codes read as listening.
    pub fn from_code(code: u64) -> Self {
        match code {
            1 => Presence::Music,
            2 => Presence::Silent,
            3 => Presence::NoBeat,
            _ => Presence::Listening,
        }
    }
}

/// A change of [`Presence`], at the feature frame (30 fps, from the stream's start) where
/// the gates decided it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    /// Frame of the decision.
    pub frame: usize,
    /// The presence from then on.
    pub to: Presence,
}

impl Transition {
    /// Music time of the decision, seconds.
    pub fn time_s(&self) -> f64 {
        self.frame as f64 / FRAME_RATE
    }
}

/// The gates' settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PresenceConfig {
    /// Under this level, dBFS, nothing counts as music: -55, about the hiss of a quiet room
    /// through a laptop microphone; music in a room reaches -35 to -10.
    pub floor_db: f32,
    /// Music this far under its own recent level counts as stopped: 25 dB, more than a
    /// song's quiet passages fall and less than a gap between songs does.
    pub below_music_db: f32,
    /// How fast the music's recent level forgets a loud passage, dB a second.
    pub music_level_decay_db_s: f32,
    /// Music that falls this far under its recent level must show a clear beat again
    /// ([`Self::pulse_min`], not [`Self::pulse_keep`]) to go on: 8 dB, what stopping the
    /// music takes off a room whose noise is 10 dB under it; a verse's dip under a chorus
    /// keeps its beat.
    pub drop_db: f32,
    /// Frames the level is averaged over: 10, a third of a second.
    pub level_frames: usize,
    /// Onset envelope frames the pulse is measured over: 120, 4 s. Over 3 s white noise's
    /// 99th percentile rose from 0.36 to 0.47, near music's.
    pub pulse_frames: usize,
    /// The beat lags searched, frames: 10 to 45 (180 to 40 BPM).
    pub pulse_lags: (usize, usize),
    /// A pulse this strong is a beat: 0.45. White noise through the feature front end
    /// reaches 0.38 over these lags, this window and the larger of the two bands at its 99th
    /// percentile (0.31 at its 90th, 0.25 at its median; see the tests); the synthesised
    /// grooves of the tests stay above 0.9.
    pub pulse_min: f32,
    /// While music plays, a pulse this strong keeps it music: 0.35, under which white noise
    /// stays 19 times in 20, so a beat that weakens under a noisy room or in a drumless
    /// verse does not stop the dance.
    pub pulse_keep: f32,
    /// Frames quiet before the music counts as stopped: 10, a third of a second.
    pub silent_after: usize,
    /// Frames without a pulse before the music counts as beatless: 15.
    pub no_beat_after: usize,
    /// Frames loud (and, after a beatless stretch, pulsing) before the music counts as
    /// back: 10, a third of a second.
    pub music_after: usize,
}

impl Default for PresenceConfig {
    fn default() -> Self {
        PresenceConfig {
            floor_db: -55.0,
            below_music_db: 25.0,
            music_level_decay_db_s: 1.0,
            drop_db: 8.0,
            level_frames: 10,
            pulse_frames: 120,
            pulse_lags: (10, 45),
            pulse_min: 0.45,
            pulse_keep: 0.35,
            silent_after: 10,
            no_beat_after: 15,
            music_after: 10,
        }
    }
}

/// Under this level (dBFS) while music plays the status line says the input is too quiet:
/// 10 dB over [`PresenceConfig::floor_db`], where a noisy room starts to mask it.
pub const TOO_QUIET_DB: f32 = -45.0;

/// A sample this close to full scale counts as clipped.
const CLIP_LEVEL: f32 = 0.999;

/// What the gates measured at the latest frame, for the status line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InputLevel {
    /// RMS over the last [`PresenceConfig::level_frames`], dBFS (-120 for silence).
    pub rms_db: f32,
    /// The music's recent level, dBFS, once music was heard.
    pub music_db: Option<f32>,
    /// Samples at full scale, in all.
    pub clipped: u64,
    /// The pulse over the last [`PresenceConfig::pulse_frames`], 0 to 1.
    pub pulse: f32,
}

/// The two gates over one stream.
#[derive(Debug, Clone)]
pub struct PresenceGate {
    config: PresenceConfig,
    presence: Presence,
    /// Mean squares of the last `level_frames` frames, a ring.
    squares: Vec<f32>,
    /// Samples and their sum of squares in the frame being filled.
    partial: (usize, f64),
    frames: usize,
    envelope: Vec<f32>,
    kick: Vec<f32>,
    level: InputLevel,
    /// Frames the gate pointing away from the present state has held.
    quiet_for: usize,
    beatless_for: usize,
    music_for: usize,
}

impl Default for PresenceGate {
    fn default() -> Self {
        Self::new(PresenceConfig::default())
    }
}

fn db(mean_square: f64) -> f32 {
    (10.0 * mean_square.max(1e-12).log10()) as f32
}

impl PresenceGate {
    /// Gates with `config`, nothing heard.
    pub fn new(config: PresenceConfig) -> Self {
        PresenceGate {
            squares: Vec::with_capacity(config.level_frames),
            partial: (0, 0.0),
            frames: 0,
            envelope: Vec::with_capacity(config.pulse_frames),
            kick: Vec::with_capacity(config.pulse_frames),
            level: InputLevel {
                rms_db: -120.0,
                ..InputLevel::default()
            },
            presence: Presence::Listening,
            quiet_for: 0,
            beatless_for: 0,
            music_for: 0,
            config,
        }
    }

    /// The presence after the latest frame.
    pub fn presence(&self) -> Presence {
        self.presence
    }

    /// The latest measurements.
    pub fn level(&self) -> InputLevel {
        self.level
    }

    /// Takes new onset envelope values of the full band (the features' column 0) and of the
    /// kick band, frame for frame: the pulse gate's input.
    pub fn push_envelope(&mut self, full: &[f32], kick: &[f32]) {
        let frames = self.config.pulse_frames;
        for (window, values) in [(&mut self.envelope, full), (&mut self.kick, kick)] {
            for &v in values {
                if window.len() == frames {
                    window.remove(0);
                }
                window.push(v);
            }
        }
        let lags = self.config.pulse_lags;
        self.level.pulse = pulse(&self.envelope, lags).max(pulse(&self.kick, lags));
    }

    /// Takes samples (mono, at the features' rate, any count); each whole frame they
    /// complete is gated, and the changes of presence are appended to `changes`.
    pub fn push_samples(&mut self, samples: &[f32], changes: &mut Vec<Transition>) {
        for &s in samples {
            if s.abs() >= CLIP_LEVEL {
                self.level.clipped += 1;
            }
            self.partial.0 += 1;
            self.partial.1 += f64::from(s) * f64::from(s);
            if self.partial.0 == HOP {
                let mean_square = (self.partial.1 / HOP as f64) as f32;
                self.partial = (0, 0.0);
                if let Some(change) = self.frame(mean_square) {
                    changes.push(change);
                }
            }
        }
    }

    fn frame(&mut self, mean_square: f32) -> Option<Transition> {
        let c = self.config;
        let frame = self.frames;
        self.frames += 1;
        if self.squares.len() == c.level_frames {
            self.squares.remove(0);
        }
        self.squares.push(mean_square);
        let mean =
            self.squares.iter().map(|&v| f64::from(v)).sum::<f64>() / self.squares.len() as f64;
        let rms_db = db(mean);
        self.level.rms_db = rms_db;
        let decay = c.music_level_decay_db_s / FRAME_RATE as f32;
        let music_db = self.level.music_db.map(|m| m - decay);
        let threshold = music_db.map_or(c.floor_db, |m| (m - c.below_music_db).max(c.floor_db));
        let loud = rms_db > threshold;
        let dropped = music_db.is_some_and(|m| rms_db < m - c.drop_db);
        let needed = if self.presence.is_music() && !dropped {
            c.pulse_keep
        } else {
            c.pulse_min
        };
        let pulsing = self.level.pulse >= needed;
        // No verdict on the beat before the pulse's window has filled.
        let measured = self.envelope.len() == c.pulse_frames;
        let count = |held: &mut usize, on: bool| {
            *held = if on { *held + 1 } else { 0 };
            *held
        };
        let quiet = count(&mut self.quiet_for, !loud);
        let beatless = count(&mut self.beatless_for, loud && measured && !pulsing);
        let music = count(&mut self.music_for, loud && pulsing);
        let next = match self.presence {
            Presence::Music if quiet >= c.silent_after => Presence::Silent,
            Presence::Music if beatless >= c.no_beat_after => Presence::NoBeat,
            Presence::Music => Presence::Music,
            _ if music >= c.music_after => Presence::Music,
            Presence::NoBeat if quiet >= c.silent_after => Presence::Silent,
            _ if beatless >= c.no_beat_after => Presence::NoBeat,
            other => other,
        };
        self.level.music_db = match next {
            Presence::Music => Some(music_db.map_or(rms_db, |m| m.max(rms_db))),
            _ => music_db,
        };
        (next != self.presence).then(|| {
            self.presence = next;
            Transition { frame, to: next }
        })
    }
}

/// The strongest normalised autocorrelation of `envelope` (mean removed) over `lags`
/// (inclusive), 0 when it is too short or flat.
pub fn pulse(envelope: &[f32], (min_lag, max_lag): (usize, usize)) -> f32 {
    let n = envelope.len();
    if n < 2 * max_lag {
        return 0.0;
    }
    let mean = envelope.iter().sum::<f32>() / n as f32;
    let mut best = 0.0f32;
    for lag in min_lag..=max_lag {
        let (a, b) = (&envelope[..n - lag], &envelope[lag..]);
        let (mut ab, mut aa, mut bb) = (0.0f32, 0.0f32, 0.0f32);
        for (&x, &y) in a.iter().zip(b) {
            let (x, y) = (x - mean, y - mean);
            ab += x * y;
            aa += x * x;
            bb += y * y;
        }
        if aa > 0.0 && bb > 0.0 {
            best = best.max(ab / (aa * bb).sqrt());
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::groove::Groove;
    use crate::features::{SAMPLE_RATE, StreamingExtractor};

    /// Runs `samples` through the extractor and the gates as the features stage does,
    /// a hop at a time; the changes, and each frame's pulse.
    fn gate(samples: &[f32]) -> (Vec<Transition>, Vec<f32>) {
        let mut extractor = StreamingExtractor::default();
        let mut gate = PresenceGate::default();
        let (mut rows, mut changes, mut pulses) = (Vec::new(), Vec::new(), Vec::new());
        let mut sent = 0;
        for chunk in samples.chunks(HOP) {
            extractor.push(chunk, &mut rows).expect("features");
            let (env, kick) = (
                extractor.onset_envelope_from(sent),
                extractor.kick_envelope_from(sent),
            );
            sent += env.len();
            gate.push_envelope(env, kick);
            gate.push_samples(chunk, &mut changes);
            pulses.push(gate.level().pulse);
        }
        (changes, pulses)
    }

    fn groove(bpm: f32, bars: u32) -> Vec<f32> {
        Groove {
            bpm,
            bars,
            rate_hz: SAMPLE_RATE,
        }
        .render()
    }

    /// Deterministic white noise at `rms`.
    fn noise(seconds: f64, rms: f32, seed: u32) -> Vec<f32> {
        let mut x = seed.max(1);
        (0..(seconds * f64::from(SAMPLE_RATE)) as usize)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                (x as f32 / u32::MAX as f32 * 2.0 - 1.0) * rms * 3f32.sqrt()
            })
            .collect()
    }

    #[test]
    fn white_noise_has_no_pulse_and_a_groove_has_one() {
        let mut all: Vec<f32> = Vec::new();
        for seed in 1..6 {
            let (_, pulses) = gate(&noise(30.0, 0.1, seed));
            all.extend(&pulses[100..]);
        }
        all.sort_by(f32::total_cmp);
        let p99 = all[all.len() * 99 / 100];
        assert!(p99 < 0.4, "noise's 99th percentile pulse {p99}");
        for bpm in [72.0, 120.0, 175.0] {
            let (_, pulses) = gate(&groove(bpm, 12));
            let mut music = pulses[150..pulses.len() - 30].to_vec();
            music.sort_by(f32::total_cmp);
            let p05 = music[music.len() / 20];
            assert!(p05 > 0.6, "{bpm} BPM: 5th percentile pulse {p05}");
        }
    }

    #[test]
    fn a_gap_between_songs_stops_the_music_and_its_end_starts_it_again() {
        let mut samples = groove(110.0, 8);
        let music_ends = samples.len();
        samples.extend(noise(6.0, 0.001, 3));
        let music_returns = samples.len();
        samples.extend(groove(140.0, 8));
        let (changes, _) = gate(&samples);
        let at = |i: usize| i as f64 / f64::from(SAMPLE_RATE);
        let to: Vec<Presence> = changes.iter().map(|c| c.to).collect();
        assert_eq!(
            to,
            [Presence::Music, Presence::Silent, Presence::Music],
            "{changes:?}"
        );
        assert!(changes[0].time_s() < 4.0, "{changes:?}");
        let stopped = changes[1].time_s() - at(music_ends);
        assert!((0.3..1.0).contains(&stopped), "stopped after {stopped} s");
        let back = changes[2].time_s() - at(music_returns);
        assert!((0.0..1.0).contains(&back), "back after {back} s");
    }

    #[test]
    fn loud_noise_without_a_beat_is_no_music() {
        let mut samples = groove(100.0, 8);
        let music_ends = samples.len();
        samples.extend(noise(8.0, 0.2, 9));
        let (changes, _) = gate(&samples);
        let last = changes.last().expect("changes");
        assert_eq!(last.to, Presence::NoBeat, "{changes:?}");
        let after = last.time_s() - music_ends as f64 / f64::from(SAMPLE_RATE);
        assert!(after < 4.5, "no beat after {after} s");
    }

    #[test]
    fn music_stopping_in_a_noisy_room_is_no_music_soon_after() {
        // The groove over white noise 10 dB under it, then the noise alone.
        let music = groove(120.0, 8);
        let rms = (music.iter().map(|s| s * s).sum::<f32>() / music.len() as f32).sqrt();
        let floor = noise(
            music.len() as f64 / f64::from(SAMPLE_RATE) + 8.0,
            rms / 10f32.sqrt(),
            5,
        );
        let mut samples = floor.clone();
        for (s, m) in samples.iter_mut().zip(&music) {
            *s += m;
        }
        let (changes, _) = gate(&samples);
        let stop = changes
            .iter()
            .find(|c| !c.to.is_music() && c.frame > 150)
            .expect("stopped");
        let after = stop.time_s() - music.len() as f64 / f64::from(SAMPLE_RATE);
        assert_eq!(stop.to, Presence::NoBeat, "{changes:?}");
        // The pulse's 4 s window must lose most of the music first.
        assert!(
            (0.0..4.0).contains(&after),
            "no beat {after} s after the music stopped"
        );
    }

    #[test]
    fn clipping_is_counted_and_the_level_is_in_dbfs() {
        let mut gate = PresenceGate::default();
        let mut changes = Vec::new();
        let square: Vec<f32> = (0..HOP * 20)
            .map(|i| if i % 64 < 32 { 1.0 } else { -1.0 })
            .collect();
        gate.push_samples(&square, &mut changes);
        assert_eq!(gate.level().clipped, square.len() as u64);
        assert!(gate.level().rms_db.abs() < 0.01, "{:?}", gate.level());
        let quiet: Vec<f32> = square.iter().map(|s| s * 0.01).collect();
        gate.push_samples(&quiet, &mut changes);
        assert!(
            (gate.level().rms_db + 40.0).abs() < 0.01,
            "{:?}",
            gate.level()
        );
    }
}
