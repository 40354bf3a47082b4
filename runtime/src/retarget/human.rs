//! What retargeting reads from a human pose: limb directions and trunk and head rotations,
//! expressed in the body frames a robot's joints live in.
//!
//! SMPL's own body axes are x left, y up, z forward; the robot body frame is x forward,
//! y left, z up. Arms and head are measured in the chest (spine3) frame, legs in the pelvis
//! frame, so a dancer travelling across the room gives the same angles as one in place.
//!
//! Rest-pose correction: a bone's direction is its joint's global rotation applied to the
//! bone's *ideal* rest direction (arms exactly along ±x, legs exactly down, feet exactly
//! forward), not to SMPL's neutral offsets, whose thighs splay 6° and whose upper arms droop
//! back 5°. So SMPL's T-pose reads as arms out at 90° with straight legs, and a robot's zero
//! pose (limbs hanging) is SMPL's T-pose with the arms turned down.

use super::balance::dancer::{self, Support};
use crate::motion::fk::Globals;
use glam::{Mat3, Quat, Vec3};

/// SMPL joint indices used here.
mod j {
    pub const PELVIS: usize = 0;
    pub const L_HIP: usize = 1;
    pub const R_HIP: usize = 2;
    pub const L_KNEE: usize = 4;
    pub const R_KNEE: usize = 5;
    pub const SPINE2: usize = 6;
    pub const L_ANKLE: usize = 7;
    pub const R_ANKLE: usize = 8;
    pub const SPINE3: usize = 9;
    pub const HEAD: usize = 15;
    pub const L_SHOULDER: usize = 16;
    pub const R_SHOULDER: usize = 17;
    pub const L_ELBOW: usize = 18;
    pub const R_ELBOW: usize = 19;
}

/// The world-to-body matrix of a joint whose global rotation is `q`.
fn body_frame(q: Quat) -> Mat3 {
    let forward = q * Vec3::Z;
    let left = q * Vec3::X;
    let up = q * Vec3::Y;
    Mat3::from_cols(forward, left, up).transpose()
}

/// Limb directions of one side, unit vectors in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limbs {
    /// Shoulder to elbow, chest frame.
    pub upper_arm: Vec3,
    /// Elbow to wrist, chest frame.
    pub forearm: Vec3,
    /// Hip to knee, pelvis frame.
    pub thigh: Vec3,
    /// Knee to ankle, pelvis frame.
    pub shank: Vec3,
    /// Ankle to toe, pelvis frame.
    pub foot: Vec3,
    /// The thigh's lateral axis (the knee's hinge axis, pointing left), pelvis frame: its
    /// heading is the hip's yaw whatever the hip's pitch.
    pub thigh_lateral: Vec3,
}

/// Trunk and head rotations, radians, in the anatomical signs of [`super::angles::Trunk`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrunkPose {
    /// Chest (spine3) relative to pelvis: yaw, pitch, roll.
    pub spine: [f32; 3],
    /// Spine2 relative to pelvis: the lower half of the spine.
    pub lower_spine: [f32; 3],
    /// Head relative to chest: pan and tilt.
    pub head: [f32; 2],
}

/// Everything retargeting reads from one human frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanFrame {
    /// Left limbs.
    pub left: Limbs,
    /// Right limbs.
    pub right: Limbs,
    /// Trunk and head.
    pub trunk: TrunkPose,
    /// Pelvis height above the mean ankle height, metres (z-up world).
    pub pelvis_height: f32,
    /// Pelvis offset to the body's left of the midpoint of the ankles, metres.
    pub pelvis_sway: f32,
    /// Distance between the hip joints, metres.
    pub hip_width: f32,
    /// Hip to knee plus knee to ankle, metres (left leg).
    pub leg_length: f32,
    /// How the feet carry the weight, for balanced legs.
    pub support: Support,
}

/// Yaw (+ turns left), pitch (+ bends forward), roll (+ leans left) of a rotation in SMPL
/// body axes.
fn yaw_pitch_roll(r: Quat) -> [f32; 3] {
    let up = r * Vec3::Y;
    let fwd = r * Vec3::Z;
    [fwd.x.atan2(fwd.z), up.z.atan2(up.y), up.x.atan2(up.y)]
}

impl HumanFrame {
    /// Read a frame from forward kinematics (global positions and rotations, z-up).
    pub fn from_globals(g: &Globals) -> Self {
        let p = &g.positions;
        let q = &g.rotations;
        let chest = body_frame(q[j::SPINE3]);
        let pelvis = body_frame(q[j::PELVIS]);
        // Ideal rest directions in SMPL body axes (x left, y up, z forward).
        let limbs =
            |side: f32, shoulder: usize, elbow: usize, hip: usize, knee: usize, ankle: usize| {
                Limbs {
                    upper_arm: chest * (q[shoulder] * Vec3::new(side, 0.0, 0.0)),
                    forearm: chest * (q[elbow] * Vec3::new(side, 0.0, 0.0)),
                    thigh: pelvis * (q[hip] * Vec3::NEG_Y),
                    shank: pelvis * (q[knee] * Vec3::NEG_Y),
                    foot: pelvis * (q[ankle] * Vec3::Z),
                    thigh_lateral: pelvis * (q[hip] * Vec3::X),
                }
            };
        let left = limbs(
            1.0,
            j::L_SHOULDER,
            j::L_ELBOW,
            j::L_HIP,
            j::L_KNEE,
            j::L_ANKLE,
        );
        let right = limbs(
            -1.0,
            j::R_SHOULDER,
            j::R_ELBOW,
            j::R_HIP,
            j::R_KNEE,
            j::R_ANKLE,
        );

        let inv_pelvis = q[j::PELVIS].inverse();
        let head_rel = q[j::SPINE3].inverse() * q[j::HEAD];
        let fwd = head_rel * Vec3::Z;
        let trunk = TrunkPose {
            spine: yaw_pitch_roll(inv_pelvis * q[j::SPINE3]),
            lower_spine: yaw_pitch_roll(inv_pelvis * q[j::SPINE2]),
            head: [fwd.x.atan2(fwd.z), (-fwd.y).atan2(fwd.x.hypot(fwd.z))],
        };

        let ankles = 0.5 * (p[j::L_ANKLE] + p[j::R_ANKLE]);
        // The pelvis's left axis flattened onto the floor: sway is measured across the heading.
        let left_axis = q[j::PELVIS] * Vec3::X;
        let left_flat = Vec3::new(left_axis.x, left_axis.y, 0.0).normalize_or(Vec3::X);
        let heading = |l: &Limbs| l.foot.y.atan2(l.foot.x);
        let support = dancer::support(g, [heading(&left), heading(&right)]);
        HumanFrame {
            left,
            right,
            trunk,
            support,
            pelvis_height: p[j::PELVIS].z - ankles.z,
            pelvis_sway: (p[j::PELVIS] - ankles).dot(left_flat),
            hip_width: (p[j::L_HIP] - p[j::R_HIP]).length(),
            leg_length: (p[j::L_KNEE] - p[j::L_HIP]).length()
                + (p[j::L_ANKLE] - p[j::L_KNEE]).length(),
        }
    }
}
