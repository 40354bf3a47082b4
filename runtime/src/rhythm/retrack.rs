//! Heard beats marked again with hindsight: the offline tracker's dynamic programme
//! ([`crate::rhythm::beat_track`]) over the last minute of heard onset envelope, at the
//! live tracker's tempo, ending on the latest frame. The causal tracker has to announce a
//! beat as its frame arrives; a live hop is made a second or more after most of the frames
//! it plays were heard, so their beats can be placed the way the offline track places them.
//!
//! The tempo is the live tracker's, or, once 20 s are heard and where it is another tempo,
//! the offline track's choice for the music heard so far ([`RetrackTempo`]). The offline
//! track keeps one tempo for the whole song, which a causal comb can miss for good and a
//! prefix of the song makes only once enough of it is heard (see docs/music-and-rhythm.md).

use super::beat_track::BEAT_TIGHTNESS;
use super::tempogram::{TEMPO_WINDOW_FRAMES, edge_tempo_of};
use super::units::Bpm;
use crate::rhythm::beat_track::beat_track_to_end;
use crate::rhythm::tempogram::MeanTempogram;
use crate::spectral::FRAME_RATE;

/// Envelope frames re-tracked, the latest: 60 s. Paths through the programme merge within a
/// few beats, so older music would not move the recent beats; it bounds the cost of a hop.
pub const RETRACK_FRAMES: usize = 1800;

/// Frames heard after which the heard music's own tempo is taken: 20 s. Much sooner, a
/// prefix reads another tempo than the whole song more often (`pamd-lab`'s `beat_offsets`).
pub const HEARD_TEMPO_AFTER_FRAMES: usize = 600;

/// A tracker's tempo this close to the heard music's (a share of it) is the same tempo, and
/// is kept: the heard tempo is a whole lag of the tempogram (11 frames is 163.6 BPM, 10 is
/// 180), and a bar predicted from it drifts off the beat within a window.
pub const SAME_TEMPO: f64 = 0.06;

/// The tempo heard beats are re-tracked at: EDGE's choice ([`super::tempogram::edge_tempo`])
/// over the onset envelope heard so far, from the stream's start as the offline track
/// takes a file's, kept up to date as it grows.
#[derive(Debug, Clone)]
pub struct RetrackTempo {
    tempogram: MeanTempogram,
}

impl Default for RetrackTempo {
    fn default() -> Self {
        Self {
            tempogram: MeanTempogram::new(TEMPO_WINDOW_FRAMES),
        }
    }
}

impl RetrackTempo {
    /// The tempo for the onset `envelope` heard so far (each call's extends the last): the
    /// heard music's own once [`HEARD_TEMPO_AFTER_FRAMES`] are heard, unless `tracker`'s
    /// is the same tempo within [`SAME_TEMPO`]; `tracker`'s then, and before.
    pub fn tempo(&mut self, envelope: &[f32], tracker: Option<Bpm>) -> Option<Bpm> {
        if envelope.len() < HEARD_TEMPO_AFTER_FRAMES {
            return tracker;
        }
        let heard = edge_tempo_of(self.tempogram.update(envelope));
        match tracker {
            _ if heard <= 0.0 => tracker,
            Some(t) if (t.0 / heard - 1.0).abs() <= SAME_TEMPO => tracker,
            _ => Some(Bpm(heard)),
        }
    }
}

/// The beats of the heard envelope's last [`RETRACK_FRAMES`], re-tracked at `tempo`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Retracked {
    /// First frame re-tracked (from the music's start); beats before it are not known here.
    pub from: usize,
    /// Frames heard when re-tracked: the range re-tracked ends here.
    pub until: usize,
    /// Beat frames in `from..until`, ascending.
    pub beats: Vec<usize>,
}

impl Retracked {
    /// Whether frame `t` is re-tracked here.
    pub fn covers(&self, t: usize) -> bool {
        (self.from..self.until).contains(&t)
    }
}

