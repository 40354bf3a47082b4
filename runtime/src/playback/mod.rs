//! Playback: a retargeted trajectory onto a servo bus at a fixed rate, safely started and
//! stopped, with what was sent recorded.

pub mod health;
pub mod loop_clock;
pub mod music;
pub mod player;
pub mod read_pace;
pub mod realtime;
pub mod record;
pub mod record_stream;
pub mod resident;
pub mod stats;
pub mod targets;
pub mod vitals;

pub use health::{Fault, HealthLimits};
pub use loop_clock::{FaultAt, LoopClock, SimWallClock, VirtualClock, WallClock};
pub use player::{EndReason, Hooks, LoopProgress, PlayConfig, PlayError, PlayReport, Player};
pub use record::Recording;
pub use targets::{Target, Targets};
