//! Live mode's threads, joined by bounded channels: audio (chunks at the feature rate) →
//! features and beats ([`FeatureStage`]) → generation ([`GenerationStage`]: one window per
//! hop, overlap inpainted) → the output loop's [`HopBuffer`], all on one [`MusicClock`].
//! Nothing waits on the output loop; it never waits on them. State and errors travel as
//! messages.

use super::config::LiveConfig;
use super::generator::WindowGenerator;
use super::hop_maker::{HopMaker, HopReport};
use super::hops::{HOP_SLOTS, Hop, HopBuffer, HopMessage};
use super::idle::IdleCycle;
use super::plausibility::PlausibilityMonitor;
use super::presence::{Presence, Transition};
use super::stages::{FeatureStage, GenerationStage, HeardUpdate, LiveError, Next, centi_bpm};
use crate::audio::live::{LiveAudio, LiveEvent};
use crate::clock::MusicClock;
use crate::features::FRAME_RATE;
use crate::motion::Pose;
use crate::rhythm::TrackerConfig;
use crate::robot::Robot;
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, bounded};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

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
    /// Whether music is playing ([`Presence::code`]).
    pub presence: AtomicU64,
    /// Changes of presence, in all.
    pub presence_changes: AtomicU64,
    /// The input's RMS level, hundredths of a dB above -200 dBFS.
    pub level_centi_db: AtomicU64,
    /// Samples at full scale, in all.
    pub clipped_samples: AtomicU64,
    /// Segments of heard music begun after the first: songs after silence, tempo changes.
    pub segments: AtomicU64,
}

impl LiveStats {
    /// Headroom of the last hop, seconds (negative: it came late).
    pub fn headroom_s(&self) -> Option<f64> {
        match self.headroom_ms_offset.load(Ordering::Relaxed) {
            0 => None,
            v => Some((v as f64 - 1e6) / 1000.0),
        }
    }

    /// Whether music is playing.
    pub fn presence(&self) -> Presence {
        Presence::from_code(self.presence.load(Ordering::Relaxed))
    }

