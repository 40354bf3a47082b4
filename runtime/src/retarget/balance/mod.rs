//! Balance leg mode: the legs follow the dancer's weight, bounce, foot lifts and hip turn
//! while the robot's centre of mass stays over its feet.
//!
//! Per frame: the dancer's support ([`dancer`]) says how the weight is shared between the
//! feet, how high each foot is lifted and how far the pelvis turns over the feet. The robot
//! keeps its feet on their standing spots, soles flat ([`leg_ik`]); its centre of mass (from
//! the robot file's link masses, arms and head included) goes to the same share of the way
//! from one foot to the other, stopping short of a foot's centre by a margin; a foot lifts only
//! while the centre of mass is over the other one. The pelvis is placed so that the centre of
//! mass lands there: the legs move the centre as they move, so the placement is iterated.
//!
//! Each frame's plan is quasi-static; [`state`] carries it through time, so that the
//! weight moves with a bounded acceleration and a foot lifts only over the other.

pub mod dancer;
pub mod leg_ik;
pub mod state;

use super::angles::{BodyAngles, Leg};
use super::chains::{Side, leg_span, smooth_weight};
use super::human::HumanFrame;
use super::robot_fk;
use super::stance::StanceReference;
use crate::robot::{MassModel, Robot};
use glam::{Mat3, Vec3};
use leg_ik::flat_foot_leg;
pub use state::BalanceState;

/// How far balance mode may bend, shift and lift, and how strongly it follows the dancer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceLimits {
    /// Knee bend when the dancer stands tallest, radians (also the straightest a leg gets).
    pub knee_standing: f32,
    /// Deepest knee bend, radians.
    pub knee_deepest: f32,
    /// Robot bounce per unit of dancer bounce, both as fractions of leg length.
    pub bounce_gain: f32,
    /// How far short of a foot's centre the centre of mass stops, metres.
    pub com_margin: f32,
    /// How quickly the centre of mass follows the dancer's weight: natural frequency, rad/s.
    pub com_omega: f32,
    /// Its largest acceleration, m/s².
    pub com_max_accel: f32,
    /// How much of the centre of mass's fore-aft offset from the ankles the pelvis makes up
    /// (0: the hips stay over the ankles, as in stance mode; 1: the centre of mass is put
    /// over them).
    pub fore_aft_gain: f32,
    /// Highest foot lift as a fraction of the robot's leg length.
    pub max_lift_fraction: f32,
    /// Robot lift per unit of dancer lift, both as fractions of leg length.
    pub lift_gain: f32,
    /// Robot pelvis turn per unit of the dancer's.
    pub twist_gain: f32,
    /// Largest turn of the pelvis over the planted feet, radians.
    pub max_twist: f32,
}

/// The defaults come from `legs_report --record` and the physics check over the 61
/// dance-with-melody files (docs/results.md, "Balanced legs"): the fewest falls found while
/// still shifting the weight. Foot lifts are off (`lift_gain` 0): every setting that lifted
/// a foot fell in more files.
impl Default for BalanceLimits {
    fn default() -> Self {
        BalanceLimits {
            knee_standing: 12f32.to_radians(),
            knee_deepest: 55f32.to_radians(),
            bounce_gain: 1.5,
            com_margin: 0.029,
            com_omega: 6.0,
            com_max_accel: 0.4,
            fore_aft_gain: 0.0,
            max_lift_fraction: 0.15,
            lift_gain: 0.0,
            twist_gain: 1.5,
            max_twist: 20f32.to_radians(),
        }
    }
}

/// Placements of the pelvis tried to bring the centre of mass onto its target: each moves
/// it by the miss, which the legs' share of the mass shrinks geometrically.
const PLACEMENTS: usize = 5;

/// The robot's plan for one frame: in the floor frame (x forward, y left, z up; the feet's
/// standing spots at y = ±hip width / 2, z = 0 at the ankles' standing height).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalancePlan {
    /// Where the centre of mass is asked to be, across the feet, metres.
    pub com_target_y: f32,
    /// Each ankle's lift off its spot, metres: left, right.
    pub lift: [f32; 2],
    /// The pelvis's turn over the feet, radians.
    pub twist: f32,
    /// The hip line's height above the ankles before any shift lowers it, metres.
    pub height: f32,
}

