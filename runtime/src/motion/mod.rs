//! Body motion: the SMPL skeleton, rotations, poses and the 151-float frame, forward
//! kinematics, foot contacts, resampling, axis conventions, and the dance-file readers.
//!
//! Conventions everywhere: glam `f32`, a z-up world, metres, radians. Retargeting,
//! playback and the model all take a [`Motion`] from here.

pub mod axes;
pub mod contacts;
pub mod fk;
pub mod frame;
pub mod io;
pub mod pose;
pub mod resample;
pub mod rig;
pub mod rotation;
pub mod skeleton;

pub use io::MotionError;
pub use pose::{Fps, Metadata, Motion, Pose, SourceSkeleton, Trimmed};
