//! Live mode's middle stages as state machines that own no thread and read no clock: the
//! features stage (audio in, heard music out) and the generation stage (heard music in,
//! one hop at a time out, each window started when the music time it is given says so).
//! The threaded pipeline ([`super::pipeline`]) drives them on the music clock, the replay
//! ([`super::replay`]) on music time computed from the samples delivered; both run the same
//! decisions on the same messages.

use std::borrow::BorrowMut;

use super::Heard;
use super::config::{LiveConfig, LiveMode};
use super::hop_maker::{HopError, HopMaker, HopReport};
use super::presence::{InputLevel, Presence, PresenceGate, Transition};
use super::segments::Segments;
use crate::features::{FRAME_RATE, FeatureError, FeatureRow, StreamingExtractor};
use crate::motion::Pose;
use crate::rhythm::{Bpm, TrackerConfig};

/// Feature rows the first lookahead window waits for: 2 s, enough for a first tempo.
const FIRST_WINDOW_ROWS: usize = 60;

/// Feature rows kept behind the latest: 60 s, far more than a window and the bars it
/// predicts from ([`super::lookahead`]) reach back. Older ones are let go, 60 s at a time.
const ROWS_KEPT: usize = 1800;

/// What the features stage heard since its last update.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HeardUpdate {
    /// Feature rows that became final.
    pub rows: Vec<FeatureRow>,
    /// The onset envelope's new frames (it runs ahead of the rows).
    pub envelope: Vec<f32>,
    /// The beat tracker's tempo, once it has one.
    pub tempo: Option<Bpm>,
    /// Beats the tracker has announced, in all.
    pub beats: usize,
    /// The tracker's confidence, 0 to 1.
    pub confidence: f64,
    /// Feature rows emitted, in all.
    pub frames: usize,
    /// Whether music is playing, after this update.
    pub presence: Presence,
    /// The changes of presence in this update, in order.
    pub changes: Vec<Transition>,
    /// The input's level and pulse.
    pub level: InputLevel,
}

impl HeardUpdate {
    /// Whether it carries music (rows or envelope), a change of presence, or a new tempo
    /// beside `tempo`.
    pub fn is_news(&self, tempo: Option<Bpm>) -> bool {
        !self.rows.is_empty()
            || !self.envelope.is_empty()
            || !self.changes.is_empty()
            || self.tempo != tempo
    }
}

/// Why live mode stopped before the music ended.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The audio could not be turned into features.
    #[error("features: {0}")]
    Features(#[from] FeatureError),
    /// The audio source failed.
    #[error("audio input lost: {0}")]
    AudioLost(String),
    /// The features thread ended without saying why.
    #[error("the features thread stopped")]
    FeaturesStopped,
    /// The generation thread ended without saying why.
    #[error("the generation thread stopped")]
    GenerationStopped,
    /// A hop could not be made.
    #[error("hop {hop}: {source}")]
    Hop {
        /// Which hop.
        hop: usize,
        /// Why.
        source: HopError,
    },
}

/// Audio at the feature rate in, heard music out: the streaming extractor, its beat
/// tracker, and the presence gates ([`super::presence`]). When the music stops the tracker
/// restarts, so the next song's tempo is found afresh.
#[derive(Debug)]
pub struct FeatureStage {
    extractor: StreamingExtractor,
    gate: PresenceGate,
    rows: Vec<FeatureRow>,
    envelope_sent: usize,
}

impl FeatureStage {
    /// A stage whose beat tracker runs with `tracker`.
    pub fn new(tracker: TrackerConfig) -> Self {
        FeatureStage {
            extractor: StreamingExtractor::new(tracker),
            gate: PresenceGate::default(),
            rows: Vec::new(),
            envelope_sent: 0,
        }
    }

    /// Hear `samples` (mono, [`crate::features::SAMPLE_RATE`]).
    pub fn push(&mut self, samples: &[f32]) -> Result<HeardUpdate, FeatureError> {
        self.extractor.push(samples, &mut self.rows)?;
        Ok(self.update(samples))
    }

    /// The stream ended: the last rows.
    pub fn finish(&mut self) -> Result<HeardUpdate, FeatureError> {
        self.extractor.finish(&mut self.rows)?;
        Ok(self.update(&[]))
    }

