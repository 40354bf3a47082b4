//! How late the robot moves after the music it hears: a click track is played, one joint
//! swings with a turning point on every click heard, and the servos' read-back says when the
//! joint really turned. The median delay is what `pamd live --latency-ms` takes back (docs/live.md,
//! "Latency").
//!
//! - [`clicks`]: the click track, and the clicks found in the input to the sample;
//! - [`probe`]: the swing, as the output loop's targets, phase-locked to the clicks heard;
//! - [`measure`]: the read-back's turning points against the clicks.

pub mod clicks;
pub mod measure;
pub mod probe;

pub use clicks::{ClickDetector, ClickTrack};
pub use measure::{Latency, measure};
pub use probe::ClickProbe;
