//! How faithful a retargeted dance is: limb-direction error between the dancer and the
//! robot. (Beat alignment of either against the music is [`crate::eval::bas`].)

use super::angles::BodyAngles;
use super::chains::{Side, arm_directions_about, leg_directions};
use super::human::HumanFrame;
use glam::Vec3;

/// Mean angle between the dancer's and the robot's limbs, degrees, per joint group.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimbError {
    /// Upper arms and forearms (chest frame).
    pub arms_deg: f32,
    /// Thighs and shanks (pelvis frame).
    pub legs_deg: f32,
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Limb-direction error of one frame, for a robot whose elbows bend about `elbow_axes`
/// (see [`super::robot_fk::elbow_axes`]).
pub fn limb_error(human: &HumanFrame, robot: &BodyAngles, elbow_axes: [Vec3; 2]) -> LimbError {
    let mut arms = 0.0;
    let mut legs = 0.0;
    let sides = [
        (
            Side::Left,
            &human.left,
            &robot.left_arm,
            &robot.left_leg,
            elbow_axes[0],
        ),
        (
            Side::Right,
            &human.right,
            &robot.right_arm,
            &robot.right_leg,
            elbow_axes[1],
        ),
    ];
    for (side, limbs, arm, leg, elbow) in sides {
        let (upper, fore) = arm_directions_about(arm, side, elbow);
        arms += angle_deg(upper, limbs.upper_arm) + angle_deg(fore, limbs.forearm);
        let (thigh, shank, _) = leg_directions(leg, side);
        legs += angle_deg(thigh, limbs.thigh) + angle_deg(shank, limbs.shank);
    }
    LimbError {
        arms_deg: arms / 4.0,
        legs_deg: legs / 4.0,
    }
}