    fn update(&mut self, samples: &[f32]) -> HeardUpdate {
        let envelope = self
            .extractor
            .onset_envelope_from(self.envelope_sent)
            .to_vec();
        let kick = self.extractor.kick_envelope_from(self.envelope_sent);
        self.gate.push_envelope(&envelope, kick);
        self.envelope_sent += envelope.len();
        let mut changes = Vec::new();
        self.gate.push_samples(samples, &mut changes);
        if changes.last().is_some_and(|c| !c.to.is_music()) {
            self.extractor.restart_tracking();
        }
        let tracker = self.extractor.tracker();
        HeardUpdate {
            rows: std::mem::take(&mut self.rows),
            envelope,
            tempo: tracker.tempo(),
            beats: tracker.beats().len(),
            confidence: tracker.confidence(),
            frames: self.extractor.emitted(),
            presence: self.gate.presence(),
            changes,
            level: self.gate.level(),
        }
    }

    /// The beat tracker, with every beat it announced.
    pub fn tracker(&self) -> &crate::rhythm::BeatTracker {
        self.extractor.tracker()
    }
}

/// What the generation stage does next.
#[derive(Debug)]
pub enum Next {
    /// Wait for more music, at most this many seconds, then ask again.
    Wait(f64),
    /// Make the next hop now ([`GenerationStage::make`]).
    Make,
    /// Stop: the music ended and every frame is made, or live mode failed.
    Done(Result<(), LiveError>),
}

/// Heard music in, hops out: when to start each window, and the hop maker that makes it.
/// `M` is the [`HopMaker`] or a borrow of one.
#[derive(Debug)]
pub struct GenerationStage<M> {
    maker: M,
    config: LiveConfig,
    /// Feature rows heard, the first at frame `rows_from`.
    rows: Vec<FeatureRow>,
    rows_from: usize,
    envelope: Vec<f32>,
    tempo: Option<Bpm>,
    segments: Segments,
    ended: Option<Result<(), LiveError>>,
}

impl<M: BorrowMut<HopMaker>> GenerationStage<M> {
    /// A stage making hops with `maker` under `config`'s mode, lead and delay.
    pub fn new(maker: M, config: LiveConfig) -> Self {
        GenerationStage {
            maker,
            config,
            rows: Vec::new(),
            rows_from: 0,
            envelope: Vec::new(),
            tempo: None,
            segments: Segments::default(),
            ended: None,
        }
    }

    /// Take in what the features stage heard.
    pub fn hear(&mut self, update: HeardUpdate) {
        let HeardUpdate {
            mut rows,
            mut envelope,
            tempo,
            changes,
            ..
        } = update;
        self.rows.append(&mut rows);
        if self.rows.len() > 2 * ROWS_KEPT {
            self.rows.drain(..ROWS_KEPT);
            self.rows_from += ROWS_KEPT;
        }
        self.envelope.append(&mut envelope);
        // The tracker restarts when the music stops: its last tempo is the last song's.
        if tempo.is_some() || changes.iter().any(|c| !c.to.is_music()) {
            self.tempo = tempo;
        }
        self.segments
            .hear(self.envelope.len(), self.tempo, &changes);
    }

    /// Where the music heard now began ([`Segments`]).
    pub fn segments(&self) -> &Segments {
        &self.segments
    }

    /// The music ended (`Ok`) or its stages failed; the first end counts.
    pub fn end(&mut self, result: Result<(), LiveError>) {
        self.ended.get_or_insert(result);
    }

    /// Whether the music has ended.
    pub fn ended(&self) -> bool {
        self.ended.is_some()
    }

    /// Feature rows heard so far.
    pub fn rows_heard(&self) -> usize {
        self.rows_from + self.rows.len()
    }

    /// The hop maker.
    pub fn maker(&self) -> &HopMaker {
        self.maker.borrow()
    }

    /// Music time at which hop `k`'s first new frame is due to play, seconds.
    pub fn due_s(&self, k: usize) -> f64 {
        self.maker().first_new_frame(k) as f64 / FRAME_RATE + self.config.behind_music_s()
    }

    /// What to do at music time `now_s`. Delay mode waits for every row of the next window;
    /// lookahead starts it `lead_s` before its first new frame is due, on the rows heard by
    /// then, once there are enough for a tempo.
    pub fn next(&mut self, now_s: f64) -> Next {
        let maker = self.maker.borrow();
        let k = maker.next_hop();
        let first_new = maker.first_new_frame(k);
        let needed = maker.rows_needed(k);
        let heard = self.rows_heard();
        let wait = match self.config.mode {
            _ if heard >= needed || self.ended.is_some() => None,
            LiveMode::Delay => Some(1.0),
            LiveMode::Lookahead if heard < FIRST_WINDOW_ROWS => Some(1.0),
            LiveMode::Lookahead => {
                let start_s = self.due_s(k) - self.config.lead_s;
                (now_s < start_s).then_some(start_s - now_s)
            }
        };
        if let Some(wait) = wait {
            return Next::Wait(wait);
        }
        match self.ended.take() {
            Some(Err(e)) => Next::Done(Err(e)),
            Some(Ok(())) if heard <= first_new => {
                self.ended = Some(Ok(()));
                Next::Done(Ok(()))
            }
            ended => {
                self.ended = ended;
                Next::Make
            }
        }
    }

