//! Live mode's threads, joined by bounded channels: audio (chunks at the feature rate) →
//! features and beats → generation (one window per hop, overlap inpainted) → the output
//! loop's [`HopBuffer`]. Nothing waits on the output loop; it never waits on them.

use super::generator::{GenerateError, WindowGenerator};
use super::hops::{HOP_SLOTS, Hop, HopBuffer, HopMessage};
use super::lookahead::window_features;
use super::plausibility::PlausibilityMonitor;
use crate::audio::live::{LiveAudio, LiveEvent};
use crate::features::StreamingExtractor;
use crate::features::{BEAT, FRAME_RATE, FeatureRow, events};
use crate::motion::beat_sync::BeatSync;
use crate::motion::{Pose, fk};
use crate::retarget::human::HumanFrame;
use crate::retarget::stance::StanceReference;
use crate::retarget::{LegMode, Options, Retargeter};
use crate::robot::Robot;
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, bounded};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How live mode hides the 2.5 s a window needs beyond the frames it adds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LiveMode {
    /// Dance in time with the music: the coming features are predicted from the beat grid.
    #[default]
    Lookahead,
    /// Dance on real features only, a fixed delay behind the music.
    Delay,
}

/// The least delay delay mode can keep: the 2.5 s a window needs beyond its new frames
/// plus the 56 frames (1.87 s) the streaming features run behind the audio
/// ([`crate::features::StreamingExtractor`]); generation time comes on top.
pub const MIN_DELAY_S: f64 = 2.5 + 56.0 / FRAME_RATE;

/// Live-mode settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveConfig {
    /// Lookahead or delay.
    pub mode: LiveMode,
    /// Delay mode: how far the dance plays behind the music, seconds.
    pub delay_s: f64,
    /// Lookahead mode: how long before a hop is due its window is generated, seconds
    /// (generation time plus margin).
    pub lead_s: f64,
    /// Leg mode of the retargeting.
    pub legs: LegMode,
    /// Retime each hop so its speed minima meet the window's beats; `None` keeps the model's
    /// timing.
    pub beat_sync: Option<BeatSync>,
}

impl LiveConfig {
    /// How far the dance plays behind the music, seconds: the delay in delay mode, none in
    /// lookahead.
    pub fn behind_music_s(&self) -> f64 {
        match self.mode {
            LiveMode::Delay => self.delay_s,
            LiveMode::Lookahead => 0.0,
        }
    }
}

impl Default for LiveConfig {
    fn default() -> Self {
        LiveConfig {
            mode: LiveMode::Lookahead,
            delay_s: 5.0,
            lead_s: 0.8,
            legs: LegMode::Stance,
            beat_sync: Some(BeatSync::default()),
        }
    }
}

/// Counters the threads update and the status line reads (all lock-free).
#[derive(Debug, Default)]
pub struct LiveStats {
    /// Tempo × 100, 0 until known.
    pub tempo_centi_bpm: AtomicU64,
    /// Beats announced by the tracker.
    pub beats: AtomicU64,
    /// Tracker confidence × 1000.
    pub confidence_milli: AtomicU64,
    /// Feature frames extracted.
    pub feature_frames: AtomicU64,
    /// Windows generated.
    pub windows: AtomicU64,
    /// Time the last window took, µs.
    pub last_generation_us: AtomicU64,
    /// Time between the last hop's arrival and when it was due, ms, + 1e6 (negative = late).
    pub headroom_ms_offset: AtomicU64,
    /// Frames the plausibility monitor scored.
    pub scored_frames: AtomicU64,
    /// Frames past the pose prior's threshold, as generated.
    pub implausible_frames: AtomicU64,
    /// Of those, frames pulled toward the last plausible pose.
    pub pulled_frames: AtomicU64,
    /// Beats in the hops beat sync retimed.
    pub sync_beats: AtomicU64,
    /// Of those, beats a speed minimum was moved onto (or already on).
    pub synced_beats: AtomicU64,
}

