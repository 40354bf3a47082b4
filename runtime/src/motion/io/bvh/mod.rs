//! BVH motion capture files of any humanoid skeleton, read, and SMPL-named BVH written.
//!
//! A file's joints are recognised by their names in the common rigs' families (Mixamo,
//! CMU, HumanIK, LAFAN1, Blender, Bandai-Namco, Unreal, 3ds Max, SMPL; see
//! [`crate::motion::rig::names`]) or by a `--skeleton-map` file, and its motion is
//! retargeted onto SMPL by the source's own forward kinematics, whatever its rest pose
//! ([`crate::motion::rig::to_smpl`]). Channels: any order, three or six a joint; position
//! channels on a joint other than the root are read as its translation, or as a displacement
//! added to its offset where they stay near zero against it and the bones. Units are found
//! from the legs' length (the root's travel is scaled by it) and the up axis from where the
//! head is; extra joints (a root above the hips, fingers, twist and end bones) are carried
//! through the kinematics and otherwise ignored.
//!
//! Written files have the SMPL skeleton, y-up, in centimetres ([`write`]).

mod text;
mod write;

use std::path::Path;

use glam::{Quat, Vec3};

pub use write::{to_string, write};

use super::LoadOptions;
use super::assemble;
use super::error::MotionError;
use crate::motion::pose::Motion;
use crate::motion::rig::{Rig, RigJoint, RigPose, SourceMotion};
use crate::motion::rotation::Axis;
use text::{BvhText, Channel};

/// How a non-root joint's position channels are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Translation {
    /// No position channels: the rest offset.
    Offset,
    /// The channels hold the translation itself (Maya and MotionBuilder exports).
    Absolute,
    /// The channels hold a displacement from the offset.
    Added,
}

fn translations(bvh: &BvhText) -> Vec<Translation> {
    // A typical bone: the median offset length.
    let mut lengths: Vec<f32> = bvh
        .joints
        .iter()
        .map(|j| j.offset.length())
        .filter(|l| *l > 0.0)
        .collect();
    lengths.sort_by(f32::total_cmp);
    let bone = lengths.get(lengths.len() / 2).copied().unwrap_or(1.0);
    let mut at = 0;
    let frames = bvh.bad.len();
    bvh.joints
        .iter()
        .map(|j| {
            let start = at;
            at += j.channels.len();
            if j.parent.is_none() {
                return Translation::Absolute;
            }
            if !j.channels.iter().any(|c| matches!(c, Channel::Position(_))) {
                return Translation::Offset;
            }
            // The channels' median over the frames: near the offset or near zero?
            let mut v = Vec3::ZERO;
            for (k, c) in j.channels.iter().enumerate() {
                if let Channel::Position(axis) = c {
                    let mut xs: Vec<f32> = (0..frames)
                        .map(|f| bvh.values[f * bvh.per_frame + start + k])
                        .filter(|x| x.is_finite())
                        .collect();
                    xs.sort_by(f32::total_cmp);
                    let m = xs.get(xs.len() / 2).copied().unwrap_or(0.0);
                    set_axis(&mut v, *axis, m);
                }
            }
            // Exporters write the translation itself (Maya, MotionBuilder, Blender); only
            // channels that stay near zero against a real offset are a displacement.
            let offset_on_axes = position_axes(&j.channels, j.offset);
            if v.length() < 0.5 * offset_on_axes.length() && v.length() < 0.2 * bone {
                Translation::Added
            } else {
                Translation::Absolute
            }
        })
        .collect()
}

/// A vector's component along a channel's axis.
fn component(axis: Axis) -> usize {
    match axis {
        Axis::X => 0,
        Axis::Y => 1,
        Axis::Z => 2,
    }
}

fn set_axis(v: &mut Vec3, axis: Axis, value: f32) {
    v[component(axis)] = value;
}

/// The offset's components on the axes the channels position.
fn position_axes(channels: &[Channel], offset: Vec3) -> Vec3 {
    let mut v = Vec3::ZERO;
    for c in channels {
        if let Channel::Position(axis) = c {
            set_axis(&mut v, *axis, offset[component(*axis)]);
        }
    }
    v
}

