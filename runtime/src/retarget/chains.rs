//! The canonical limb chains, forward and inverse, in the robot body frame
//! (x forward, y left, z up, metres): the one place where joint angles meet directions.
//!
//! Arms: shoulder pitch, then roll, then upper-arm yaw, then elbow (the OP3's and Poppy's
//! order). Legs: hip yaw, then roll, then pitch, then knee (the OP3's order). At zero every
//! limb hangs straight down (−z) and the elbow and knee bend in the sagittal plane.

use super::angles::{Arm, Leg};
use glam::{Mat3, Vec3};

/// Which side of the body a limb is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The body's left (+y).
    Left,
    /// The body's right (−y).
    Right,
}

impl Side {
    /// +1 on the left, −1 on the right: abduction and external rotation mirror with it.
    pub fn sign(self) -> f32 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

const DOWN: Vec3 = Vec3::new(0.0, 0.0, -1.0);

/// Orientation of the upper arm's frame for `arm`'s shoulder angles.
pub fn upper_arm_frame(arm: &Arm, side: Side) -> Mat3 {
    let s = side.sign();
    Mat3::from_rotation_y(-arm.shoulder_pitch)
        * Mat3::from_rotation_x(s * arm.shoulder_roll)
        * Mat3::from_rotation_z(-s * arm.shoulder_yaw)
}

/// Unit directions of the upper arm and forearm for `arm`, the elbow bending forward (about
/// −y at the zero pose, the canonical elbow).
pub fn arm_directions(arm: &Arm, side: Side) -> (Vec3, Vec3) {
    arm_directions_about(arm, side, Vec3::NEG_Y)
}

/// As [`arm_directions`] for an elbow whose flexion turns about `elbow_axis` (body frame at
/// the zero pose, e.g. the OP3's, which bends toward the body's midline).
pub fn arm_directions_about(arm: &Arm, side: Side, elbow_axis: Vec3) -> (Vec3, Vec3) {
    let frame = upper_arm_frame(arm, side);
    let upper = frame * DOWN;
    let axis = elbow_axis.normalize_or(Vec3::NEG_Y);
    let fore = frame * (Mat3::from_axis_angle(axis, arm.elbow) * DOWN);
    (upper, fore)
}

/// Arm angles that point the upper arm along `upper` and bend the elbow to meet `fore`
/// (both unit vectors in the body frame). `with_yaw` says whether the robot can turn the
/// upper arm; without it the forearm stays in the plane the shoulder gives it.
pub fn solve_arm(upper: Vec3, fore: Vec3, side: Side, with_yaw: bool) -> Arm {
    let s = side.sign();
    let roll = (s * upper.y).clamp(-1.0, 1.0).asin();
    // Near ±90° roll the pitch is undefined; shrink it smoothly with cos(roll).
    let pitch = upper.x.atan2(-upper.z) * smooth_weight(roll.cos(), 0.05, 0.2);
    let elbow = upper.dot(fore).clamp(-1.0, 1.0).acos();
    let mut arm = Arm {
        shoulder_pitch: pitch,
        shoulder_roll: roll,
        shoulder_yaw: 0.0,
        elbow,
    };
    if with_yaw {
        let local = upper_arm_frame(&arm, side).transpose() * fore;
        // The bend direction is meaningless with a straight elbow; fade the yaw out.
        let yaw = (-s * local.y).atan2(local.x);
        arm.shoulder_yaw = yaw * smooth_weight(elbow.sin(), 0.1, 0.35);
    }
    arm
}

/// Arm angles for a robot whose elbow bends toward the body's midline in the plane of the
/// shoulder roll (the OP3's). Pitch then chooses the arm's plane, and roll and elbow form a
/// planar two-link chain in it, so the best such an arm can do is to put its hand where the
/// dancer's is: the wrist `upper * upper_len + fore * fore_len` is reached exactly (within
/// reach), and the elbow lands wherever that puts it.
pub fn solve_arm_frontal(
    upper: Vec3,
    fore: Vec3,
    side: Side,
    upper_len: f32,
    fore_len: f32,
) -> Arm {
    let s = side.sign();
    let wrist = upper * upper_len + fore * fore_len;
    // Pitch turns the plane spanned by the lateral axis and "down" about the lateral axis.
    let along = wrist.x.hypot(wrist.z);
    let pitch = if along > 1e-6 {
        wrist.x.atan2(-wrist.z)
    } else {
        0.0
    };
    let outward = s * wrist.y;
    let reach = along
        .hypot(outward)
        .clamp((upper_len - fore_len).abs() + 1e-6, upper_len + fore_len);
    let cos_interior = (upper_len * upper_len + fore_len * fore_len - reach * reach)
        / (2.0 * upper_len * fore_len);
    let elbow = std::f32::consts::PI - cos_interior.clamp(-1.0, 1.0).acos();
    // The upper arm sits outward of the wrist direction by the triangle's shoulder angle.
    let toward_wrist = outward.atan2(along);
    let shoulder = (fore_len * elbow.sin()).atan2(upper_len + fore_len * elbow.cos());
    Arm {
        shoulder_pitch: pitch,
        shoulder_roll: toward_wrist + shoulder,
        shoulder_yaw: 0.0,
        elbow,
    }
}

/// Orientation of the thigh's frame for `leg`'s hip angles.
pub fn thigh_frame(leg: &Leg, side: Side) -> Mat3 {
    let s = side.sign();
    Mat3::from_rotation_z(s * leg.hip_yaw)
        * Mat3::from_rotation_x(s * leg.hip_roll)
        * Mat3::from_rotation_y(-leg.hip_pitch)
}

/// Orientation of the shank's frame for `leg`.
pub fn shank_frame(leg: &Leg, side: Side) -> Mat3 {
    thigh_frame(leg, side) * Mat3::from_rotation_y(leg.knee)
}

/// Orientation of the foot's frame (x heel to toe, z up out of the sole) for `leg`.
pub fn foot_frame(leg: &Leg, side: Side) -> Mat3 {
    shank_frame(leg, side)
        * Mat3::from_rotation_y(-leg.ankle_pitch)
        * Mat3::from_rotation_x(side.sign() * leg.ankle_roll)
}

/// Unit directions of the thigh, the shank and the foot (heel to toe) for `leg`.
pub fn leg_directions(leg: &Leg, side: Side) -> (Vec3, Vec3, Vec3) {
    (
        thigh_frame(leg, side) * DOWN,
        shank_frame(leg, side) * DOWN,
        foot_frame(leg, side) * Vec3::X,
    )
}

/// Leg angles that point the thigh along `thigh` and bend the knee to meet `shank`, with the
/// hip turned by `hip_yaw` (radians, + toes out) first.
pub fn solve_leg(thigh: Vec3, shank: Vec3, hip_yaw: f32, side: Side) -> Leg {
    let s = side.sign();
    let unyawed = Mat3::from_rotation_z(-s * hip_yaw) * thigh;
    // thigh = Rz · Rx(s·roll) · Ry(−pitch) · down  ⇒  x = sin p, y = s·cos p·sin r, z = −cos p·cos r
    let pitch = unyawed.x.clamp(-1.0, 1.0).asin();
    let roll = (s * unyawed.y).atan2(-unyawed.z);
    let knee = thigh.dot(shank).clamp(-1.0, 1.0).acos();
    Leg {
        hip_yaw,
        hip_roll: roll,
        hip_pitch: pitch,
        knee,
        ankle_pitch: 0.0,
        ankle_roll: 0.0,
    }
}

/// Ankle angles that keep the sole level with the pelvis's floor plane: pitch undoes the
/// thigh and shank (knee − hip pitch); roll undoes the hip roll (abduction turns a rigid
/// sole outward, so the ankle turns it back in).
pub fn level_foot(leg: &mut Leg) {
    leg.ankle_pitch = leg.knee - leg.hip_pitch;
    leg.ankle_roll = -leg.hip_roll;
}

/// Hip-to-ankle distance of a leg of `thigh` and `shank` with the knee bent by `knee`
/// (radians).
pub fn leg_span(thigh: f32, shank: f32, knee: f32) -> f32 {
    (thigh * thigh + shank * shank + 2.0 * thigh * shank * knee.cos()).sqrt()
}

/// 0 below `lo`, 1 above `hi`, smooth in between.
pub(crate) fn smooth_weight(x: f32, lo: f32, hi: f32) -> f32 {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4
    }

