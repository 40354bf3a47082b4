//! The `pamd` runtime: everything between music in and servo goals out.
//!
//! - [`bus`]: servo protocol clients, the serial backend, simulated servos that speak the real
//!   protocols;
//! - [`audio`]: music in (decoding, live capture, resampling to the feature rate);
//! - [`features`]: EDGE's 35 music features, offline and streaming; [`beat`]: the online beat
//!   tracker for live mode;
//! - [`motion`]: the SMPL skeleton, forward kinematics and the dance-file readers;
//! - [`robot`]: robot descriptions, limits and calibration; [`units`]: angle and length types;
//! - [`model`]: the shipped ONNX models (tract) behind typed interfaces; [`sampler`]: DDIM
//!   with guidance and long dances, song features to a [`motion::Motion`];
//! - [`retarget`]: SMPL motion onto a robot's joints, inside its limits;
//! - [`playback`]: the fixed-rate output loop that plays a trajectory on a bus;
//! - [`live`]: live mode's threads: music in, windows generated, frames to the output loop;
//! - [`latency`]: how late the robot moves after the music it hears (`pamd calibrate-latency`);
//! - [`render`]: pictures of a dance and its robot (PNG, GIF, HTML);
//! - [`eval`]: how good a dance is (beat alignment, foot contact, diversity, plausibility) and
//!   how well a robot played it.
#![warn(missing_docs)]

pub mod audio;
pub mod bus;
pub mod cli;
pub mod clock;
pub mod eval;
pub mod features;
pub mod latency;
pub mod live;
pub mod model;
pub mod motion;
pub mod npy;
pub mod playback;
pub mod render;
pub mod retarget;
pub mod retime;
pub mod rhythm;
pub mod robot;
pub mod sampler;
pub mod spectral;
pub mod units;
