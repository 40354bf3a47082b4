//! Lookahead: the features of music not heard yet, predicted from the beat grid. Music
//! repeats by bars, so the frames one bar (four beats) back stand in for the frames ahead;
//! where the onset envelope has been heard past the rows, its onsets and beats are real.
//! The beats ahead of re-tracked ones are the line through the latest of them
//! ([`BeatGrid`]) rather than a copied bar, whose beats carry the tempo's error.

use super::Heard;
use crate::features::{BEAT, FeatureRow, ONSET};
use crate::rhythm::grid::BeatGrid;
use crate::rhythm::retrack::Retracked;

/// Extend `rows` to `len` rows: each missing row copies the row one bar earlier (bar =
/// 4 × `beat_period_frames`, rounded), or the last known row when there is no tempo yet or
/// no bar of history.
pub fn extend_by_bars(rows: &mut Vec<FeatureRow>, len: usize, beat_period_frames: Option<f64>) {
    let Some(&last) = rows.last() else {
        rows.resize(len, [0.0; crate::features::FEATURE_DIM]);
        return;
    };
    let bar = beat_period_frames
        .filter(|p| p.is_finite() && *p >= 1.0)
        .map(|p| (4.0 * p).round() as usize);
    while rows.len() < len {
        let i = rows.len();
        let row = match bar {
            Some(bar) if bar <= i => rows[i - bar],
            _ => last,
        };
        rows.push(row);
    }
}

/// The features of the window of `len` rows from row `start`: the rows heard so far, and
/// past them rows predicted by [`extend_by_bars`] from what was heard before, so a window
/// that starts beyond the last heard row still repeats the music's last bars in phase.
/// Predicted rows whose onsets are heard take them from the envelope. Frames that
/// `retracked` covers take its beats in place of the live tracker's, and the frames after
/// it take the beats of the grid through its last [`GRID_BEATS`] evenly spaced ones.
pub fn window_features(
    heard: Heard<'_>,
    start: usize,
    len: usize,
    retracked: Option<&Retracked>,
) -> Vec<FeatureRow> {
    let end = start + len;
    let period = heard.beat_period_frames;
    let (first, total) = (heard.rows_from, heard.rows_from + heard.rows.len());
    let from = start.min(total.saturating_sub(HISTORY_FRAMES)).max(first);
    let mut rows = heard.rows[from - first..total.min(end).max(from) - first].to_vec();
    let onsets_heard = heard.envelope.len().min(end);
    extend_by_bars(&mut rows, onsets_heard.saturating_sub(from), period);
    for t in total.max(from)..onsets_heard {
        rows[t - from][ONSET.start] = heard.envelope[t];
    }
    if let Some(r) = retracked {
        for (t, row) in (from..).zip(rows.iter_mut()) {
            if r.covers(t) {
                row[BEAT.start] = 0.0;
            }
        }
        for &b in &r.beats {
            if let Some(row) = b.checked_sub(from).and_then(|i| rows.get_mut(i)) {
                row[BEAT.start] = 1.0;
            }
        }
    }
    extend_by_bars(&mut rows, end - from, period);
    let grid = retracked.zip(period).and_then(|(r, p)| {
        BeatGrid::fit(&r.beats, p, GRID_BEATS).map(|grid| (grid, r.until.clamp(from, end)..end))
    });
    if let Some((grid, ahead)) = grid {
        for row in &mut rows[ahead.start - from..] {
            row[BEAT.start] = 0.0;
        }
        for b in grid.beats_in(ahead) {
            rows[b - from][BEAT.start] = 1.0;
        }
    }
    rows.drain(..start - from);
    rows
}

/// Re-tracked beats the grid of the beats ahead is fitted through, at most: 24, eight
/// seconds at 180 BPM. Over the 51 dance-with-melody and mma songs of
/// `examples/aimed_beats`, 16, 24 and 32 scored alike and 6 or 8 worse.
pub const GRID_BEATS: usize = 24;

/// How much heard music a prediction may draw on: 8 s, two bars at 60 BPM.
const HISTORY_FRAMES: usize = 240;

#[cfg(test)]
mod tests {
    use super::*;

    /// The onset column of `rows`: an envelope heard no further than the rows.
    fn onsets(rows: &[FeatureRow]) -> Vec<f32> {
        rows.iter().map(|r| r[ONSET.start]).collect()
    }

    fn heard<'a>(rows: &'a [FeatureRow], envelope: &'a [f32]) -> Heard<'a> {
        Heard {
            rows,
            envelope,
            beat_period_frames: Some(5.0),
            since: 0,
            rows_from: 0,
        }
    }

    #[test]
    fn repeats_the_last_bar() {
        let mut rows: Vec<FeatureRow> = (0..40)
            .map(|i| [i as f32; crate::features::FEATURE_DIM])
            .collect();
        extend_by_bars(&mut rows, 50, Some(5.0));
        // A bar is 20 frames: row 40 copies row 20, row 49 copies row 29.
        assert_eq!(rows[40][0], 20.0);
        assert_eq!(rows[49][0], 29.0);
        let mut early: Vec<FeatureRow> = vec![[1.0; crate::features::FEATURE_DIM]; 3];
        extend_by_bars(&mut early, 6, None);
        assert!(early.iter().all(|r| r[0] == 1.0) && early.len() == 6);
    }

