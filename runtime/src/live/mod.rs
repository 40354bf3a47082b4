//! Live mode: the robot hears music and dances to it while it plays.
//!
//! [`pipeline::start`] runs audio capture (or a file played as live), streaming features and
//! beat tracking, and window-by-window generation on their own threads; its
//! [`hops::HopBuffer`] is the [`crate::playback::Targets`] the ordinary output loop
//! ([`crate::playback::Player`]) plays, so live and file playback share one safe loop (soft
//! start, limits, ease to rest, torque off).

pub mod config;
pub mod generator;
pub mod heard;
pub mod hop_maker;
pub mod hops;
pub mod idle;
pub mod lookahead;
pub mod loop_model;
pub mod model_windows;
pub mod pipeline;
pub mod plausibility;
pub mod presence;
pub mod replay;
pub mod seam;
pub mod segments;
pub mod stages;
pub mod status;

pub use config::{LiveConfig, LiveMode, MAX_DELAY_S, MAX_LATENCY_S, MIN_DELAY_S, SyncOn};
pub use generator::{GenerateError, WindowGenerator};
pub use heard::Heard;
pub use pipeline::{LivePipeline, LiveStats, start, start_monitored};
pub use plausibility::{PlausibilityMode, PlausibilityMonitor};
pub use stages::LiveError;
