//! A source skeleton of any rig: joints, parents and rest offsets in the file's own units,
//! and its forward kinematics.

use glam::{Quat, Vec3};

/// One joint of a source skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct RigJoint {
    /// The name the file gives it.
    pub name: String,
    /// The 1-based line of the file that declares it (0 where the source has no lines).
    pub line: usize,
    /// Its parent's index; `None` for the root. Every parent precedes its children.
    pub parent: Option<usize>,
    /// Rest offset from the parent in the parent's frame, in the file's units.
    pub offset: Vec3,
    /// Rest rotation relative to the parent (identity in BVH; a glTF node's own rotation).
    pub rest_rotation: Quat,
}

/// A source skeleton: a tree of joints, parents first.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rig {
    /// The joints in file order.
    pub joints: Vec<RigJoint>,
}

/// One frame of a source skeleton: each joint's local rotation and its translation from
/// its parent (the rest offset, or what the file's position channels give), file units.
#[derive(Debug, Clone, PartialEq)]
pub struct RigPose {
    /// Local rotations, joint order.
    pub locals: Vec<Quat>,
    /// Local translations, joint order, file units.
    pub translations: Vec<Vec3>,
}

/// A source file's own skeleton and frames, before retargeting onto SMPL.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceMotion {
    /// The skeleton.
    pub rig: Rig,
    /// The frame rate of `frames`.
    pub fps: crate::motion::Fps,
    /// One pose a frame.
    pub frames: Vec<RigPose>,
    /// Frames cut because they were not finite.
    pub trimmed: Option<crate::motion::Trimmed>,
}

/// World positions (file units) and rotations of every joint of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RigGlobals {
    /// Joint positions in the file's world.
    pub positions: Vec<Vec3>,
    /// Joint rotations from the joint's frame to the file's world.
    pub rotations: Vec<Quat>,
}

impl Rig {
    /// The rest pose: every joint at its rest rotation and offset.
    pub fn rest(&self) -> RigPose {
        RigPose {
            locals: self.joints.iter().map(|j| j.rest_rotation).collect(),
            translations: self.joints.iter().map(|j| j.offset).collect(),
        }
    }

    /// Whether `a` is `b` or one of its ancestors.
    pub fn is_at_or_above(&self, a: usize, b: usize) -> bool {
        let mut at = Some(b);
        while let Some(j) = at {
            if j == a {
                return true;
            }
            at = self.joints[j].parent;
        }
        false
    }

    /// The joints from `below` up to but not including its ancestor `above`, nearest first;
    /// empty when `above` is not an ancestor.
    pub fn chain_up(&self, below: usize, above: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut at = Some(below);
        while let Some(j) = at {
            if j == above {
                return out;
            }
            out.push(j);
            at = self.joints[j].parent;
        }
        Vec::new()
    }

    /// How many joints lie above `j`.
    pub fn depth(&self, j: usize) -> usize {
        let mut d = 0;
        let mut at = self.joints[j].parent;
        while let Some(p) = at {
            d += 1;
            at = self.joints[p].parent;
        }
        d
    }

    /// The length of the bones from `above` down to `below`, file units.
    pub fn path_length(&self, below: usize, above: usize) -> f32 {
        self.chain_up(below, above)
            .iter()
            .map(|&j| self.joints[j].offset.length())
            .sum()
    }

    /// Forward kinematics of one frame.
    pub fn forward(&self, pose: &RigPose) -> RigGlobals {
        let n = self.joints.len();
        let mut positions = vec![Vec3::ZERO; n];
        let mut rotations = vec![Quat::IDENTITY; n];
        for (i, j) in self.joints.iter().enumerate() {
            match j.parent {
                None => {
                    positions[i] = pose.translations[i];
                    rotations[i] = pose.locals[i];
                }
                Some(p) => {
                    positions[i] = positions[p] + rotations[p] * pose.translations[i];
                    rotations[i] = rotations[p] * pose.locals[i];
                }
            }
        }
        RigGlobals {
            positions,
            rotations,
        }
    }
}
