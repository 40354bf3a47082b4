//! A body pose, a motion (poses at a frame rate) and what is known about where it came from.

use std::time::Duration;

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use super::skeleton::{JOINTS, Y_UP_TO_Z_UP};

/// A frame rate in frames per second, within [`Fps::MIN`]..=[`Fps::MAX`].
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize, Deserialize)]
#[serde(try_from = "f64", into = "f64")]
pub struct Fps(f64);

/// A frame rate outside the range pamd plays.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("frame rate {0} fps is outside the {min}-{max} fps pamd plays", min = Fps::MIN.0, max = Fps::MAX.0)]
pub struct InvalidFps(pub f64);

impl Fps {
    /// The project's motion rate, part of its motion contract: 30 frames per second.
    pub const CONTRACT: Fps = Fps(30.0);
    /// The lowest rate accepted: below it a few frames claim hours, and resampling them to
    /// the output loop's rate would allocate without bound (1e-6 fps asked for 7 TB).
    pub const MIN: Fps = Fps(1.0);
    /// The highest rate accepted, above any motion capture system's.
    pub const MAX: Fps = Fps(10_000.0);

    /// A frame rate, if `frames_per_second` is within [`Fps::MIN`]..=[`Fps::MAX`].
    pub fn new(frames_per_second: f64) -> Result<Self, InvalidFps> {
        if (Self::MIN.0..=Self::MAX.0).contains(&frames_per_second) {
            Ok(Self(frames_per_second))
        } else {
            Err(InvalidFps(frames_per_second))
        }
    }

    /// Frames per second.
    pub const fn get(self) -> f64 {
        self.0
    }

    /// The time between frames.
    pub fn frame_period(self) -> Duration {
        Duration::from_secs_f64(1.0 / self.0)
    }
}

impl TryFrom<f64> for Fps {
    type Error = InvalidFps;
    fn try_from(v: f64) -> Result<Self, InvalidFps> {
        Fps::new(v)
    }
}

impl From<Fps> for f64 {
    fn from(f: Fps) -> f64 {
        f.0
    }
}

/// Shown to four decimals at most, trailing zeros dropped: `30 fps`, `25.825 fps`.
impl std::fmt::Display for Fps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = format!("{:.4}", self.0);
        let s = s.trim_end_matches('0').trim_end_matches('.');
        write!(f, "{s} fps")
    }
}

/// One body pose: pelvis translation and SMPL local joint rotations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Pelvis position in the z-up world, metres (SMPL's `trans`, as EDGE uses it: the
    /// body model's own pelvis offset from its origin is not added).
    pub root: Vec3,
    /// SMPL local joint rotations, index 0 the global orientation (body frame to world).
    pub rotations: [Quat; JOINTS],
}

impl Pose {
    /// The rest pose standing upright at the world origin of a z-up world (facing -y).
    pub fn standing() -> Self {
        let mut rotations = [Quat::IDENTITY; JOINTS];
        rotations[0] = Y_UP_TO_Z_UP;
        Self {
            root: Vec3::ZERO,
            rotations,
        }
    }

    /// Whether every number in the pose is finite.
    pub fn is_finite(&self) -> bool {
        self.root.is_finite() && self.rotations.iter().all(|q| q.is_finite())
    }
}

/// Frames of the source that were dropped because they held non-finite values.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Trimmed {
    /// Frames in the source file.
    pub source_frames: usize,
    /// First kept source frame.
    pub kept_start: usize,
    /// One past the last kept source frame.
    pub kept_end: usize,
    /// Source frames holding a non-finite value.
    pub non_finite_frames: usize,
}

/// Where a motion came from; stored with it in the project's own file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Metadata {
    /// The file it was read from, as given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_file: Option<String>,
    /// The reader that read it (`aist`, `edge`, `amass`, `dance-with-melody`, `bvh`, `pamd`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_format: Option<String>,
    /// The program that wrote it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<String>,
    /// The model that generated it, for generated dances.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// The sampler seed, for generated dances.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// SMPL shape parameters, where the source had them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub betas: Option<Vec<f32>>,
    /// Frames cut from the source because they were not finite.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trimmed: Option<Trimmed>,
    /// The source skeleton and how it was mapped onto SMPL, where it was not SMPL's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_skeleton: Option<SourceSkeleton>,
}

/// A source skeleton as `pamd motion info` reports it: what it was read as.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SourceSkeleton {
    /// The naming family its names look like (`Mixamo`, `CMU`, ...).
    pub family: String,
    /// Joints in the file.
    pub joints: usize,
    /// The up axis of its world (`y` or `z`).
    pub up: String,
    /// Its rest pose and how the calibration used it.
    pub rest: String,
    /// Its units, as the legs' length says (`centimetres`, ...).
    pub units: String,
    /// Hip to ankle, file units.
    pub leg_length: f32,
    /// SMPL joint name and the source joint that plays it.
    pub mapping: Vec<(String, String)>,
    /// Source joints that play no SMPL joint (fingers, twist and end bones...).
    pub unmapped: Vec<String>,
}

/// A body motion: poses at a fixed frame rate in the z-up world.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// The frame rate of `poses`.
    pub fps: Fps,
    /// One pose per frame; frame `i` is at time `i / fps`.
    pub poses: Vec<Pose>,
    /// Foot contact labels per frame (left ankle, right ankle, left toe, right toe; 1 is
    /// in contact), where the source carried them.
    pub contacts: Option<Vec<[f32; 4]>>,
    /// Provenance.
    pub meta: Metadata,
}

impl Motion {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// How long the motion lasts: frames / fps (each frame holds for one period).
    pub fn duration(&self) -> Duration {
        Duration::from_secs_f64(self.poses.len() as f64 / self.fps.get())
    }

    /// The time of a frame from the start: `frame / fps`.
    pub fn time_of(&self, frame: usize) -> Duration {
        Duration::from_secs_f64(frame as f64 / self.fps.get())
    }

    /// The pelvis path length over the floor and overall, in metres: (horizontal, 3D).
    pub fn root_travel(&self) -> (f32, f32) {
        self.poses.windows(2).fold((0.0, 0.0), |(h, d), w| {
            let step = w[1].root - w[0].root;
            (h + step.truncate().length(), d + step.length())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fps_rejects_nonsense_and_times_frames() {
        assert!(Fps::new(0.0).is_err());
        assert!(Fps::new(-30.0).is_err());
        assert!(Fps::new(f64::NAN).is_err());
        let m = Motion {
            fps: Fps::new(25.0).unwrap(),
            poses: vec![Pose::standing(); 50],
            contacts: None,
            meta: Metadata::default(),
        };
        assert_eq!(m.duration(), Duration::from_secs(2));
        assert_eq!(m.time_of(5), Duration::from_millis(200));
        assert_eq!(m.root_travel(), (0.0, 0.0));
        assert_eq!(Fps::CONTRACT.to_string(), "30 fps");
        assert_eq!(
            Fps::new(25.825000762939453).unwrap().to_string(),
            "25.825 fps"
        );
    }
}