impl LiveStats {
    /// Headroom of the last hop, seconds (negative: it came late).
    pub fn headroom_s(&self) -> Option<f64> {
        match self.headroom_ms_offset.load(Ordering::Relaxed) {
            0 => None,
            v => Some((v as f64 - 1e6) / 1000.0),
        }
    }

    /// Tempo, BPM.
    pub fn tempo(&self) -> Option<f64> {
        match self.tempo_centi_bpm.load(Ordering::Relaxed) {
            0 => None,
            v => Some(v as f64 / 100.0),
        }
    }
}

/// The running threads and the output side.
#[derive(Debug)]
pub struct LivePipeline {
    /// Frames for the output loop ([`crate::playback::Targets`]).
    pub targets: HopBuffer,
    /// Shared counters.
    pub stats: Arc<LiveStats>,
    threads: Vec<JoinHandle<()>>,
    generation: JoinHandle<Vec<Pose>>,
}

impl LivePipeline {
    /// Wait for the threads (after the output loop is done and the audio has ended or the
    /// targets were dropped) and return the dance that was generated, frame by frame at
    /// 30 fps from the music's start (the human motion, before retargeting).
    pub fn join(self) -> Vec<Pose> {
        drop(self.targets);
        let dance = self.generation.join().unwrap_or_default();
        for t in self.threads {
            let _ = t.join();
        }
        dance
    }
}

/// Feature rows the first lookahead window waits for: 2 s, enough for a first tempo.
const FIRST_WINDOW_ROWS: usize = 60;

enum FeatureMessage {
    Rows(Vec<FeatureRow>),
    Done(Option<String>),
}

/// Start live mode: `audio` (not yet running) feeds the features thread, `generator` the
/// dance; `started` is the instant music time 0 is taken from.
pub fn start(
    audio: LiveAudio,
    generator: Box<dyn WindowGenerator>,
    robot: Robot,
    config: LiveConfig,
    started: Instant,
) -> std::io::Result<LivePipeline> {
    start_monitored(audio, generator, None, robot, config, started)
}

/// [`start`], with `monitor` scoring (and maybe pulling) each window's new frames in the
/// generation thread before they are retargeted.
pub fn start_monitored(
    audio: LiveAudio,
    generator: Box<dyn WindowGenerator>,
    monitor: Option<PlausibilityMonitor>,
    robot: Robot,
    config: LiveConfig,
    started: Instant,
) -> std::io::Result<LivePipeline> {
    let stats = Arc::new(LiveStats::default());
    let chunk = 512;
    let (audio_rx, audio_thread) = audio.spawn(chunk, 256, Duration::from_millis(5))?;
    let (rows_tx, rows_rx) = bounded::<FeatureMessage>(256);
    let (hops_tx, hops_rx) = bounded::<HopMessage>(HOP_SLOTS);
    let (recycle_tx, recycle_rx) = bounded::<Vec<f32>>(HOP_SLOTS * 2 + 2);
    let joints: Vec<String> = robot.joints.iter().map(|j| j.name.clone()).collect();
    let targets = HopBuffer::new(
        joints,
        FRAME_RATE,
        config.behind_music_s(),
        started,
        hops_rx,
        recycle_tx,
    );

    let s = Arc::clone(&stats);
    let features = std::thread::Builder::new()
        .name("pamd-live-features".into())
        .spawn(move || features_thread(&audio_rx, &rows_tx, &s))?;
    let s = Arc::clone(&stats);
    let generation = std::thread::Builder::new()
        .name("pamd-live-generate".into())
        .spawn(move || {
            let mut g = Generation {
                generator,
                monitor,
                robot,
                config,
                stats: s,
                started,
                recycle: recycle_rx,
                dance: Vec::new(),
            };
            g.run(&rows_rx, &hops_tx);
            g.dance
        })?;
    Ok(LivePipeline {
        targets,
        stats,
        threads: vec![audio_thread, features],
        generation,
    })
}