    #[test]
    fn anatomical_signs() {
        let fwd = Arm {
            shoulder_pitch: 1.0,
            ..Default::default()
        };
        assert!(arm_directions(&fwd, Side::Left).0.x > 0.8);
        let out = Arm {
            shoulder_roll: 1.0,
            ..Default::default()
        };
        assert!(arm_directions(&out, Side::Left).0.y > 0.8);
        assert!(arm_directions(&out, Side::Right).0.y < -0.8);
        let bent = Arm {
            elbow: 1.5,
            ..Default::default()
        };
        assert!(
            arm_directions(&bent, Side::Right).1.x > 0.9,
            "forearm swings forward"
        );
        let inward = Arm {
            elbow: 1.5,
            shoulder_yaw: 1.0,
            ..Default::default()
        };
        assert!(
            arm_directions(&inward, Side::Left).1.y < -0.5,
            "internal rotation is medial"
        );
        assert!(arm_directions(&inward, Side::Right).1.y > 0.5);

        let knee = Leg {
            knee: 1.0,
            ..Default::default()
        };
        assert!(
            leg_directions(&knee, Side::Left).1.x < -0.8,
            "shank swings back"
        );
        let toes_out = Leg {
            hip_yaw: 0.5,
            ..Default::default()
        };
        assert!(leg_directions(&toes_out, Side::Left).2.y > 0.4);
        assert!(leg_directions(&toes_out, Side::Right).2.y < -0.4);
        let abducted = Leg {
            hip_roll: 0.3,
            ..Default::default()
        };
        assert!(leg_directions(&abducted, Side::Right).0.y < -0.25);
        let toes_up = Leg {
            ankle_pitch: 0.4,
            ..Default::default()
        };
        assert!(leg_directions(&toes_up, Side::Left).2.z > 0.35);
        let everted = Leg {
            ankle_roll: 0.4,
            ..Default::default()
        };
        let sole = |side| foot_frame(&everted, side) * Vec3::NEG_Z;
        assert!(
            sole(Side::Left).y > 0.35,
            "eversion turns the left sole to the left"
        );
        assert!(sole(Side::Right).y < -0.35);
    }