    /// Make the next hop from the music heard: its poses go onto `dance` (every pose made so
    /// far), its servo angles into `angles`.
    pub fn make(
        &mut self,
        dance: &mut Vec<Pose>,
        angles: &mut Vec<f32>,
    ) -> Result<HopReport, LiveError> {
        let heard = Heard {
            rows: &self.rows,
            rows_from: self.rows_from,
            envelope: &self.envelope,
            beat_period_frames: self.tempo.map(beat_period_frames),
            since: self.segments.start(),
        };
        let maker = self.maker.borrow_mut();
        let hop = maker.next_hop();
        maker
            .make(heard, dance, angles)
            .map_err(|source| LiveError::Hop { hop, source })
    }
}

/// A tempo to 0.01 BPM, BPM × 100 rounded: what the status line shows and the hops use.
pub(crate) fn centi_bpm(tempo: Bpm) -> u64 {
    (tempo.0 * 100.0).round() as u64
}

/// The beat period of `tempo` to 0.01 BPM ([`centi_bpm`]), frames.
fn beat_period_frames(tempo: Bpm) -> f64 {
    60.0 / (centi_bpm(tempo) as f64 / 100.0) * FRAME_RATE
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::live::{GenerateError, WindowGenerator};

    struct Still;

    impl WindowGenerator for Still {
        fn window_frames(&self) -> usize {
            150
        }

        fn generate(
            &mut self,
            _features: &[FeatureRow],
            keep: &[Pose],
        ) -> Result<Vec<Pose>, GenerateError> {
            let mut out = keep.to_vec();
            out.resize(150, Pose::standing());
            Ok(out)
        }
    }

    fn stage(mode: LiveMode) -> GenerationStage<HopMaker> {
        let config = LiveConfig {
            mode,
            beat_sync: None,
            ..LiveConfig::default()
        };
        let robot = crate::robot::load("op3").expect("op3");
        GenerationStage::new(HopMaker::new(Box::new(Still), None, robot, &config), config)
    }

    fn rows(n: usize) -> HeardUpdate {
        HeardUpdate {
            rows: vec![[0.0; crate::features::FEATURE_DIM]; n],
            envelope: vec![0.0; n],
            ..HeardUpdate::default()
        }
    }

    #[test]
    fn delay_mode_waits_for_every_row_of_a_window() {
        let mut s = stage(LiveMode::Delay);
        let needed = s.maker().rows_needed(0);
        s.hear(rows(needed - 1));
        assert!(matches!(s.next(100.0), Next::Wait(_)));
        s.hear(rows(1));
        assert!(matches!(s.next(0.0), Next::Make));
    }

    #[test]
    fn lookahead_starts_its_lead_before_the_hop_is_due() {
        let mut s = stage(LiveMode::Lookahead);
        s.hear(rows(FIRST_WINDOW_ROWS));
        let start = s.due_s(0) - LiveConfig::default().lead_s;
        match s.next(start - 0.25) {
            Next::Wait(w) => assert!((w - 0.25).abs() < 1e-9, "{w}"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(s.next(start), Next::Make));
    }

    #[test]
    fn an_error_ends_it_at_once_and_an_end_only_once_every_frame_is_made() {
        let mut s = stage(LiveMode::Delay);
        s.end(Err(LiveError::AudioLost("unplugged".into())));
        assert!(matches!(
            s.next(0.0),
            Next::Done(Err(LiveError::AudioLost(_)))
        ));

        let mut s = stage(LiveMode::Delay);
        s.hear(rows(200));
        s.end(Ok(()));
        let (mut dance, mut angles) = (Vec::new(), Vec::new());
        while let Next::Make = s.next(0.0) {
            s.make(&mut dance, &mut angles).expect("hop");
        }
        assert!(dance.len() >= 200, "{}", dance.len());
        assert!(matches!(s.next(0.0), Next::Done(Ok(()))));
    }
}
