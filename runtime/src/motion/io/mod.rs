//! Motion file readers and writers, all giving a [`Motion`] in the project's contract:
//! z-up world, metres, the source's own frame rate (the caller resamples).
//!
//! | extension | content | reader |
//! |---|---|---|
//! | `.pkl` | a dict with `full_pose` | [`edge`] (EDGE output, 30 fps, z-up) |
//! | `.pkl` | a dict with `smpl_scaling` | [`aist`] (AIST++, 60 fps, y-up) |
//! | `.npz` | `motion` | [`pamd_file`] (the project's own) |
//! | `.npz` | `poses` | [`smpl_npz`] AMASS (z-up) |
//! | `.npz` | `smpl_poses` | [`smpl_npz`] dance-with-melody (y-up) |
//! | `.bvh` | | [`bvh`] (any humanoid skeleton, y-up or z-up) |
//! | `.gltf`, `.glb` | a skin and an animation | [`gltf`] (any humanoid skeleton) |

pub mod aist;
mod assemble;
pub mod bvh;
pub mod edge;
pub mod error;
pub mod gltf;
mod limits;
pub mod npz;
pub mod pamd_file;
pub mod pickle;
pub mod smpl_npz;

use std::path::Path;

pub use error::MotionError;

use crate::motion::pose::{Metadata, Motion, SourceSkeleton};
use crate::motion::rig::names::family;
use crate::motion::rig::{RigRetarget, SkeletonMap, SmplMapping, SourceMotion, UpAxis};
use crate::motion::skeleton::Joint;

/// How to read a motion file.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Keep the longest run of finite frames instead of failing on NaN or infinite values;
    /// what was cut is recorded in [`crate::motion::Metadata::trimmed`].
    pub trim_non_finite: bool,
    /// For BVH: which joint is which, where the names do not say.
    pub skeleton_map: Option<SkeletonMap>,
    /// For BVH and glTF: the file's up axis, where finding it from the head's height is not
    /// wanted.
    pub up: Option<UpAxis>,
    /// For glTF: which animation to read (default the first).
    pub animation: Option<usize>,
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase()
}

/// Read a motion file, choosing the reader by extension and, where one extension holds
/// several formats, by the keys present.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Motion, MotionError> {
    match extension(path).as_str() {
        "pkl" | "pickle" => {
            let bytes = std::fs::read(path).map_err(|source| MotionError::Io {
                path: path.into(),
                source,
            })?;
            let value = pickle::parse(&bytes).map_err(|source| MotionError::Pickle {
                path: path.into(),
                source,
            })?;
            if !matches!(value, pickle::Value::Dict(_)) {
                return Err(MotionError::UnknownFormat {
                    path: path.into(),
                    reason: format!("the pickle holds a {}, not a dict", value.type_name()),
                });
            }
            if value.get("full_pose").is_some() {
                edge::from_pickle(path, &value, options)
            } else if value.get("smpl_scaling").is_some() {
                aist::from_pickle(path, &value, options)
            } else {
                Err(MotionError::UnknownFormat {
                    path: path.into(),
                    reason: format!(
                        "a pickle with neither 'full_pose' (EDGE) nor 'smpl_scaling' (AIST++); keys: {}",
                        value.keys().join(", ")
                    ),
                })
            }
        }
        "npz" => {
            let archive = npz::read(path)?;
            if pamd_file::detect(&archive) {
                pamd_file::from_npz(&archive, options)
            } else if let Some(keys) = smpl_npz::Keys::detect(&archive) {
                smpl_npz::from_npz(&archive, keys, options)
            } else {
                Err(MotionError::UnknownFormat {
                    path: path.into(),
                    reason: format!(
                        "an .npz with none of 'motion' (pamd), 'poses' (AMASS), 'smpl_poses' (dance-with-melody); keys: {}",
                        archive.names().join(", ")
                    ),
                })
            }
        }
        "bvh" => bvh::read(path, options),
        "gltf" | "glb" => gltf::read(path, options),
        "fbx" => Err(MotionError::UnknownFormat {
            path: path.into(),
            reason: "FBX is not read (no maintained Rust FBX reader); export the animation from \
                     Blender as glTF (.glb) or BVH"
                .into(),
        }),
        other => Err(MotionError::UnknownFormat {
            path: path.into(),
            reason: format!(
                "unknown extension '{other}' (expected .pkl, .npz, .bvh, .gltf or .glb)"
            ),
        }),
    }
}

