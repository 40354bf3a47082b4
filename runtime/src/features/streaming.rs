//! The streaming extractor: chunks of samples in, finished feature rows out.
//!
//! Every per-frame stage is the offline one (the same [`FrontEnd`]), so after warm-up the
//! rows equal [`Extractor::offline`](super::Extractor::offline)'s, with these exceptions,
//! each because librosa looks at the whole signal and a live stream cannot:
//! - the `top_db` floor of the log-mel (onset, MFCC) is 80 dB under the loudest value *so
//!   far*, not the song's loudest: identical once the stream has passed its peak level;
//! - onset peaks normalise the envelope by its maximum since the floor last rose (offline:
//!   over the whole signal), so they match offline's once the loudest frame has passed,
//!   provided the envelope's largest value comes after it;
//! - the chroma's CQT has a fixed tuning (A440 unless given), where offline estimates it
//!   from the whole signal as librosa does;
//! - the beat column comes from the causal [`BeatTracker`], not librosa's dynamic
//!   programme, which chooses each beat knowing all later ones. It marks each beat where
//!   offline's does, on the onset envelope's peak, which is
//!   [`TrackerConfig::onset_lag_frames`] after the beat time the tracker reports.
//!
//! A row is emitted [`StreamingExtractor::LATENCY_FRAMES`] frames plus the CQT's own
//! look-ahead after its frame centre (56 frames, 1.87 s, in all; checked by
//! tests/features_streaming.rs): chroma CENS smooths over 20 frames each side, and the
//! CQT's lowest octave frames 32768 samples around each centre. The onset envelope and the
//! beat tracker run ahead of that, with no delay.

use std::collections::{BTreeSet, VecDeque};

use super::{
    BEAT, CHROMA, FEATURE_DIM, FeatureError, FeatureRow, HOP, MFCC, N_MELS, N_MFCC, ONSET, PEAK,
    SAMPLE_RATE, cens, check_finite, mel, mfcc, onset, peaks,
};
use crate::rhythm::{BandOnsets, Beat, BeatTracker, TrackerConfig};
use crate::spectral::frontend::FrontEnd;

/// Live features, row by row.
#[derive(Debug)]
pub struct StreamingExtractor {
    front: FrontEnd,
    finished: bool,
    peak_db: f32,
    /// The previous log-mel frame, before the floor.
    prev_log_mel: Option<[f32; N_MELS]>,
    dct: mfcc::Mfcc,
    window: [f32; 2 * cens::HALF_WINDOW + 1],
    pick: peaks::PeakPick,
    /// Onset envelope, every frame known so far (frames 0.. ).
    env: Vec<f32>,
    /// The kick band's onset envelope (below ~230 Hz), the same frames.
    kick_env: Vec<f32>,
    env_max: f32,
    /// Log-mel frames the front end has produced.
    mel_frames: usize,
    /// Chroma frames the front end has produced.
    chroma_frames: usize,
    /// MFCCs of frames not yet emitted, first = frame `emitted`.
    mfccs: VecDeque<[f32; N_MFCC]>,
    /// Quantised chroma from frame `quant_base` on.
    quantised: VecDeque<[f32; 12]>,
    quant_base: usize,
    emitted: usize,
    next_peak_allowed: usize,
    tracker: BeatTracker,
    tracked: usize,
    /// Frames the beat column marks after the tracker's beat times: the tracker stamps a
    /// beat at the sound's onset, librosa's beat track (the offline column, and what the
    /// model was trained on) at the onset envelope's peak, this much later.
    beat_column_lag: f64,
    beat_frames: BTreeSet<usize>,
}

impl Default for StreamingExtractor {
    fn default() -> Self {
        Self::new(TrackerConfig::default())
    }
}

impl StreamingExtractor {
    /// Frames of look-ahead beyond the CQT's: the CENS smoothing half-window.
    pub const LATENCY_FRAMES: usize = cens::HALF_WINDOW;

    /// A stream with nothing heard yet, its beat column from a tracker made with `tracker`,
    /// its chroma tuned to A440.
    pub fn new(tracker: TrackerConfig) -> Self {
        Self::with_tuning(tracker, 0.0)
    }