/// What the robot does with its legs for `human`.
pub fn plan(
    human: &HumanFrame,
    reference: &StanceReference,
    limits: &BalanceLimits,
    robot: &Robot,
) -> BalancePlan {
    let k = &robot.kinematics;
    let (thigh, shank, half) = (k.thigh.0, k.shank.0, 0.5 * k.hip_width.0);
    let s = &human.support;
    let leg = human.leg_length.max(0.1);
    // Standing tallest, a hip shifted over its foot by up to half the hip width (the most
    // a full weight shift asks) still reaches the floor: the shift never lowers the pelvis.
    let reach = leg_span(thigh, shank, limits.knee_standing);
    let tallest = (reach * reach - half * half).max(0.0).sqrt();
    let lowest = leg_span(thigh, shank, limits.knee_deepest).min(tallest);
    let bounce =
        ((reference.standing_height - s.pelvis_over_floor) / leg).max(0.0) * limits.bounce_gain;
    let height = (tallest - bounce * (thigh + shank)).clamp(lowest, tallest);

    let most = (half - limits.com_margin).max(0.0);
    let com_target_y = ((s.weight_left - 0.5) * 2.0 * half).clamp(-most, most);
    let max_lift = limits.max_lift_fraction * (thigh + shank);
    let lift = [Side::Left, Side::Right].map(|side| {
        let i = usize::from(side == Side::Right);
        // The foot lifts only as far as the centre of mass has reached the other foot.
        let from_other = (com_target_y + side.sign() * half).abs();
        let carried = 1.0
            - smooth_weight(
                from_other,
                limits.com_margin + 0.002,
                limits.com_margin + 0.012,
            );
        (s.lift[i] / leg * (thigh + shank) * limits.lift_gain).min(max_lift) * carried
    });
    BalancePlan {
        com_target_y,
        lift,
        twist: (s.twist * limits.twist_gain).clamp(-limits.max_twist, limits.max_twist),
        height,
    }
}

/// Both legs (left, right) carrying out `plan` under the upper body of `upper` (its arms,
/// trunk and head already retargeted): feet on their spots or lifted, soles flat, the centre
/// of mass on the plan's target.
pub fn legs(
    plan: &BalancePlan,
    limits: &BalanceLimits,
    robot: &Robot,
    masses: &MassModel,
    upper: &BodyAngles,
) -> (Leg, Leg) {
    let k = &robot.kinematics;
    let (thigh, shank, half) = (k.thigh.0, k.shank.0, 0.5 * k.hip_width.0);
    let max_reach = leg_span(thigh, shank, limits.knee_standing);
    let turn = Mat3::from_rotation_z(plan.twist);
    let sides = [Side::Left, Side::Right];
    let hip = |pelvis: Vec3, side: Side| pelvis + turn * Vec3::new(0.0, side.sign() * half, 0.0);
    let spot = |i: usize, side: Side| Vec3::new(0.0, side.sign() * half, plan.lift[i]);
    let mut pelvis = Vec3::new(0.0, plan.com_target_y, plan.height);
    let mut angles = *upper;
    for _ in 0..PLACEMENTS {
        pelvis.z = plan.height;
        for (i, side) in sides.into_iter().enumerate() {
            // A hip shifted off its spot lowers so that the leg still reaches the floor.
            let (hip, spot) = (hip(pelvis, side), spot(i, side));
            let across = (spot - hip).truncate().length();
            let highest = spot.z + (max_reach * max_reach - across * across).max(0.0).sqrt();
            pelvis.z = pelvis.z.min(highest);
        }
        for (i, side) in sides.into_iter().enumerate() {
            let leg = flat_foot_leg(
                turn.transpose() * (spot(i, side) - hip(pelvis, side)),
                -plan.twist,
                side,
                thigh,
                shank,
                max_reach,
            );
            if i == 0 {
                angles.left_leg = leg;
            } else {
                angles.right_leg = leg;
            }
        }
        let com = pelvis + turn * centre_of_mass(robot, masses, &angles);
        pelvis.x -= limits.fore_aft_gain * com.x;
        pelvis.y += plan.com_target_y - com.y;
    }
    (angles.left_leg, angles.right_leg)
}

/// The robot's centre of mass posed at `angles`, pelvis frame, metres.
pub fn centre_of_mass(robot: &Robot, masses: &MassModel, angles: &BodyAngles) -> Vec3 {
    let points = robot_fk::points(robot, angles);
    let trunk = robot_fk::trunk_frame(&angles.trunk);
    let legs = points.legs.map(|[hip, knee, ankle, _]| [hip, knee, ankle]);
    masses.centre(trunk, &points.arms, &legs)
}
