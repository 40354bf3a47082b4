//! What the dancer's legs carry: how their weight is shared between the feet, how high each
//! foot is lifted, and how far the pelvis turns over the feet, read from one pose.

use super::super::chains::smooth_weight;
use crate::motion::fk::Globals;
use glam::{Vec2, Vec3};

/// SMPL joints and the body segments between them, with each segment's share of the body's
/// mass and where its centre lies along it (de Leva 1996, adjustments to Zatsiorsky–Seluyanov:
/// the mean of the male and female tables).
const SEGMENTS: [(usize, usize, f32, f32); 14] = [
    // (proximal joint, distal joint, mass fraction, centre from proximal)
    (0, 12, 0.4346, 0.55),  // trunk: pelvis to neck
    (12, 15, 0.0694, 0.50), // head and neck
    (16, 18, 0.0271, 0.58), // left upper arm
    (17, 19, 0.0271, 0.58),
    (18, 20, 0.0162, 0.45), // forearm
    (19, 21, 0.0162, 0.45),
    (20, 22, 0.0061, 0.50), // hand
    (21, 23, 0.0061, 0.50),
    (1, 4, 0.1416, 0.42), // thigh
    (2, 5, 0.1416, 0.42),
    (4, 7, 0.0433, 0.44), // shank
    (5, 8, 0.0433, 0.44),
    (7, 10, 0.0137, 0.45), // foot
    (8, 11, 0.0137, 0.45),
];

const PELVIS: usize = 0;
const L_ANKLE: usize = 7;
const R_ANKLE: usize = 8;

/// A foot counts as lifted (the other carries the weight) from this height above the other
/// ankle, fully from the next, metres: below it a heel rise or a sloped floor.
const LIFT_FROM_M: f32 = 0.015;
const LIFT_FULL_M: f32 = 0.035;
/// Feet closer together than this share the weight whatever the centre of mass does.
const MIN_STANCE_WIDTH_M: f32 = 0.06;

/// The dancer's support in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Support {
    /// Share of the weight on the left foot, 0..=1 (0.5: even).
    pub weight_left: f32,
    /// Each ankle's height above the other's, metres, ≥ 0: left, right.
    pub lift: [f32; 2],
    /// Pelvis height above the lower ankle, metres.
    pub pelvis_over_floor: f32,
    /// How far the pelvis is turned left of the feet's mean heading, radians.
    pub twist: f32,
}

/// The dancer's centre of mass, world frame, metres.
pub fn centre_of_mass(g: &Globals) -> Vec3 {
    let p = &g.positions;
    SEGMENTS
        .iter()
        .map(|&(a, b, share, at)| share * p[a].lerp(p[b], at))
        .sum()
}

fn flat(v: Vec3) -> Vec2 {
    Vec2::new(v.x, v.y)
}

/// Read the support of one pose (z-up world). `foot_yaw` is each foot's heading in the
/// pelvis frame (radians, + left), left then right.
pub fn support(g: &Globals, foot_yaw: [f32; 2]) -> Support {
    let p = &g.positions;
    let (left, right) = (p[L_ANKLE], p[R_ANKLE]);
    // Statically the weight splits as the centre of mass lies between the feet.
    let across = flat(left - right);
    let shared = if across.length() < MIN_STANCE_WIDTH_M {
        0.5
    } else {
        (flat(centre_of_mass(g) - right).dot(across) / across.length_squared()).clamp(0.0, 1.0)
    };
    let lift = [(left.z - right.z).max(0.0), (right.z - left.z).max(0.0)];
    // A lifted foot carries nothing.
    let [up_left, up_right] = lift.map(|l| smooth_weight(l, LIFT_FROM_M, LIFT_FULL_M));
    let weight_left = shared * (1.0 - up_left) * (1.0 - up_right) + up_right * (1.0 - up_left);
    Support {
        weight_left: weight_left.clamp(0.0, 1.0),
        lift,
        pelvis_over_floor: p[PELVIS].z - left.z.min(right.z),
        twist: -0.5 * (foot_yaw[0] + foot_yaw[1]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{Pose, fk};
    use glam::Quat;

    #[test]
    fn the_segment_shares_make_one_body() {
        let total: f32 = SEGMENTS.iter().map(|s| s.2).sum();
        assert!((total - 1.0).abs() < 1e-3, "{total}");
    }

    #[test]
    fn standing_shares_the_weight_and_a_lifted_foot_carries_none() {
        let standing = fk::forward(&Pose::standing());
        let s = support(&standing, [0.0; 2]);
        assert!((s.weight_left - 0.5).abs() < 0.05, "{s:?}");
        assert!(s.lift.iter().all(|&l| l < LIFT_FROM_M), "{s:?}");

        // Lift the left knee forward: flexing the hip raises the ankle.
        let mut pose = Pose::standing();
        pose.rotations[1] = Quat::from_rotation_x(-0.8);
        pose.rotations[4] = Quat::from_rotation_x(1.0);
        let s = support(&fk::forward(&pose), [0.0; 2]);
        assert!(s.lift[0] > 0.1 && s.lift[1] == 0.0, "{s:?}");
        assert!(s.weight_left < 1e-3, "the right foot carries it all: {s:?}");
    }
}
