//! Heard beats marked again with hindsight: the offline tracker's dynamic programme
//! ([`crate::features::beat_track`]) over the last minute of heard onset envelope, at the
//! live tracker's tempo, ending on the latest frame. The causal tracker has to announce a
//! beat as its frame arrives; a live hop is made a second or more after most of the frames
//! it plays were heard, so their beats can be placed the way the offline track places them.
//!
//! The tempo stays the live tracker's: the offline track's tempo is a whole-song choice that
//! a prefix of the song often does not make yet (`examples/beat_offsets`).

use super::units::Bpm;
use crate::features::beat_track::beat_track_to_end;
use crate::features::{BEAT_TIGHTNESS, FRAME_RATE};

/// Envelope frames re-tracked, the latest: 60 s. Paths through the programme merge within a
/// few beats, so older music would not move the recent beats; it bounds the cost of a hop.
pub const RETRACK_FRAMES: usize = 1800;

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
    let until = envelope.len();
    let from = until.saturating_sub(RETRACK_FRAMES);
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
    fn a_silent_envelope_has_no_beats() {
        assert!(retrack(&[0.0; 400], Bpm(120.0)).beats.is_empty());
    }
}