/// Re-tracks the beats of the onset `envelope` heard so far (frames from the music's start,
/// at [`FRAME_RATE`]) at `tempo`.
pub fn retrack(envelope: &[f32], tempo: Bpm) -> Retracked {
    retrack_since(envelope, 0, tempo)
}

/// [`retrack`] of the envelope from frame `since` on only: the music before it was another
/// song or another tempo.
pub fn retrack_since(envelope: &[f32], since: usize, tempo: Bpm) -> Retracked {
    let until = envelope.len();
    let from = until.saturating_sub(RETRACK_FRAMES).max(since.min(until));
    let beats = beat_track_to_end(&envelope[from..], tempo.0, FRAME_RATE, BEAT_TIGHTNESS)
        .into_iter()
        .map(|b| b + from)
        .collect();
    Retracked { from, until, beats }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An envelope with an onset every `period` frames from `phase`, over a floor of 0.05.
    fn pulses(len: usize, period: usize, phase: usize) -> Vec<f32> {
        (0..len)
            .map(|i| if i % period == phase { 1.0 } else { 0.05 })
            .collect()
    }

    #[test]
    fn the_latest_pulse_is_a_beat() {
        // 120 BPM at 30 fps: a pulse every 15 frames; the envelope ends 2 frames after one.
        let env = pulses(292, 15, 4);
        let r = retrack(&env, Bpm(120.0));
        assert_eq!((r.from, r.until), (0, 292));
        assert_eq!(r.beats.last(), Some(&289));
        assert!(r.beats.iter().all(|b| b % 15 == 4), "{:?}", r.beats);
        assert!(r.beats.len() >= 19, "{:?}", r.beats);
    }

    #[test]
    fn the_heard_tempo_replaces_another_trackers_after_20_s() {
        // 150 BPM: a pulse every 12 frames.
        let env = pulses(HEARD_TEMPO_AFTER_FRAMES + 200, 12, 5);
        let mut tempo = RetrackTempo::default();
        let early = &env[..HEARD_TEMPO_AFTER_FRAMES - 1];
        assert_eq!(tempo.tempo(early, Some(Bpm(90.0))), Some(Bpm(90.0)));
        assert_eq!(tempo.tempo(early, None), None);
        let heard = tempo.tempo(&env[..HEARD_TEMPO_AFTER_FRAMES], Some(Bpm(90.0)));
        assert_eq!(heard, Some(Bpm(150.0)));
        assert_eq!(tempo.tempo(&env, None), Some(Bpm(150.0)));
        // The same tempo to a few percent: the tracker's finer one is kept.
        assert_eq!(tempo.tempo(&env, Some(Bpm(147.5))), Some(Bpm(147.5)));
        assert_eq!(tempo.tempo(&env, Some(Bpm(75.0))), Some(Bpm(150.0)));
    }

    #[test]
    fn only_the_last_minute_is_re_tracked() {
        let env = pulses(RETRACK_FRAMES + 500, 20, 7);
        let r = retrack(&env, Bpm(90.0));
        assert_eq!(r.from, 500);
        assert!(r.covers(500) && !r.covers(499) && !r.covers(env.len()));
        assert!(r.beats.iter().all(|&b| b >= 500 && b % 20 == 7));
        assert_eq!(
            r.beats.last(),
            Some(&(env.len() - 1 - (env.len() - 1 - 7) % 20))
        );
    }

    #[test]
    fn re_tracking_since_a_frame_leaves_the_music_before_it() {
        let mut env = pulses(400, 13, 2);
        env.extend(pulses(300, 20, 7));
        let r = retrack_since(&env, 400, Bpm(90.0));
        assert_eq!((r.from, r.until), (400, 700));
        assert!(
            r.beats.iter().all(|&b| b >= 400 && (b - 400) % 20 == 7),
            "{:?}",
            r.beats
        );
        assert!(retrack_since(&env, 900, Bpm(90.0)).beats.is_empty());
    }

    #[test]
    fn a_silent_envelope_has_no_beats() {
        assert!(retrack(&[0.0; 400], Bpm(120.0)).beats.is_empty());
    }
}
