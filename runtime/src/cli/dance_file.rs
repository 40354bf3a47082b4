//! How a dance file is read: the options `play`, `render` and `motion` share.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::motion::io::LoadOptions;
use crate::motion::rig::{SkeletonMap, UpAxis};

/// A BVH world's up axis, as given on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Up {
    /// +y up, BVH's usual world.
    Y,
    /// +z up (some Blender and 3ds Max exports).
    Z,
}

/// Options for reading a dance file.
#[derive(Debug, Clone, Args)]
pub struct DanceFileArgs {
    /// Keep the longest finite stretch of a file with NaN frames instead of refusing it.
    #[arg(long)]
    pub trim_non_finite: bool,
    /// For a BVH or glTF whose joint names pamd does not recognise: a TOML file saying which of its
    /// joints plays which SMPL joint, one `l_knee = "Knee_L"` line a joint (the SMPL names
    /// are pelvis, l_hip, l_knee, l_ankle, l_foot, spine1-3, neck, head, l_collar,
    /// l_shoulder, l_elbow, l_wrist, l_hand and their r_ twins).
    #[arg(long, value_name = "FILE")]
    pub skeleton_map: Option<PathBuf>,
    /// For a BVH or glTF: its world's up axis (default: found from where the head is).
    #[arg(long, value_enum)]
    pub up: Option<Up>,
    /// For a glTF or GLB file with several animations: which to read, counting from 0.
    #[arg(long, value_name = "N")]
    pub animation: Option<usize>,
}

impl DanceFileArgs {
    /// The reader's options, the map file read.
    pub fn options(&self) -> anyhow::Result<LoadOptions> {
        let skeleton_map = match &self.skeleton_map {
            Some(p) => Some(
                SkeletonMap::read(p)
                    .with_context(|| format!("reading --skeleton-map {}", p.display()))?,
            ),
            None => None,
        };
        Ok(LoadOptions {
            trim_non_finite: self.trim_non_finite,
            skeleton_map,
            up: self.up.map(|u| match u {
                Up::Y => UpAxis::Y,
                Up::Z => UpAxis::Z,
            }),
            animation: self.animation,
        })
    }
}