    /// As [`new`](Self::new), with the chroma's CQT tuned `tuning` bins (of 36 an octave)
    /// from A440: a stream cannot estimate its tuning before it has heard the song.
    pub fn with_tuning(tracker: TrackerConfig, tuning: f64) -> Self {
        Self {
            front: FrontEnd::new(tuning),
            finished: false,
            peak_db: f32::NEG_INFINITY,
            prev_log_mel: None,
            dct: mfcc::Mfcc::new(N_MFCC, N_MELS),
            window: cens::smoothing_window(),
            pick: peaks::PeakPick::librosa_defaults(SAMPLE_RATE as f64, HOP),
            env: vec![0.0; onset::DELAY_FRAMES - 1],
            kick_env: vec![0.0; onset::DELAY_FRAMES - 1],
            env_max: 0.0,
            mel_frames: 0,
            chroma_frames: 0,
            mfccs: VecDeque::new(),
            quantised: VecDeque::new(),
            quant_base: 0,
            emitted: 0,
            next_peak_allowed: 0,
            beat_column_lag: tracker.onset_lag_frames,
            tracker: BeatTracker::new(tracker),
            tracked: 0,
            beat_frames: BTreeSet::new(),
        }
    }

    /// Feeds samples; appends every row that became final to `out`.
    pub fn push(&mut self, samples: &[f32], out: &mut Vec<FeatureRow>) -> Result<(), FeatureError> {
        check_finite(samples, self.front.samples())?;
        self.front.push(samples);
        self.drain(out);
        Ok(())
    }

    /// Ends the stream; appends the remaining rows (CENS zero-padded past the end, as offline).
    pub fn finish(&mut self, out: &mut Vec<FeatureRow>) -> Result<(), FeatureError> {
        if self.front.samples() == 0 {
            return Err(FeatureError::Empty);
        }
        self.front.finish();
        self.finished = true;
        self.drain(out);
        Ok(())
    }

    /// Restarts the beat tracker ([`BeatTracker::restart`]): the music stopped, and the
    /// next is another song.
    pub fn restart_tracking(&mut self) {
        self.tracker.restart();
    }

    /// The beat tracker fed by this stream's onset envelope and its kick and snare bands.
    pub fn tracker(&self) -> &BeatTracker {
        &self.tracker
    }

    /// The onset envelope of every frame heard so far, from frame 0. The emitted rows' onset
    /// column is its prefix; while streaming it runs 56 frames (1.87 s) ahead of them, and
    /// once finished it covers the song's frames. A value never changes once it is here.
    pub fn onset_envelope(&self) -> &[f32] {
        if self.finished {
            &self.env[..self.env.len().min(self.mel_frames.max(1))]
        } else {
            &self.env
        }
    }

    /// The onset envelope from frame `first` on (empty until it gets there): what is new to
    /// a reader who holds its first `first` frames.
    pub fn onset_envelope_from(&self, first: usize) -> &[f32] {
        self.onset_envelope().get(first..).unwrap_or_default()
    }

    /// The kick band's onset envelope (the beat tracker's low band) from frame `first`, the
    /// frames of [`Self::onset_envelope_from`].
    pub fn kick_envelope_from(&self, first: usize) -> &[f32] {
        self.kick_env.get(first..).unwrap_or_default()
    }

    /// Rows emitted so far.
    pub fn emitted(&self) -> usize {
        self.emitted
    }

    fn drain(&mut self, out: &mut Vec<FeatureRow>) {
        while let Some(frame) = self.front.next_log_mel() {
            self.take_log_mel(&frame);
        }
        while let Some(chroma) = self.front.next_chroma() {
            self.chroma_frames += 1;
            self.quantised.push_back(cens::quantise(&chroma));
        }
        while let Some(row) = self.next_row() {
            out.push(row);
        }
    }

