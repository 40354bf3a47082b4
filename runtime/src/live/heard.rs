//! What the generation thread has heard of the music when it makes a hop.

use crate::features::FeatureRow;

/// The music heard so far.
#[derive(Debug, Clone, Copy)]
pub struct Heard<'a> {
    /// Finished feature rows, the first at frame [`Self::rows_from`].
    pub rows: &'a [FeatureRow],
    /// Frame of `rows[0]`: rows long behind the dance are let go, so an hour of music does
    /// not pile up.
    pub rows_from: usize,
    /// The onset envelope, which runs ahead of the rows (their onset column is its prefix):
    /// [`crate::features::StreamingExtractor::onset_envelope`].
    pub envelope: &'a [f32],
    /// The beat tracker's period, frames, once it has a tempo.
    pub beat_period_frames: Option<f64>,
    /// First frame of the music heard now ([`super::segments`]): its beats are re-tracked,
    /// and its tempo taken, from there on.
    pub since: usize,
}