fn frame_pose(bvh: &BvhText, how: &[Translation], f: usize) -> RigPose {
    let n = bvh.joints.len();
    let mut locals = Vec::with_capacity(n);
    let mut trans = Vec::with_capacity(n);
    let mut at = f * bvh.per_frame;
    for (j, how) in bvh.joints.iter().zip(how) {
        let mut rot = Quat::IDENTITY;
        let mut t = j.offset;
        for c in &j.channels {
            let v = bvh.values[at];
            at += 1;
            match c {
                Channel::Rotation(axis) => rot *= axis.rotation(v.to_radians()),
                Channel::Position(axis) => match how {
                    Translation::Added => set_axis(&mut t, *axis, j.offset[component(*axis)] + v),
                    _ => set_axis(&mut t, *axis, v),
                },
            }
        }
        locals.push(rot.normalize());
        trans.push(t);
    }
    RigPose {
        locals,
        translations: trans,
    }
}

/// A BVH file's own skeleton and frames, before retargeting.
pub fn parse_source(
    text: &str,
    path: &Path,
    options: &LoadOptions,
) -> Result<SourceMotion, MotionError> {
    let bvh = text::parse_text(text, path)?;
    let rig = Rig {
        joints: bvh
            .joints
            .iter()
            .map(|j| RigJoint {
                name: j.name.clone(),
                line: j.line,
                parent: j.parent,
                offset: j.offset,
                rest_rotation: Quat::IDENTITY,
            })
            .collect(),
    };
    let (range, trimmed) = assemble::finite_range(path, &bvh.bad, options)?;
    let how = translations(&bvh);
    let frames = range.map(|f| frame_pose(&bvh, &how, f)).collect();
    Ok(SourceMotion {
        rig,
        fps: bvh.fps,
        frames,
        trimmed,
    })
}

/// Parse BVH text into a z-up SMPL motion.
pub fn parse(text: &str, path: &Path, options: &LoadOptions) -> Result<Motion, MotionError> {
    let source = parse_source(text, path, options)?;
    super::retarget_source(&source, path, "bvh", options)
}

/// Read a BVH file.
pub fn read(path: &Path, options: &LoadOptions) -> Result<Motion, MotionError> {
    let text = std::fs::read_to_string(path).map_err(|source| MotionError::Io {
        path: path.into(),
        source,
    })?;
    parse(&text, path, options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{Fps, Metadata, Pose};
    use proptest::prelude::*;

    fn small() -> String {
        to_string(&Motion {
            fps: Fps::CONTRACT,
            poses: vec![Pose::standing(); 2],
            contacts: None,
            meta: Metadata::default(),
        })
    }

    #[test]
    fn every_truncation_is_an_error() {
        let text = small();
        let opts = LoadOptions::default();
        assert!(parse(&text, Path::new("a.bvh"), &opts).is_ok());
        // Cut at the start of a token, so that at least one whole token is lost.
        let bytes = text.as_bytes();
        for cut in (1..text.len())
            .filter(|&c| bytes[c - 1].is_ascii_whitespace() && !bytes[c].is_ascii_whitespace())
        {
            assert!(
                parse(&text[..cut], Path::new("a.bvh"), &opts).is_err(),
                "cut at {cut}"
            );
        }
        let huge = text.replace("Frames: 2", "Frames: 1e30");
        let e = parse(&huge, Path::new("a.bvh"), &opts)
            .unwrap_err()
            .to_string();
        assert!(e.contains("frame 2 of 75 values"), "{e}");
    }

    proptest! {
        #[test]
        fn mutated_files_never_panic(flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8)) {
            let mut bytes = small().into_bytes();
            for (i, b) in flips {
                let at = i.index(bytes.len());
                bytes[at] = b;
            }
            let text = String::from_utf8_lossy(&bytes);
            let _ = parse(&text, Path::new("m.bvh"), &LoadOptions::default());
        }
    }
}