    /// The input's RMS level, dBFS.
    pub fn level_db(&self) -> f64 {
        self.level_centi_db.load(Ordering::Relaxed) as f64 / 100.0 - 200.0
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
    /// 30 fps from the music's start (the human motion, before retargeting; its first
    /// [`DANCE_KEPT`] frames).
    pub fn join(self) -> Vec<Pose> {
        drop(self.targets);
        let dance = self.generation.join().unwrap_or_default();
        for t in self.threads {
            let _ = t.join();
        }
        dance
    }
}

/// What the features thread sends the generation thread.
enum FeatureMessage {
    /// Music heard.
    Heard(HeardUpdate),
    /// The audio ended (`Ok`) or failed.
    Ended(Result<(), LiveError>),
}

/// Start live mode: `audio` (not yet running) feeds the features thread, `generator` the
/// dance; `music` reads music time (0: when the audio starts).
pub fn start(
    audio: LiveAudio,
    generator: Box<dyn WindowGenerator>,
    robot: Robot,
    config: LiveConfig,
    music: MusicClock,
) -> std::io::Result<LivePipeline> {
    start_monitored(audio, generator, None, robot, config, music)
}

/// [`start`], with `monitor` scoring (and maybe pulling) each window's new frames in the
/// generation thread before they are retargeted.
pub fn start_monitored(
    audio: LiveAudio,
    generator: Box<dyn WindowGenerator>,
    monitor: Option<PlausibilityMonitor>,
    robot: Robot,
    config: LiveConfig,
    music: MusicClock,
) -> std::io::Result<LivePipeline> {
    let stats = Arc::new(LiveStats::default());
    let chunk = 512;
    let (audio_rx, audio_thread) = audio.spawn(chunk, 256, Duration::from_millis(5))?;
    let (rows_tx, rows_rx) = bounded::<FeatureMessage>(256);
    let (hops_tx, hops_rx) = bounded::<HopMessage>(HOP_SLOTS);
    let (recycle_tx, recycle_rx) = bounded::<Vec<f32>>(HOP_SLOTS * 2 + 2);
    let (changes_tx, changes_rx) = bounded::<Transition>(PRESENCE_SLOTS);
    let joints: Vec<String> = robot.joints.iter().map(|j| j.name.clone()).collect();
    let targets = HopBuffer::new(
        joints,
        FRAME_RATE,
        config.behind_music_s(),
        music.clone(),
        hops_rx,
        recycle_tx,
    )
    .with_presence(IdleCycle::new(&robot, config.legs), changes_rx);

    let s = Arc::clone(&stats);
    let features = std::thread::Builder::new()
        .name("pamd-live-features".into())
        .spawn(move || features_thread(&audio_rx, &rows_tx, &changes_tx, &s, config.tracker))?;
    let s = Arc::clone(&stats);
    let generation = std::thread::Builder::new()
        .name("pamd-live-generate".into())
        .spawn(move || {
            let maker = HopMaker::new(generator, monitor, robot, &config);
            let mut g = Generation {
                stage: GenerationStage::new(maker, config),
                stats: s,
                music,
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

/// Frames of the generated dance kept for [`LivePipeline::join`]: the first ten minutes, so
/// a robot left dancing for hours does not pile up its dance in memory.
const DANCE_KEPT: usize = 10 * 60 * FRAME_RATE as usize;

/// Presence changes in flight to the output side at once; the gates hold each state for a
/// third of a second at least, so the output loop takes them long before this fills.
const PRESENCE_SLOTS: usize = 16;

fn features_thread(
    audio: &Receiver<LiveEvent>,
    rows_tx: &Sender<FeatureMessage>,
    changes_tx: &Sender<Transition>,
    stats: &LiveStats,
    tracker: TrackerConfig,
) {
    let mut stage = FeatureStage::new(tracker);
    let mut tempo = None;
    // Publish the counters; send the update if it carries news. False once the generation
    // thread has gone.
    let mut publish = |update: HeardUpdate| -> bool {
        let bpm = update.tempo.map_or(0, centi_bpm);
        stats.tempo_centi_bpm.store(bpm, Ordering::Relaxed);
        for &change in &update.changes {
            // Full only if the output loop has stopped taking them: it has ended.
            let _ = changes_tx.try_send(change);
            stats.presence_changes.fetch_add(1, Ordering::Relaxed);
        }
        stats
            .presence
            .store(update.presence.code(), Ordering::Relaxed);
        stats.level_centi_db.store(
            ((f64::from(update.level.rms_db) + 200.0).max(0.0) * 100.0) as u64,
            Ordering::Relaxed,
        );
        stats
            .clipped_samples
            .store(update.level.clipped, Ordering::Relaxed);
        stats.beats.store(update.beats as u64, Ordering::Relaxed);
        stats
            .confidence_milli
            .store((update.confidence * 1000.0) as u64, Ordering::Relaxed);
        stats
            .feature_frames
            .store(update.frames as u64, Ordering::Relaxed);
        let news = update.is_news(tempo);
        tempo = update.tempo;
        !news || rows_tx.send(FeatureMessage::Heard(update)).is_ok()
    };
    let end = loop {
        match audio.recv() {
            Ok(LiveEvent::Chunk(chunk)) => match stage.push(&chunk.samples) {
                Ok(update) => {
                    if !publish(update) {
                        return;
                    }
                }
                Err(e) => break Err(e.into()),
            },
            Ok(LiveEvent::Ended) | Err(_) => match stage.finish() {
                Ok(update) => {
                    publish(update);
                    break Ok(());
                }
                Err(e) => break Err(e.into()),
            },
            Ok(LiveEvent::Lost(why)) => break Err(LiveError::AudioLost(why)),
        }
    };
    let _ = rows_tx.send(FeatureMessage::Ended(end));
}

/// The generation thread: the generation stage on the music clock, its hops to the output
/// side.
struct Generation {
    stage: GenerationStage<HopMaker>,
    stats: Arc<LiveStats>,
    music: MusicClock,
    recycle: Receiver<Vec<f32>>,
    /// Every pose delivered so far, in order.
    dance: Vec<Pose>,
}

impl Generation {
    fn run(&mut self, rows_rx: &Receiver<FeatureMessage>, hops_tx: &Sender<HopMessage>) {
        // The first hop, held back until the second is made ([`holds_first_hop`]).
        let mut first: Option<Hop> = None;
        let send = |first: &mut Option<Hop>, message: HopMessage| {
            first
                .take()
                .is_none_or(|hop| hops_tx.send(HopMessage::Hop(hop)).is_ok())
                && hops_tx.send(message).is_ok()
        };
        loop {
            match self.stage.next(self.music.now_s()) {
                Next::Wait(seconds) => match rows_rx.recv_timeout(Duration::from_secs_f64(seconds))
                {
                    Ok(FeatureMessage::Heard(update)) => {
                        self.stage.hear(update);
                        self.stats
                            .segments
                            .store(self.stage.segments().changes() as u64, Ordering::Relaxed);
                    }
                    Ok(FeatureMessage::Ended(end)) => self.stage.end(end),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => {
                        self.stage.end(Err(LiveError::FeaturesStopped));
                    }
                },
                Next::Done(end) => {
                    send(&mut first, HopMessage::Done(end));
                    return;
                }
                Next::Make => {
                    let k = self.stage.maker().next_hop();
                    let due_s = self.stage.due_s(k);
                    let began = Instant::now();
                    let mut angles = self.recycle.try_recv().unwrap_or_default();
                    let report = match self.stage.make(&mut self.dance, &mut angles) {
                        Ok(r) => r,
                        Err(e) => {
                            send(&mut first, HopMessage::Done(Err(e)));
                            return;
                        }
                    };
                    self.dance.truncate(DANCE_KEPT);
                    let spent = began.elapsed();
                    self.count(&report, spent, due_s);
                    let hop = Hop {
                        start_frame: report.start_frame,
                        angles,
                    };
                    let next_in_s = self.stage.due_s(k + 1) - self.music.now_s();
                    if holds_first_hop(k, next_in_s, spent.as_secs_f64()) {
                        first = Some(hop);
                        continue;
                    }
                    if !send(&mut first, HopMessage::Hop(hop)) {
                        return;
                    }
                }
            }
        }
    }

    /// The counters of a hop that took `spent` and is due at music time `due_s`.
    fn count(&self, report: &HopReport, spent: Duration, due_s: f64) {
        let s = &self.stats;
        let v = report.verdict;
        s.scored_frames
            .fetch_add(v.scored as u64, Ordering::Relaxed);
        s.implausible_frames
            .fetch_add(v.implausible as u64, Ordering::Relaxed);
        s.pulled_frames
            .fetch_add(v.pulled as u64, Ordering::Relaxed);
        s.sync_beats
            .fetch_add(report.synced.beats as u64, Ordering::Relaxed);
        s.synced_beats
            .fetch_add(report.synced.matched as u64, Ordering::Relaxed);
        s.last_generation_us
            .store(spent.as_micros() as u64, Ordering::Relaxed);
        s.windows.fetch_add(1, Ordering::Relaxed);
        let headroom_ms = (due_s - self.music.now_s()) * 1000.0;
        s.headroom_ms_offset
            .store((headroom_ms + 1e6).max(1.0) as u64, Ordering::Relaxed);
    }
}

/// Whether the generation thread holds hop `k` back until the next one is made, the next
/// being due `next_in_s` from now and the hop having taken `spent_s`. Lookahead's first
/// window is ready only as the music reaches its last frames, so the second hop is due at
/// once: sent as it came, the dance would start and then stall for that hop. Held back,
/// the dance starts that much later and plays on. Only the first hop can wait: its frames
/// are not playing yet.
fn holds_first_hop(k: usize, next_in_s: f64, spent_s: f64) -> bool {
    k == 0 && next_in_s < 2.0 * spent_s
}

#[cfg(test)]
mod tests {
    use super::holds_first_hop;

    #[test]
    fn only_a_first_hop_whose_successor_is_due_at_once_is_held_back() {
        // Lookahead: the second hop is due 0.08 s after the first is made, in 0.2 s.
        assert!(holds_first_hop(0, 0.08, 0.2));
        // Already late, it is still held: the dance has not started.
        assert!(holds_first_hop(0, -0.1, 0.2));
        // Delay mode: seconds to spare.
        assert!(!holds_first_hop(0, 3.1, 0.2));
        // A later hop is sent however late the next: its frames are playing.
        assert!(!holds_first_hop(1, 0.08, 0.2));
    }
}