    /// Runs the per-frame stages on a new log-mel frame.
    fn take_log_mel(&mut self, frame: &[f32; N_MELS]) {
        let t = self.mel_frames;
        self.mel_frames += 1;
        let frame_max = frame.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        if frame_max > self.peak_db {
            // Envelope values under the old floor are not comparable with later ones:
            // the peak normalisation restarts from this frame's difference on.
            self.peak_db = frame_max;
            self.env_max = 0.0;
        }
        let floor = self.peak_db - mel::TOP_DB;
        let log_mel = frame.map(|v| v.max(floor));
        // Both frames of the difference under the current floor, as offline has one floor.
        let bands = match &self.prev_log_mel {
            Some(prev) => BandOnsets::from_log_mel(&prev.map(|v| v.max(floor)), &log_mel),
            None => BandOnsets::ZERO,
        };
        self.env.push(bands.full);
        self.kick_env.push(bands.low);
        self.prev_log_mel = Some(*frame);
        self.env_max = self.env_max.max(self.env[t + onset::DELAY_FRAMES - 1]);
        // The envelope runs `DELAY_FRAMES - 1` frames ahead of the log-mel: feed the
        // tracker each value as soon as it exists (the leading padding as zeros).
        while self.tracked < self.env.len() {
            let onsets = if self.tracked + 1 == self.env.len() {
                bands
            } else {
                BandOnsets::ZERO
            };
            if let Some(Beat { frame, .. }) = self.tracker.push(onsets) {
                let marked = frame + self.beat_column_lag;
                self.beat_frames.insert(marked.round().max(0.0) as usize);
            }
            self.tracked += 1;
        }
        let mut coeffs = [0.0; N_MFCC];
        self.dct.apply(&log_mel, &mut coeffs);
        self.mfccs.push_back(coeffs);
    }

    fn next_row(&mut self) -> Option<FeatureRow> {
        let t = self.emitted;
        if t >= self.mel_frames.min(self.chroma_frames) {
            return None;
        }
        if !self.finished
            && (self.chroma_frames <= t + cens::HALF_WINDOW
                || self.mel_frames <= t + self.pick.lookahead())
        {
            return None;
        }
        let mut row = [0.0f32; FEATURE_DIM];
        row[ONSET.start] = self.env[t];
        row[MFCC].copy_from_slice(&self.mfccs.pop_front()?);
        let (base, q) = (self.quant_base as i64, &self.quantised);
        let c = cens::smooth_frame(
            |i| {
                usize::try_from(i - base)
                    .ok()
                    .and_then(|k| q.get(k).copied())
            },
            t as i64,
            &self.window,
        );
        row[CHROMA].copy_from_slice(&c);
        row[PEAK.start] = if self.is_peak(t) { 1.0 } else { 0.0 };
        row[BEAT.start] = if self.beat_frames.remove(&t) {
            1.0
        } else {
            0.0
        };
        self.beat_frames.retain(|&b| b > t);
        self.emitted += 1;
        while self.quant_base + cens::HALF_WINDOW < self.emitted {
            self.quantised.pop_front();
            self.quant_base += 1;
        }
        Some(row)
    }

    /// librosa's peak test on the envelope normalised by its extremes so far.
    fn is_peak(&mut self, t: usize) -> bool {
        if t < self.next_peak_allowed || self.env_max <= 0.0 {
            return false;
        }
        let known = self.mel_frames;
        let lo = t.saturating_sub(self.pick.pre_avg.max(self.pick.pre_max));
        let hi = (t + self.pick.post_avg.max(self.pick.post_max)).min(known);
        let x: Vec<f32> = peaks::normalise(&self.env[lo..hi], 0.0, self.env_max).collect();
        let peak = self.pick.is_peak(&x, t - lo);
        if peak {
            self.next_peak_allowed = t + self.pick.wait + 1;
        }
        peak
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::groove::Groove;

    #[test]
    fn the_beat_column_marks_each_tracked_beat_on_the_envelope_peak() {
        let groove = Groove {
            bpm: 120.0,
            bars: 4,
            rate_hz: SAMPLE_RATE,
        };
        let config = TrackerConfig::default();
        let mut stream = StreamingExtractor::new(config);
        let mut rows = Vec::new();
        for chunk in groove.render().chunks(HOP) {
            stream.push(chunk, &mut rows).expect("push");
        }
        stream.finish(&mut rows).expect("finish");
        let marked = crate::features::events(&rows, BEAT.start);
        let expected: Vec<usize> = stream
            .tracker()
            .beats()
            .iter()
            .map(|b| (b.frame + config.onset_lag_frames).round() as usize)
            .filter(|&f| f < rows.len())
            .collect();
        assert!(expected.len() >= 10, "{} beats", expected.len());
        assert_eq!(marked, expected);
    }
}
