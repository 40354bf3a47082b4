//! SMPL motion `.npz` files in two key sets:
//! - AMASS: `poses` (N, 156 for SMPL-H, or 72; the first 72 are the body), `trans` (N, 3)
//!   metres, `mocap_framerate` (or `mocap_frame_rate`), `betas`; the world is z-up;
//! - dance-with-melody: `smpl_poses` (N, 72), `smpl_trans` (N, 3) metres, `smpl_betas`,
//!   `fps` (its own per file, 13.5 to 33.6); the world is y-up.

use std::path::Path;

use super::LoadOptions;
use super::assemble::{self, SmplArrays, Up};
use super::error::MotionError;
use super::npz::{self, Member, Npz};
use crate::motion::pose::{Metadata, Motion};
use crate::motion::rotation::quat_to_axis_angle;

/// Which key set an SMPL `.npz` uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keys {
    /// `poses`, `trans`, `mocap_framerate`, `betas`; z-up.
    Amass,
    /// `smpl_poses`, `smpl_trans`, `fps`, `smpl_betas`; y-up.
    DanceWithMelody,
}

impl Keys {
    /// The key set of an archive, if it is an SMPL motion.
    pub fn detect(npz: &Npz) -> Option<Self> {
        if npz.has("poses") {
            Some(Keys::Amass)
        } else if npz.has("smpl_poses") {
            Some(Keys::DanceWithMelody)
        } else {
            None
        }
    }
}

/// Read an SMPL `.npz` in the given key set.
pub fn from_npz(npz: &Npz, keys: Keys, options: &LoadOptions) -> Result<Motion, MotionError> {
    let path: &Path = &npz.path;
    let (poses_f, trans_f, betas_f, up, format) = match keys {
        Keys::Amass => ("poses", "trans", "betas", Up::Z, "amass"),
        Keys::DanceWithMelody => (
            "smpl_poses",
            "smpl_trans",
            "smpl_betas",
            Up::Y,
            "dance-with-melody",
        ),
    };
    let (fps_f, fps) = match keys {
        Keys::Amass => npz.get_any(&["mocap_framerate", "mocap_frame_rate"])?,
        Keys::DanceWithMelody => ("fps", npz.get("fps")?),
    };
    let fps = assemble::fps(path, fps_f, assemble::scalar(path, fps_f, fps)?)?;
    let (_, width, poses) = match keys {
        Keys::Amass => assemble::matrix(path, poses_f, npz.get(poses_f)?, &[72], true)?,
        Keys::DanceWithMelody => assemble::matrix(path, poses_f, npz.get(poses_f)?, &[72], false)?,
    };
    let (_, _, trans) = assemble::matrix(path, trans_f, npz.get(trans_f)?, &[3], false)?;
    let betas = npz.get(betas_f).ok().map(|b| b.to_f32());
    let meta = Metadata {
        source_file: Some(path.display().to_string()),
        source_format: Some(format.into()),
        betas,
        ..Metadata::default()
    };
    let arrays = SmplArrays {
        path,
        poses_field: poses_f,
        poses: &poses,
        width,
        trans_field: trans_f,
        trans: &trans,
        metres_per_unit: 1.0,
        fps,
        up,
    };
    assemble::from_axis_angle(&arrays, meta, options)
}

/// Write a motion as an AMASS-style SMPL `.npz`: `poses` (N, 72) axis-angle, `trans` (N, 3)
/// metres, z-up, `mocap_framerate`, and `betas` where the motion has them.
pub fn write(path: &Path, motion: &Motion) -> Result<(), MotionError> {
    if motion.is_empty() {
        return Err(MotionError::Empty { path: path.into() });
    }
    let n = motion.len();
    let mut poses = Vec::with_capacity(n * 72);
    let mut trans = Vec::with_capacity(n * 3);
    for p in &motion.poses {
        for q in &p.rotations {
            poses.extend(quat_to_axis_angle(*q).to_array().map(f64::from));
        }
        trans.extend(p.root.to_array().map(f64::from));
    }
    let betas: Vec<f64> = motion
        .meta
        .betas
        .iter()
        .flatten()
        .map(|b| f64::from(*b))
        .collect();
    let (pose_shape, trans_shape, fps) = ([n, 72], [n, 3], [motion.fps.get()]);
    let shape = [betas.len()];
    let mut members = vec![
        ("poses", Member::F64(&pose_shape, &poses)),
        ("trans", Member::F64(&trans_shape, &trans)),
        ("mocap_framerate", Member::F64(&[], &fps)),
    ];
    if !betas.is_empty() {
        members.push(("betas", Member::F64(&shape, &betas)));
    }
    npz::write(path, &members)
}
