//! The robot's own forward kinematics from its joint angles and segment lengths, in the
//! canonical chains of [`super::chains`]: what the robot's body looks like, for measures and
//! pictures.

use super::angles::{BodyAngles, Trunk};
use super::chains::{Side, arm_directions_about, leg_directions};
use crate::robot::{JointFunction, Robot};
use glam::{Mat3, Vec3};

/// Points of the robot's body in its pelvis frame (x forward, y left, z up), metres.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotPoints {
    /// Pelvis centre (the origin).
    pub pelvis: Vec3,
    /// Neck base, between the shoulders.
    pub neck: Vec3,
    /// Head top.
    pub head: Vec3,
    /// Shoulder, elbow, wrist: left then right.
    pub arms: [[Vec3; 3]; 2],
    /// Hip, knee, ankle, toe: left then right.
    pub legs: [[Vec3; 4]; 2],
}

/// Points in [`RobotPoints::moving`]: neck, head, both arms' three and both legs' four.
pub const MOVING_POINTS: usize = 16;

impl RobotPoints {
    /// Every point but the pelvis (the frame's origin, which never moves in it): what a
    /// robot's kinematic beats are measured on.
    pub fn moving(&self) -> [Vec3; MOVING_POINTS] {
        let [[ls, le, lw], [rs, re, rw]] = self.arms;
        let [[lh, lk, la, lt], [rh, rk, ra, rt]] = self.legs;
        [
            self.neck, self.head, ls, le, lw, rs, re, rw, lh, lk, la, lt, rh, rk, ra, rt,
        ]
    }
}

/// The moving points of the robot at one frame of servo angles (`robot`'s joint order).
pub fn moving_points(robot: &Robot, frame: &[f32]) -> [Vec3; MOVING_POINTS] {
    points(robot, &body_angles(robot, frame)).moving()
}

/// The axes the robot's elbows bend about (body frame, zero pose), left then right.
pub fn elbow_axes(robot: &Robot) -> [Vec3; 2] {
    let axis = |f| robot.joint(f).map_or(Vec3::NEG_Y, |j| j.axis);
    [axis(JointFunction::LElbow), axis(JointFunction::RElbow)]
}

/// Orientation of the torso (shoulders, neck) in the pelvis frame for `trunk`'s waist and
/// chest angles.
pub fn trunk_frame(t: &Trunk) -> Mat3 {
    Mat3::from_rotation_z(t.waist_yaw)
        * Mat3::from_rotation_y(t.waist_pitch + t.chest_pitch)
        * Mat3::from_rotation_x(-(t.waist_roll + t.chest_roll))
}

/// Where the shoulder joint centre of `side` sits in the pelvis frame, for a torso turned by
/// `trunk` (from [`trunk_frame`]).
pub fn shoulder(robot: &Robot, trunk: Mat3, side: Side) -> Vec3 {
    let k = &robot.kinematics;
    trunk * Vec3::new(0.0, side.sign() * 0.5 * k.shoulder_width.0, k.torso.0)
}

/// Joint positions of `robot` posed at `angles`.
pub fn points(robot: &Robot, angles: &BodyAngles) -> RobotPoints {
    let k = &robot.kinematics;
    let elbows = elbow_axes(robot);
    let t = &angles.trunk;
    let trunk = trunk_frame(t);
    let neck = trunk * Vec3::new(0.0, 0.0, k.torso.0);
    let head_dir =
        trunk * Mat3::from_rotation_z(t.head_pan) * Mat3::from_rotation_y(t.head_tilt) * Vec3::Z;
    let mut out = RobotPoints {
        pelvis: Vec3::ZERO,
        neck,
        head: neck + k.neck.0 * head_dir,
        ..RobotPoints::default()
    };
    for (i, side) in [Side::Left, Side::Right].into_iter().enumerate() {
        let arm = if i == 0 {
            &angles.left_arm
        } else {
            &angles.right_arm
        };
        let (upper, fore) = arm_directions_about(arm, side, elbows[i]);
        let shoulder = shoulder(robot, trunk, side);
        let elbow = shoulder + trunk * upper * k.upper_arm.0;
        out.arms[i] = [shoulder, elbow, elbow + trunk * fore * k.forearm.0];
        let leg = if i == 0 {
            &angles.left_leg
        } else {
            &angles.right_leg
        };
        let (thigh, shank, foot) = leg_directions(leg, side);
        let hip = Vec3::new(0.0, side.sign() * 0.5 * k.hip_width.0, 0.0);
        let knee = hip + thigh * k.thigh.0;
        let ankle = knee + shank * k.shank.0;
        out.legs[i] = [hip, knee, ankle, ankle + foot * (1.5 * k.ankle_height.0)];
    }
    out
}

/// The angles of one trajectory frame (in `robot`'s joint order) as [`BodyAngles`]; joints
/// the robot lacks stay at zero, as its body does.
pub fn body_angles(robot: &Robot, frame: &[f32]) -> BodyAngles {
    let mut angles = BodyAngles::default();
    for (joint, &v) in robot.joints.iter().zip(frame) {
        angles.set(joint.function, v);
    }
    angles
}