    #[test]
    fn level_foot_keeps_the_sole_flat() {
        for side in [Side::Left, Side::Right] {
            let mut leg = Leg {
                hip_pitch: 0.4,
                knee: 0.9,
                hip_roll: 0.12,
                ..Default::default()
            };
            level_foot(&mut leg);
            let sole = foot_frame(&leg, side) * Vec3::Z;
            assert!((sole - Vec3::Z).length() < 1e-4, "{side:?}: {sole}");
        }
    }

    proptest! {
        #[test]
        fn arm_round_trip(p in -1.5f32..2.5, r in -0.3f32..1.3, y in -1.0f32..1.0, e in 0.4f32..2.2, left in any::<bool>()) {
            let side = if left { Side::Left } else { Side::Right };
            let arm = Arm { shoulder_pitch: p, shoulder_roll: r, shoulder_yaw: y, elbow: e };
            let (u, f) = arm_directions(&arm, side);
            let solved = solve_arm(u, f, side, true);
            let (u2, f2) = arm_directions(&solved, side);
            prop_assert!(close(u, u2), "{u} vs {u2}");
            prop_assert!(close(f, f2), "{f} vs {f2}");
        }

        #[test]
        fn frontal_arm_reaches_the_wrist(p in -1.5f32..1.5, r in 0.0f32..1.5, e in 0.1f32..1.8, left in any::<bool>()) {
            let side = if left { Side::Left } else { Side::Right };
            let elbow_axis = Vec3::X * -side.sign();
            let arm = Arm { shoulder_pitch: p, shoulder_roll: r, shoulder_yaw: 0.0, elbow: e };
            let (u, f) = arm_directions_about(&arm, side, elbow_axis);
            let solved = solve_arm_frontal(u, f, side, 0.09, 0.145);
            let (u2, f2) = arm_directions_about(&solved, side, elbow_axis);
            let (w, w2) = (u * 0.09 + f * 0.145, u2 * 0.09 + f2 * 0.145);
            prop_assert!((w - w2).length() < 1e-4, "{w} vs {w2} from {arm:?} -> {solved:?}");
            prop_assert!(close(u, u2) && close(f, f2));
        }

        #[test]
        fn leg_round_trip(yaw in -0.5f32..0.5, r in -0.5f32..0.5, p in -1.2f32..1.4, k in 0.0f32..2.2, left in any::<bool>()) {
            let side = if left { Side::Left } else { Side::Right };
            let leg = Leg { hip_yaw: yaw, hip_roll: r, hip_pitch: p, knee: k, ..Default::default() };
            let (t, s, _) = leg_directions(&leg, side);
            let solved = solve_leg(t, s, yaw, side);
            prop_assert!((solved.hip_roll - r).abs() < 1e-3 && (solved.hip_pitch - p).abs() < 1e-3);
            prop_assert!((solved.knee - k).abs() < 2e-3);
        }
    }
}