fn features_thread(
    audio: &Receiver<LiveEvent>,
    rows_tx: &Sender<FeatureMessage>,
    stats: &LiveStats,
) {
    let mut extractor = StreamingExtractor::new(Default::default());
    let mut rows = Vec::new();
    let mut beats = 0usize;
    let mut publish = |extractor: &StreamingExtractor, rows: &mut Vec<FeatureRow>| -> bool {
        let tracker = extractor.tracker();
        if let Some(bpm) = tracker.tempo() {
            stats
                .tempo_centi_bpm
                .store((bpm.0 * 100.0).round() as u64, Ordering::Relaxed);
        }
        beats = tracker.beats().len();
        stats.beats.store(beats as u64, Ordering::Relaxed);
        stats
            .confidence_milli
            .store((tracker.confidence() * 1000.0) as u64, Ordering::Relaxed);
        stats
            .feature_frames
            .store(extractor.emitted() as u64, Ordering::Relaxed);
        rows.is_empty()
            || rows_tx
                .send(FeatureMessage::Rows(std::mem::take(rows)))
                .is_ok()
    };
    loop {
        match audio.recv() {
            Ok(LiveEvent::Chunk(chunk)) => {
                if let Err(e) = extractor.push(&chunk.samples, &mut rows) {
                    let _ = rows_tx.send(FeatureMessage::Done(Some(e.to_string())));
                    return;
                }
                if !publish(&extractor, &mut rows) {
                    return;
                }
            }
            Ok(LiveEvent::Ended) | Err(_) => {
                let done = extractor.finish(&mut rows).err().map(|e| e.to_string());
                publish(&extractor, &mut rows);
                let _ = rows_tx.send(FeatureMessage::Done(done));
                return;
            }
            Ok(LiveEvent::Lost(why)) => {
                let _ = rows_tx.send(FeatureMessage::Done(Some(format!(
                    "audio input lost: {why}"
                ))));
                return;
            }
        }
    }
}

struct Generation {
    generator: Box<dyn WindowGenerator>,
    monitor: Option<PlausibilityMonitor>,
    robot: Robot,
    config: LiveConfig,
    stats: Arc<LiveStats>,
    started: Instant,
    recycle: Receiver<Vec<f32>>,
    /// Every pose delivered so far, in order.
    dance: Vec<Pose>,
}

