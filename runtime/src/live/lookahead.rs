//! Lookahead: the features of music not heard yet, predicted from the beat grid. Music
//! repeats by bars, so the frames one bar (four beats) back stand in for the frames ahead.

use crate::beat::retrack::Retracked;
use crate::features::{BEAT, FeatureRow};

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
/// Heard rows that `retracked` covers take its beats in place of the live tracker's, before
/// the prediction copies them.
pub fn window_features(
    heard: &[FeatureRow],
    start: usize,
    len: usize,
    beat_period_frames: Option<f64>,
    retracked: Option<&Retracked>,
) -> Vec<FeatureRow> {
    let from = start.min(heard.len().saturating_sub(HISTORY_FRAMES));
    let mut rows = heard[from..heard.len().min(start + len)].to_vec();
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
    extend_by_bars(&mut rows, start + len - from, beat_period_frames);
    rows.drain(..start - from);
    rows
}

/// How much heard music a prediction may draw on: 8 s, two bars at 60 BPM.
const HISTORY_FRAMES: usize = 240;

#[cfg(test)]
mod tests {
    use super::*;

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
        // Bars of 20 frames; the window starts 10 frames after the last heard row.
        let w = window_features(&heard, 110, 30, Some(5.0), None);
        assert_eq!(w.len(), 30);
        for (k, row) in w.iter().enumerate() {
            assert_eq!(row[0], ((110 + k) % 20) as f32, "row {}", 110 + k);
        }
        // Inside the heard rows it is the heard rows.
        let inside = window_features(&heard, 40, 30, Some(5.0), None);
        assert_eq!(inside[..], heard[40..70]);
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
        let w = window_features(&heard, 10, 120, Some(5.0), Some(&retracked));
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
}