    #[test]
    fn a_window_past_the_heard_rows_repeats_the_last_bar_in_phase() {
        let heard: Vec<FeatureRow> = (0..100)
            .map(|i| [(i % 20) as f32; crate::features::FEATURE_DIM])
            .collect();
        let env = onsets(&heard);
        // Bars of 20 frames; the window starts 10 frames after the last heard row.
        let w = window_features(self::heard(&heard, &env), 110, 30, None);
        assert_eq!(w.len(), 30);
        for (k, row) in w.iter().enumerate() {
            assert_eq!(row[0], ((110 + k) % 20) as f32, "row {}", 110 + k);
        }
        // Inside the heard rows it is the heard rows.
        let inside = window_features(self::heard(&heard, &env), 40, 30, None);
        assert_eq!(inside[..], heard[40..70]);
    }

    #[test]
    fn rows_let_go_long_ago_change_nothing() {
        let all: Vec<FeatureRow> = (0..600)
            .map(|i| [(i % 20) as f32; crate::features::FEATURE_DIM])
            .collect();
        let env = onsets(&all);
        let whole = window_features(heard(&all, &env), 500, 150, None);
        let kept = Heard {
            rows: &all[300..],
            rows_from: 300,
            ..heard(&all, &env)
        };
        assert_eq!(window_features(kept, 500, 150, None), whole);
    }

    #[test]
    fn re_tracked_beats_replace_the_heard_ones_and_are_predicted_from() {
        // The live tracker marked beats on odd frames; re-tracking puts them every 5 frames
        // from 2 over frames 20..100 and knows nothing before 20.
        let heard: Vec<FeatureRow> = (0..100)
            .map(|i| {
                let mut r = [0.0; crate::features::FEATURE_DIM];
                r[BEAT.start] = (i % 2) as f32;
                r
            })
            .collect();
        let retracked = Retracked {
            from: 20,
            until: 100,
            beats: (22..100).step_by(5).collect(),
        };
        let w = window_features(
            self::heard(&heard, &onsets(&heard)),
            10,
            120,
            Some(&retracked),
        );
        let beat = |t: usize| w[t - 10][BEAT.start];
        assert_eq!(
            beat(11),
            1.0,
            "before the re-tracked range the live beats stay"
        );
        assert_eq!(beat(19), 1.0);
        for t in 20..130 {
            let want = if t % 5 == 2 { 1.0 } else { 0.0 };
            assert_eq!(beat(t), want, "frame {t}");
        }
    }

    #[test]
    fn beats_ahead_keep_the_re_tracked_beats_tempo_not_the_trackers() {
        // Beats every 10.72 frames (rounded) to frame 240, a tempo of 11 frames a beat: a
        // copied bar of 44 frames puts the beats ahead a frame later each bar.
        let at = |i: usize| (3.0 + i as f64 * 10.72).round() as usize;
        let rows = vec![[0.0; crate::features::FEATURE_DIM]; 240];
        let envelope = vec![0.0; 240];
        let heard = Heard {
            rows: &rows,
            envelope: &envelope,
            beat_period_frames: Some(11.0),
            since: 0,
            rows_from: 0,
        };
        let retracked = Retracked {
            from: 0,
            until: 240,
            beats: (0..).map(at).take_while(|&b| b < 240).collect(),
        };
        let w = window_features(heard, 200, 150, Some(&retracked));
        let ahead: Vec<usize> = (240..350)
            .filter(|&t| w[t - 200][BEAT.start] > 0.5)
            .collect();
        let want: Vec<usize> = (0..)
            .map(at)
            .skip_while(|&b| b < 240)
            .take_while(|&b| b < 350)
            .collect();
        assert_eq!(ahead.len(), want.len(), "{ahead:?} against {want:?}");
        for (a, w) in ahead.iter().zip(&want) {
            assert!(a.abs_diff(*w) <= 1, "{ahead:?} against {want:?}");
        }
        // A window that ends before the re-tracked range does (delay mode) is all heard.
        let early = window_features(heard, 0, 150, Some(&retracked));
        let beats: Vec<usize> = (0..150).filter(|&t| early[t][BEAT.start] > 0.5).collect();
        assert_eq!(beats, retracked.beats[..beats.len()]);
    }

    #[test]
    fn heard_onsets_and_their_beats_run_past_the_rows() {
        // Rows to 100, the envelope to 130; its onsets come every 5 frames from 3, and from
        // 101 after the rows end. Re-tracking over the envelope found those onsets' beats.
        let onset_at = |t: usize| t % 5 == if t < 100 { 3 } else { 1 };
        let envelope: Vec<f32> = (0..130).map(|t| onset_at(t) as u8 as f32).collect();
        let rows: Vec<FeatureRow> = envelope[..100]
            .iter()
            .map(|&onset| {
                let mut row = [0.0; crate::features::FEATURE_DIM];
                row[ONSET.start] = onset;
                row
            })
            .collect();
        let retracked = Retracked {
            from: 0,
            until: 130,
            beats: (0..130).filter(|&t| onset_at(t)).collect(),
        };
        let w = window_features(heard(&rows, &envelope), 90, 60, Some(&retracked));
        for (t, row) in (90..).zip(&w) {
            // Past the envelope, onsets and beats are predicted from the bar before.
            let heard_at = if t < 130 { t } else { t - 20 };
            let on = onset_at(heard_at) as u8 as f32;
            assert_eq!(row[ONSET.start], on, "frame {t}: onset");
            assert_eq!(row[BEAT.start], on, "frame {t}: beat");
        }
    }
}