impl Generation {
    fn run(&mut self, rows_rx: &Receiver<FeatureMessage>, hops_tx: &Sender<HopMessage>) {
        let window = self.generator.window_frames();
        let hop = window / 2;
        let delay_s = self.config.behind_music_s();
        let retargeter = Retargeter::new(
            &self.robot,
            Options {
                leg_mode: self.config.legs,
                ..Options::default()
            },
        );
        let joints = self.robot.joints.len();
        let mut rows: Vec<FeatureRow> = Vec::new();
        let mut ended: Option<Option<String>> = None;
        let mut previous: Vec<Pose> = Vec::new();
        let mut humans: Vec<HumanFrame> = Vec::new();
        let mut k = 0usize;
        loop {
            // Window k covers frames [k·hop, k·hop + window); it delivers all of them the
            // first time and its second half afterwards.
            let first_new = if k == 0 { 0 } else { k * hop + hop };
            let all_rows = k * hop + window;
            let due_s = first_new as f64 / FRAME_RATE + delay_s;
            // Delay mode waits for every row of the window. Lookahead starts the window
            // `lead_s` before its first new frame is due, on the rows heard by then (the
            // features run 1.87 s behind the audio), once there are enough for a tempo.
            loop {
                let heard = rows.len();
                let wait = match self.config.mode {
                    _ if heard >= all_rows || ended.is_some() => break,
                    LiveMode::Delay => Duration::from_secs(1),
                    LiveMode::Lookahead if heard < FIRST_WINDOW_ROWS => Duration::from_secs(1),
                    LiveMode::Lookahead => {
                        let start_s = due_s - self.config.lead_s;
                        let now_s = self.started.elapsed().as_secs_f64();
                        if now_s >= start_s {
                            break;
                        }
                        Duration::from_secs_f64(start_s - now_s)
                    }
                };
                match rows_rx.recv_timeout(wait) {
                    Ok(FeatureMessage::Rows(mut r)) => rows.append(&mut r),
                    Ok(FeatureMessage::Done(why)) => ended = Some(why),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => {
                        ended = Some(Some("the features thread stopped".into()));
                    }
                }
            }
            if let Some(Some(why)) = &ended {
                let _ = hops_tx.send(HopMessage::Done(Some(why.clone())));
                return;
            }
            if ended.is_some() && rows.len() <= first_new {
                let _ = hops_tx.send(HopMessage::Done(None));
                return;
            }
            let began = Instant::now();
            let period = self.stats.tempo().map(|bpm| 60.0 / bpm * FRAME_RATE);
            let features = window_features(&rows, k * hop, window, period);
            let keep = if k == 0 { &[][..] } else { &previous[hop..] };
            let mut poses = match self.generator.generate(&features, keep) {
                Ok(p) if p.len() == window => p,
                Ok(p) => {
                    let e = GenerateError::Shape {
                        expected: window,
                        got: p.len(),
                    };
                    let _ = hops_tx.send(HopMessage::Done(Some(e.to_string())));
                    return;
                }
                Err(e) => {
                    let _ = hops_tx.send(HopMessage::Done(Some(e.to_string())));
                    return;
                }
            };
            let from = if k == 0 { 0 } else { hop };
            if let Some(monitor) = &mut self.monitor {
                match monitor.check(&mut poses[from..]) {
                    Ok(v) => {
                        let s = &self.stats;
                        s.scored_frames
                            .fetch_add(v.scored as u64, Ordering::Relaxed);
                        s.implausible_frames
                            .fetch_add(v.implausible as u64, Ordering::Relaxed);
                        s.pulled_frames
                            .fetch_add(v.pulled as u64, Ordering::Relaxed);
                    }
                    Err(e) => {
                        let why = format!("plausibility monitor: {e}");
                        let _ = hops_tx.send(HopMessage::Done(Some(why)));
                        return;
                    }
                }
            }
            if let Some(sync) = &self.config.beat_sync {
                let (timed, s) = sync.apply(&poses[from..], &events(&features[from..], BEAT.start));
                poses[from..].copy_from_slice(&timed);
                let stats = &self.stats;
                stats
                    .sync_beats
                    .fetch_add(s.beats as u64, Ordering::Relaxed);
                stats
                    .synced_beats
                    .fetch_add(s.matched as u64, Ordering::Relaxed);
            }
            let fresh: Vec<HumanFrame> = poses[from..]
                .iter()
                .map(|p| HumanFrame::from_globals(&fk::forward(p)))
                .collect();
            humans.extend_from_slice(&fresh);
            let reference = StanceReference::from_frames(&humans);
            let mut angles = self.recycle.try_recv().unwrap_or_default();
            angles.clear();
            angles.resize(fresh.len() * joints, 0.0);
            for (h, out) in fresh.iter().zip(angles.chunks_mut(joints)) {
                retargeter.limited_frame(h, &reference, out);
            }
            let spent = began.elapsed();
            self.stats
                .last_generation_us
                .store(spent.as_micros() as u64, Ordering::Relaxed);
            self.stats.windows.fetch_add(1, Ordering::Relaxed);
            let headroom_ms = (due_s - self.started.elapsed().as_secs_f64()) * 1000.0;
            self.stats
                .headroom_ms_offset
                .store((headroom_ms + 1e6).max(1.0) as u64, Ordering::Relaxed);
            if hops_tx
                .send(HopMessage::Hop(Hop {
                    start_frame: from + k * hop,
                    angles,
                }))
                .is_err()
            {
                return;
            }
            self.dance.extend_from_slice(&poses[from..]);
            previous = poses;
            k += 1;
        }
    }
}
