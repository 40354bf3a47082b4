//! Quality of a dance and of its playback, for `pamd eval` and live mode's monitor.
//!
//! One file a metric: [`bas`] (beat alignment and its chance level), [`beat_f`] (beat
//! tracking's F-measure), [`pfc`] (EDGE's foot
//! contact), [`root_jitter`] (how hard and how fast the root accelerates), [`pelvis_flips`]
//! (one-frame snaps of the body's heading), [`diversity`],
//! [`plausibility`] (the pose prior's distances), [`tracking`] (a
//! robot recording against its limits and goals), [`robot_beats`] (BAS of what the robot
//! did), [`phase_lock`] (where in the beat the dance's events fall); [`dance`] runs them all
//! on one dance.
//! The numbers match `models/pamd/evaluate.py` (runtime/tests/eval_parity.rs checks them on
//! fixtures it wrote).

pub mod bas;
pub mod beat_f;
pub mod dance;
pub mod diversity;
pub mod error;
pub mod pelvis_flips;
pub mod pfc;
pub mod phase_lock;
pub mod plausibility;
pub mod robot_beats;
pub mod root_jitter;
pub mod tracking;

pub use dance::{DanceReport, evaluate, song_beats};
pub use error::EvalError;
pub use plausibility::{Plausibility, PoseScorer};
pub use tracking::{RobotRecording, TrackingReport};
