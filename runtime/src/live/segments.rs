//! Where the music heard now began: the stream's start, the end of a silence, or where its
//! tempo changed (a cut or a crossfade to another song, a step in tempo, an accelerando
//! gone far enough). The heard beats are re-tracked, and the heard music's own tempo taken,
//! from there on only ([`crate::rhythm::retrack`]), so a new song is not held to the last
//! one's tempo.

use super::presence::Transition;
use crate::rhythm::Bpm;

/// A tempo this far (a share) from the segment's, octaves aside, is another tempo: the
/// re-tracking's own [`crate::rhythm::retrack::SAME_TEMPO`].
const OTHER_TEMPO: f64 = crate::rhythm::retrack::SAME_TEMPO;

/// Frames another tempo must hold before it starts a segment: 3 s, so a tracker that tries
/// a tempo for a bar or two and comes back does not cut the heard music short.
const HOLD_FRAMES: usize = 90;

/// How far before the new tempo was first seen a changed segment starts, frames: 3 s, about
/// the tracker's own delay in following a change (its 8.5 s window half filled).
const CHANGE_BACK_FRAMES: usize = 90;

/// Whether `a` and `b` are one tempo, or an octave of it.
fn same_tempo(a: Bpm, b: Bpm) -> bool {
    let r = a.0 / b.0;
    [0.5, 1.0, 2.0]
        .iter()
        .any(|&octave| (r / octave - 1.0).abs() <= OTHER_TEMPO)
}

/// The current segment of the heard music.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Segments {
    start: usize,
    tempo: Option<Bpm>,
    /// Another tempo the tracker has held, since which frame.
    candidate: Option<(Bpm, usize)>,
    /// Segments begun after the first.
    changes: usize,
    /// Whether music has been heard yet.
    heard_music: bool,
}

impl Segments {
    /// First frame (30 fps, from the stream's start) of the music heard now.
    pub fn start(&self) -> usize {
        self.start
    }

    /// Segments begun after the stream's start, by silence or tempo.
    pub fn changes(&self) -> usize {
        self.changes
    }

    /// After `frames` of envelope heard, with the tracker at `tempo` and the presence
    /// `changes` since the last call.
    pub fn hear(&mut self, frames: usize, tempo: Option<Bpm>, changes: &[Transition]) {
        for change in changes {
            if change.to.is_music() && change.frame > self.start {
                // The first music starts the first segment; later ones start new ones.
                let first = !self.heard_music;
                self.heard_music = true;
                self.begin(change.frame);
                self.changes -= usize::from(first);
            }
        }
        let Some(tempo) = tempo else { return };
        if self.tempo.is_some_and(|own| same_tempo(tempo, own)) {
            self.candidate = None;
            return;
        }
        // A tempo becomes the segment's once it has held; until then a new segment's tracker
        // is still settling, and another tempo that held is a change.
        match self.candidate {
            Some((held, since)) if (tempo.0 / held.0 - 1.0).abs() <= OTHER_TEMPO / 2.0 => {
                if frames >= since + HOLD_FRAMES {
                    if self.tempo.is_some() {
                        self.begin(since.saturating_sub(CHANGE_BACK_FRAMES).max(self.start));
                    }
                    self.tempo = Some(tempo);
                    self.candidate = None;
                }
            }
            _ => self.candidate = Some((tempo, frames)),
        }
    }

    fn begin(&mut self, frame: usize) {
        self.start = frame;
        self.tempo = None;
        self.candidate = None;
        self.changes += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::live::presence::Presence;

    #[test]
    fn music_after_silence_starts_a_segment() {
        let mut s = Segments::default();
        let start = Transition {
            frame: 20,
            to: Presence::Music,
        };
        s.hear(30, None, &[start]);
        assert_eq!((s.start(), s.changes()), (20, 0));
        s.hear(100, Some(Bpm(120.0)), &[]);
        let silent = Transition {
            frame: 200,
            to: Presence::Silent,
        };
        s.hear(250, None, &[silent]);
        assert_eq!(s.start(), 20);
        let back = Transition {
            frame: 400,
            to: Presence::Music,
        };
        s.hear(410, None, &[back]);
        assert_eq!((s.start(), s.changes()), (400, 1));
        // The next song's tempo is its own, however far from the last.
        s.hear(500, Some(Bpm(80.0)), &[]);
        s.hear(600, Some(Bpm(80.0)), &[]);
        assert_eq!((s.start(), s.changes()), (400, 1));
    }

    #[test]
    fn a_tempo_that_holds_starts_a_segment_and_an_octave_or_a_wobble_does_not() {
        let mut s = Segments::default();
        // The tracker settles: a first guess, then the tempo it keeps.
        s.hear(10, Some(Bpm(70.0)), &[]);
        for f in 11..=100 {
            s.hear(f, Some(Bpm(100.0)), &[]);
        }
        assert_eq!(s.changes(), 0);
        for f in 101..200 {
            let wobble = if f % 7 == 0 { 104.0 } else { 100.0 };
            s.hear(f, Some(Bpm(wobble)), &[]);
            s.hear(f, Some(Bpm(if f % 11 == 0 { 200.0 } else { 100.0 })), &[]);
        }
        assert_eq!(s.changes(), 0);
        // A step to 115 BPM, first heard at frame 300.
        for f in 300..300 + HOLD_FRAMES {
            s.hear(f, Some(Bpm(115.0)), &[]);
        }
        assert_eq!(s.changes(), 0);
        s.hear(300 + HOLD_FRAMES, Some(Bpm(115.0)), &[]);
        assert_eq!((s.start(), s.changes()), (300 - CHANGE_BACK_FRAMES, 1));
    }
}