/// What a motion can be written as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SaveFormat {
    /// The project's own `.npz` (151-float frames, contacts, provenance).
    Pamd,
    /// An AMASS-style SMPL `.npz` (axis-angle `poses`, `trans`, z-up).
    SmplNpz,
    /// BVH with the SMPL skeleton.
    Bvh,
}

impl SaveFormat {
    /// The format a file name asks for: `.bvh` BVH, `.npz` the project's own file.
    pub fn from_path(path: &Path) -> Result<Self, MotionError> {
        match extension(path).as_str() {
            "npz" => Ok(Self::Pamd),
            "bvh" => Ok(Self::Bvh),
            other => Err(MotionError::UnknownFormat {
                path: path.into(),
                reason: format!("cannot write '.{other}' (expected .npz or .bvh)"),
            }),
        }
    }
}

/// Write a motion: `.npz` as the project's own file, `.bvh` as BVH.
pub fn save(path: &Path, motion: &Motion) -> Result<(), MotionError> {
    save_as(path, motion, SaveFormat::from_path(path)?)
}

/// Write a motion in a given format.
pub fn save_as(path: &Path, motion: &Motion, format: SaveFormat) -> Result<(), MotionError> {
    match format {
        SaveFormat::Pamd => pamd_file::write(path, motion),
        SaveFormat::SmplNpz => smpl_npz::write(path, motion),
        SaveFormat::Bvh => bvh::write(path, motion),
    }
}

/// The units the legs' length suggests.
fn units(leg: f32) -> &'static str {
    match leg {
        l if (0.25..2.5).contains(&l) => "metres",
        l if (25.0..250.0).contains(&l) => "centimetres",
        l if (250.0..2500.0).contains(&l) => "millimetres",
        _ => "unknown (scaled by the legs)",
    }
}

/// Map a source skeleton (BVH, glTF) onto SMPL and retarget its frames.
fn retarget_source(
    source: &SourceMotion,
    path: &Path,
    format: &str,
    options: &LoadOptions,
) -> Result<Motion, MotionError> {
    let rig = &source.rig;
    let mapping =
        SmplMapping::find(rig, options.skeleton_map.as_ref()).map_err(|e| match e.map_file {
            Some(map) => MotionError::SkeletonMap {
                path: map,
                line: e.line,
                reason: e.reason,
            },
            None if format == "bvh" => MotionError::Bvh {
                path: path.into(),
                line: e.line,
                reason: e.reason,
            },
            None => MotionError::UnknownFormat {
                path: path.into(),
                reason: e.reason,
            },
        })?;
    let retarget = RigRetarget::new(rig, &mapping, &source.frames, options.up);
    let poses = source
        .frames
        .iter()
        .map(|f| retarget.pose(&rig.forward(f)))
        .collect();
    let names: Vec<String> = rig.joints.iter().map(|j| j.name.clone()).collect();
    let source_skeleton = SourceSkeleton {
        family: family(&names).into(),
        joints: rig.joints.len(),
        up: match retarget.up {
            UpAxis::Y => "y",
            UpAxis::Z => "z",
        }
        .into(),
        rest: retarget.rest.describe().into(),
        units: units(retarget.source_leg).into(),
        leg_length: retarget.source_leg,
        mapping: Joint::ALL
            .iter()
            .filter_map(|j| {
                mapping.source[j.index()].map(|s| (j.name().to_string(), names[s].clone()))
            })
            .collect(),
        unmapped: mapping
            .unmapped(rig)
            .iter()
            .map(|s| s.to_string())
            .collect(),
    };
    Ok(Motion {
        fps: source.fps,
        poses,
        contacts: None,
        meta: Metadata {
            source_file: Some(path.display().to_string()),
            source_format: Some(format.into()),
            trimmed: source.trimmed.clone(),
            source_skeleton: Some(source_skeleton),
            ..Metadata::default()
        },
    })
}
