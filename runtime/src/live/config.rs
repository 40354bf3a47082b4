//! Live mode's settings: how it hides a window's latency, whose beats it syncs, and the rest.

use crate::features::FRAME_RATE;
use crate::retarget::LegMode;
use crate::retime::BeatSync;
use crate::rhythm::TrackerConfig;

/// How live mode hides the 2.5 s a window needs beyond the frames it adds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LiveMode {
    /// Dance in time with the music: the coming features are predicted from the beat grid.
    #[default]
    Lookahead,
    /// Dance on real features only, a fixed delay behind the music.
    Delay,
}

/// Whose kinematic beats beat sync moves onto the music's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum SyncOn {
    /// The robot's: the speed minima of its body retargeted from the dance, so the beats
    /// it shows land on the music's.
    #[default]
    Robot,
    /// The generated dance's own (its joints in the world, as BAS scores a dance); the robot
    /// keeps only some of them.
    Dance,
}

impl SyncOn {
    /// Beat sync's default bounds for timing this body: [`BeatSync::robot`]'s for the
    /// robot's, the dance's own ([`BeatSync::default`]) for the dance's.
    pub fn bounds(self) -> BeatSync {
        match self {
            SyncOn::Robot => BeatSync::robot(),
            SyncOn::Dance => BeatSync::default(),
        }
    }
}

/// The least delay delay mode can keep: the 2.5 s a window needs beyond its new frames
/// plus the 56 frames (1.87 s) the streaming features run behind the audio
/// ([`crate::features::StreamingExtractor`]); generation time comes on top.
pub const MIN_DELAY_S: f64 = 2.5 + 56.0 / FRAME_RATE;

/// The most latency `--latency-ms` takes back, seconds: a setup slower than this needs
/// fixing, not hiding.
pub const MAX_LATENCY_S: f64 = 1.0;

/// The most delay delay mode takes: past a minute the dance no longer goes with the music
/// the room hears, and the hop buffer would hold that much dance.
pub const MAX_DELAY_S: f64 = 60.0;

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
    /// Retime each hop so its speed minima meet the window's beats, within these bounds
    /// (by default [`SyncOn::bounds`] of `sync_on`); `None` keeps the model's timing.
    pub beat_sync: Option<BeatSync>,
    /// Whose speed minima beat sync moves.
    pub sync_on: SyncOn,
    /// The streaming beat tracker's settings.
    pub tracker: TrackerConfig,
    /// Re-track the heard beats with hindsight before each window ([`crate::rhythm::retrack`]).
    pub retrack_beats: bool,
    /// Carry each new window's gap to the frames played into its first frames
    /// ([`super::seam`]), so the dance does not jump at the hops.
    pub ease_seams: bool,
    /// The output loop's rate, ticks per second: sync on the robot plays each hop through
    /// the loop's rate limits at it ([`super::loop_model`]).
    pub loop_rate_hz: f64,
    /// How late the robot moves after the goals it is sent, seconds (`pamd
    /// calibrate-latency` measures it): every frame is sent this much earlier.
    pub latency_s: f64,
}

impl LiveConfig {
    /// How far the frames sent play behind the music, seconds: the delay in delay mode, none
    /// in lookahead, less the robot's latency in both (negative: ahead of the music).
    pub fn behind_music_s(&self) -> f64 {
        let behind = match self.mode {
            LiveMode::Delay => self.delay_s,
            LiveMode::Lookahead => 0.0,
        };
        behind - self.latency_s
    }
}

impl Default for LiveConfig {
    fn default() -> Self {
        LiveConfig {
            mode: LiveMode::Lookahead,
            delay_s: 5.0,
            lead_s: 0.8,
            legs: LegMode::Stance,
            beat_sync: Some(SyncOn::default().bounds()),
            sync_on: SyncOn::default(),
            tracker: TrackerConfig::default(),
            retrack_beats: true,
            ease_seams: true,
            loop_rate_hz: crate::playback::PlayConfig::default().rate_hz,
            latency_s: 0.0,
        }
    }
}
