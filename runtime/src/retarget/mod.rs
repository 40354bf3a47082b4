//! Retargeting: SMPL body motion to a robot's joint angles, inside its limits.
//!
//! Per frame ([`Retargeter::frame`]): forward kinematics of the dancer, limb directions in
//! the chest and pelvis frames ([`human`]), then each limb chain solved onto the robot's
//! joint axes ([`chains`]), with the legs either following the dancer ([`LegMode::Full`]) or
//! bouncing and swaying on planted feet ([`LegMode::Stance`], [`stance`]) or balanced over
//! them ([`LegMode::Balance`], [`balance`]), and the arms
//! kept off the body where the robot file gives its envelope ([`clearance`]). Per motion
//! ([`Retargeter::motion`]): joints the pose holds past a limit re-centred ([`recentre`]),
//! then soft limits and rate fitting per joint ([`limits`]).
//!
//! Rest-pose correction: angles are measured against a limb hanging straight down, which is
//! every robot's zero pose, from bone directions that [`human`] takes along SMPL's ideal
//! T-pose axes; so SMPL's T-pose retargets to arms out at 90° and straight legs.

pub mod angles;
pub mod balance;
pub mod chains;
pub mod clearance;
pub mod human;
#[cfg(feature = "lab")]
pub mod measures;
pub mod recentre;
pub mod robot_fk;
pub mod stance;
pub mod trajectory;

use crate::motion::{Motion, fk};
use crate::robot::{JointFunction, Robot};
use angles::{BodyAngles, Leg, Trunk};
use balance::{BalanceLimits, BalanceState};
use chains::{Side, level_foot, solve_arm, solve_arm_frontal, solve_leg};
use human::{HumanFrame, Limbs};
use stance::{StanceLimits, StanceReference, stance_legs};
pub use trajectory::RobotTrajectory;

use crate::robot::limits;

/// How the legs follow the dancer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LegMode {
    /// Feet stay planted; knees and hips bounce and sway within a stable range.
    #[default]
    Stance,
    /// Legs follow the dancer's weight, bounce, foot lifts and hip turn with the centre of
    /// mass kept over the feet (needs the robot file's `[mass]`).
    Balance,
    /// Legs follow the dancer's limb directions (the robot may step, slide or fall).
    Full,
}

/// A leg mode the robot cannot do.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LegModeError {
    /// Balance needs link masses.
    #[error(
        "robot {robot}: --legs balance needs the robot file's [mass] table (link masses, see \
         robots/op3.toml); use --legs stance"
    )]
    NoMasses {
        /// The robot's name.
        robot: String,
    },
}

impl LegMode {
    /// Whether `robot` can move its legs this way.
    pub fn check(self, robot: &Robot) -> Result<(), LegModeError> {
        match self {
            LegMode::Balance if robot.masses.is_none() => Err(LegModeError::NoMasses {
                robot: robot.name.clone(),
            }),
            _ => Ok(()),
        }
    }
}

/// Retargeting options.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    /// Leg mode.
    pub leg_mode: LegMode,
    /// Stance mode's range and gains.
    pub stance: StanceLimits,
    /// Balance mode's range and gains.
    pub balance: BalanceLimits,
}

fn is_leg(f: JointFunction) -> bool {
    use JointFunction as F;
    matches!(
        f,
        F::LHipYaw
            | F::LHipRoll
            | F::LHipPitch
            | F::LKnee
            | F::LAnklePitch
            | F::LAnkleRoll
            | F::RHipYaw
            | F::RHipRoll
            | F::RHipPitch
            | F::RKnee
            | F::RAnklePitch
            | F::RAnkleRoll
    )
}

/// The soft margin before each limit: 8% of the range, at most 6°.
fn soft_margin(min: f32, max: f32) -> f32 {
    (0.08 * (max - min)).min(6f32.to_radians())
}

fn foot_pitch(foot: glam::Vec3) -> f32 {
    foot.z.atan2(foot.x.hypot(foot.y))
}

/// Hip yaw (+ toes out) from the thigh's lateral axis: yawing turns it about the vertical,
/// pitching turns the thigh about it, rolling tilts it without moving it forward or back.
fn hip_yaw(lateral: glam::Vec3, side: Side) -> f32 {
    (-side.sign() * lateral.x).atan2(lateral.y)
}

/// Retargets SMPL poses onto one robot.
#[derive(Debug, Clone)]
pub struct Retargeter<'r> {
    robot: &'r Robot,
    options: Options,
    arm_yaw: [bool; 2],
    frontal_elbow: [bool; 2],
    has_chest: bool,
}

impl<'r> Retargeter<'r> {
    /// A retargeter for `robot`.
    pub fn new(robot: &'r Robot, options: Options) -> Self {
        let has = |f| robot.joint(f).is_some();
        Retargeter {
            robot,
            options,
            arm_yaw: [
                has(JointFunction::LShoulderYaw),
                has(JointFunction::RShoulderYaw),
            ],
            // An elbow hinged like the shoulder roll (but bending inward) makes a planar arm.
            frontal_elbow: [
                (JointFunction::LElbow, Side::Left),
                (JointFunction::RElbow, Side::Right),
            ]
            .map(|(f, side)| {
                robot
                    .joint(f)
                    .is_some_and(|j| j.axis.dot(glam::Vec3::X * side.sign()) < -0.9)
            }),
            has_chest: has(JointFunction::ChestPitch) || has(JointFunction::ChestRoll),
        }
    }

    /// The robot.
    pub fn robot(&self) -> &'r Robot {
        self.robot
    }

    /// Joint angles for one dancer frame, before limits; balance mode places the legs as
    /// that frame alone asks (see [`Self::frame_in`]).
    pub fn frame(&self, human: &HumanFrame, reference: &StanceReference) -> BodyAngles {
        self.frame_in(human, reference, None)
    }

    /// Joint angles for one dancer frame, before limits: in balance mode, the next frame
    /// after `balance` (which it advances), or as this frame alone asks without it.
    pub fn frame_in(
        &self,
        human: &HumanFrame,
        reference: &StanceReference,
        balance: Option<&mut BalanceState>,
    ) -> BodyAngles {
        let mut out = BodyAngles::default();
        for (i, side) in [Side::Left, Side::Right].into_iter().enumerate() {
            let limbs: &Limbs = if i == 0 { &human.left } else { &human.right };
            let arm = if self.frontal_elbow[i] {
                let k = &self.robot.kinematics;
                solve_arm_frontal(
                    limbs.upper_arm,
                    limbs.forearm,
                    side,
                    k.upper_arm.0,
                    k.forearm.0,
                )
            } else {
                solve_arm(limbs.upper_arm, limbs.forearm, side, self.arm_yaw[i])
            };
            if i == 0 {
                out.left_arm = arm
            } else {
                out.right_arm = arm
            }
        }
        let (left, right) = match self.options.leg_mode {
            // Balance starts from stance: a robot without masses keeps its stance legs.
            LegMode::Stance | LegMode::Balance => {
                let k = &self.robot.kinematics;
                stance_legs(
                    human,
                    reference,
                    &self.options.stance,
                    k.thigh.0,
                    k.shank.0,
                    k.hip_width.0,
                )
            }
            LegMode::Full => (
                self.full_leg(&human.left, Side::Left),
                self.full_leg(&human.right, Side::Right),
            ),
        };
        out.left_leg = left;
        out.right_leg = right;
        out.trunk = self.trunk(human);
        if let (LegMode::Balance, Some(masses)) = (self.options.leg_mode, &self.robot.masses) {
            // The arms' clearance looks at the thighs, the legs' balance at the arms: stand
            // the legs under the arms as retargeted, clear the arms, then stand them again.
            let limits = &self.options.balance;
            let mut plan = balance::plan(human, reference, limits, self.robot);
            if let Some(state) = balance {
                plan = state.step(&plan, limits, 0.5 * self.robot.kinematics.hip_width.0);
            }
            (out.left_leg, out.right_leg) = balance::legs(&plan, limits, self.robot, masses, &out);
            clearance::clear_arms(self.robot, &mut out);
            (out.left_leg, out.right_leg) = balance::legs(&plan, limits, self.robot, masses, &out);
        } else {
            clearance::clear_arms(self.robot, &mut out);
        }
        out
    }

    fn full_leg(&self, limbs: &Limbs, side: Side) -> Leg {
        let mut leg = solve_leg(
            limbs.thigh,
            limbs.shank,
            hip_yaw(limbs.thigh_lateral, side),
            side,
        );
        level_foot(&mut leg);
        leg.ankle_pitch += foot_pitch(limbs.foot);
        leg
    }

    fn trunk(&self, human: &HumanFrame) -> Trunk {
        let t = &human.trunk;
        let (waist, chest) = if self.has_chest {
            let lower = t.lower_spine;
            (
                lower,
                [
                    t.spine[0] - lower[0],
                    t.spine[1] - lower[1],
                    t.spine[2] - lower[2],
                ],
            )
        } else {
            (t.spine, [0.0; 3])
        };
        Trunk {
            waist_yaw: waist[0],
            waist_pitch: waist[1],
            waist_roll: waist[2],
            chest_pitch: chest[1],
            chest_roll: chest[2],
            head_pan: t.head[0],
            head_tilt: t.head[1],
        }
    }

    /// One frame's servo angles (radians, the robot's joint order) inside the soft limits:
    /// the streaming form of [`Retargeter::motion`], without rate fitting (which needs the
    /// whole motion; the output loop's rate limiters bound speed instead).
    pub fn limited_frame(
        &self,
        human: &HumanFrame,
        reference: &StanceReference,
        balance: &mut BalanceState,
        out: &mut [f32],
    ) {
        let angles = self.frame_in(human, reference, Some(balance));
        for (o, joint) in out.iter_mut().zip(&self.robot.joints) {
            let (min, max) = joint.limits_radians();
            *o = limits::soft_clamp(angles.get(joint.function), min, max, soft_margin(min, max));
        }
    }

    /// [`Self::limited_frame`] of every one of `humans` into `out`, frames × joints, with
    /// `balance` carried through them.
    pub fn limited_frames(
        &self,
        humans: &[HumanFrame],
        reference: &StanceReference,
        balance: &mut BalanceState,
        out: &mut Vec<f32>,
    ) {
        let joints = self.robot.joints.len();
        out.clear();
        out.resize(humans.len() * joints, 0.0);
        for (human, frame) in humans.iter().zip(out.chunks_mut(joints)) {
            self.limited_frame(human, reference, balance, frame);
        }
    }

    /// The robot's moving points at every frame of `motion` retargeted whole
    /// ([`Self::motion`]), so beat sync can time the dance by what the robot will show.
    pub fn motion_points(&self, motion: &Motion) -> Vec<[glam::Vec3; robot_fk::MOVING_POINTS]> {
        let trajectory = self.motion(motion);
        let fps = motion.fps.get();
        let mut frame = vec![0.0f32; self.robot.joints.len()];
        (0..trajectory.frames())
            .map(|f| {
                trajectory.sample_into(f as f64 / fps, &mut frame);
                robot_fk::moving_points(self.robot, &frame)
            })
            .collect()
    }

    /// Fit each joint's column (radians at `fps`, inside its limits) to its speed and
    /// acceleration limits with [`limits::fit_rates`], then lift the shoulder rolls back
    /// clear of the body: what the servos can play, with the dance's timing.
    pub fn fit_rates(&self, columns: &mut [Vec<f32>], fps: f64) {
        for (col, joint) in columns.iter_mut().zip(&self.robot.joints) {
            limits::fit_rates(
                col,
                fps,
                joint.max_velocity.to_radians_per_second().0,
                joint.max_accel.to_radians_per_second2().0,
            );
            let (min, max) = joint.limits_radians();
            for v in col.iter_mut() {
                *v = v.clamp(min, max);
            }
        }
        self.restore_clearance(columns, fps);
    }

    /// Rate fitting shrinks the clearance raise of the shoulder roll with the rest of the
    /// motion; lift each roll again by what it lacks, held ±0.4 s and smoothed so the lift has no
    /// step, within the roll's limits.
    fn restore_clearance(&self, columns: &mut [Vec<f32>], fps: f64) {
        let joints = &self.robot.joints;
        let frames = columns.first().map_or(0, Vec::len);
        let mut lack = [vec![0.0f32; frames], vec![0.0f32; frames]];
        let mut frame = vec![0.0f32; joints.len()];
        for t in 0..frames {
            for (v, col) in frame.iter_mut().zip(columns.iter()) {
                *v = col[t];
            }
            let angles = robot_fk::body_angles(self.robot, &frame);
            let need = clearance::clearing_rolls(self.robot, &angles);
            let have = [
                angles.left_arm.shoulder_roll,
                angles.right_arm.shoulder_roll,
            ];
            for side in 0..2 {
                if let Some(n) = need[side] {
                    lack[side][t] = (n - have[side]).max(0.0);
                }
            }
        }
        let half = (fps * 0.1).round().max(1.0) as usize;
        for (side, function) in [JointFunction::LShoulderRoll, JointFunction::RShoulderRoll]
            .into_iter()
            .enumerate()
        {
            let Some(c) = joints.iter().position(|j| j.function == function) else {
                continue;
            };
            if lack[side].iter().all(|&l| l == 0.0) {
                continue;
            }
            let (min, max) = joints[c].limits_radians();
            let lift = limits::smooth_cover(&lack[side], half);
            for (v, l) in columns[c].iter_mut().zip(lift) {
                *v = (*v + l).clamp(min, max);
            }
        }
    }

    /// Retarget a whole motion: every frame, then soft limits and rate fitting per joint.
    pub fn motion(&self, motion: &Motion) -> RobotTrajectory {
        let humans: Vec<HumanFrame> = motion
            .poses
            .iter()
            .map(|p| HumanFrame::from_globals(&fk::forward(p)))
            .collect();
        let reference = StanceReference::from_frames(&humans);
        let joints = &self.robot.joints;
        let mut columns: Vec<Vec<f32>> = vec![Vec::with_capacity(humans.len()); joints.len()];
        let mut balance = BalanceState::new(motion.fps.get());
        for h in &humans {
            let angles = self.frame_in(h, &reference, Some(&mut balance));
            for (col, joint) in columns.iter_mut().zip(joints) {
                col.push(angles.get(joint.function));
            }
        }
        for (col, joint) in columns.iter_mut().zip(joints) {
            let (min, max) = joint.limits_radians();
            let margin = soft_margin(min, max);
            // The legs are placed inside their range by their mode (and balance would not
            // survive a shift); every other joint held past a limit is re-centred.
            if !is_leg(joint.function) {
                recentre::recentre(col, min, max, margin, motion.fps.get());
            }
            for v in col.iter_mut() {
                *v = limits::soft_clamp(*v, min, max, margin);
            }
        }
        self.fit_rates(&mut columns, motion.fps.get());
        RobotTrajectory::from_columns(
            motion.fps,
            joints.iter().map(|j| j.name.clone()).collect(),
            &columns,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Pose;
    use glam::Quat;

    fn op3() -> Robot {
        crate::robot::load("op3").unwrap()
    }

    fn angles_of(pose: &Pose, mode: LegMode) -> BodyAngles {
        let robot = op3();
        let r = Retargeter::new(
            &robot,
            Options {
                leg_mode: mode,
                ..Options::default()
            },
        );
        let human = HumanFrame::from_globals(&fk::forward(pose));
        let reference = StanceReference {
            standing_height: human.pelvis_height,
            sway_centre: human.pelvis_sway,
        };
        r.frame(&human, &reference)
    }

    fn deg(r: f32) -> f32 {
        r.to_degrees()
    }

    #[test]
    fn t_pose_is_arms_out_and_legs_straight() {
        let a = angles_of(&Pose::standing(), LegMode::Full);
        for arm in [a.left_arm, a.right_arm] {
            assert!((deg(arm.shoulder_roll) - 90.0).abs() < 0.5, "{arm:?}");
            assert!(deg(arm.elbow).abs() < 0.5 && deg(arm.shoulder_pitch).abs() < 1.0);
        }
        for leg in [a.left_leg, a.right_leg] {
            for v in [
                leg.hip_roll,
                leg.hip_pitch,
                leg.knee,
                leg.hip_yaw,
                leg.ankle_pitch,
                leg.ankle_roll,
            ] {
                assert!(deg(v).abs() < 0.5, "{leg:?}");
            }
        }
        assert!(deg(a.trunk.head_pan).abs() < 0.5 && deg(a.trunk.head_tilt).abs() < 0.5);
    }

    #[test]
    fn arm_down_forward_and_bent() {
        let mut pose = Pose::standing();
        // SMPL's left arm lies along +x; a −90° turn about the forward axis (z) hangs it down.
        pose.rotations[16] = Quat::from_rotation_z(-std::f32::consts::FRAC_PI_2);
        // The right arm lies along −x; −90° about up (y) swings it forward (+z).
        pose.rotations[17] = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        pose.rotations[19] = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2 * 0.5);
        let a = angles_of(&pose, LegMode::Full);
        assert!(
            deg(a.left_arm.shoulder_roll).abs() < 3.0,
            "{:?}",
            a.left_arm
        );
        assert!(
            deg(a.left_arm.shoulder_pitch).abs() < 5.0,
            "{:?}",
            a.left_arm
        );
        assert!(
            (deg(a.right_arm.shoulder_pitch) - 90.0).abs() < 5.0,
            "{:?}",
            a.right_arm
        );
        assert!(
            (deg(a.right_arm.elbow) - 45.0).abs() < 5.0,
            "{:?}",
            a.right_arm
        );
    }

    #[test]
    fn full_legs_follow_a_knee_bend_and_stance_stays_planted() {
        let mut pose = Pose::standing();
        // Flexion turns SMPL's shank (−y) toward the back (−z): +x rotation at the knee.
        pose.rotations[4] = Quat::from_rotation_x(1.0);
        let full = angles_of(&pose, LegMode::Full);
        assert!(
            (full.left_leg.knee - 1.0).abs() < 0.05,
            "{:?}",
            full.left_leg
        );
        assert!(full.right_leg.knee.abs() < 0.02);

        let stance = angles_of(&Pose::standing(), LegMode::Stance);
        let standing_knee = StanceLimits::default().knee_standing;
        for leg in [stance.left_leg, stance.right_leg] {
            assert!((leg.knee - standing_knee).abs() < 1e-3, "{leg:?}");
            assert!(
                (leg.ankle_pitch - (leg.knee - leg.hip_pitch)).abs() < 1e-5,
                "flat feet"
            );
            assert!(leg.hip_roll.abs() < 1e-4);
        }
    }

    #[test]
    fn stance_bends_with_the_dancer_but_no_deeper_than_its_limit() {
        let robot = op3();
        let r = Retargeter::new(&robot, Options::default());
        let mut human = HumanFrame::from_globals(&fk::forward(&Pose::standing()));
        let reference = StanceReference {
            standing_height: human.pelvis_height,
            sway_centre: human.pelvis_sway,
        };
        let tall = r.frame(&human, &reference).left_leg.knee;
        human.pelvis_height -= 0.1;
        let bounce = r.frame(&human, &reference).left_leg.knee;
        human.pelvis_height -= 5.0;
        let deepest = r.frame(&human, &reference).left_leg.knee;
        human.pelvis_sway = 1.0;
        let swayed = r.frame(&human, &reference);
        assert!(bounce > tall + 0.1, "{tall} -> {bounce}");
        assert!(
            (deepest - StanceLimits::default().knee_deepest).abs() < 0.02,
            "{deepest}"
        );
        assert!(
            swayed.left_leg.hip_roll < 0.0 && swayed.right_leg.hip_roll > 0.0,
            "{swayed:?}"
        );
        assert!((swayed.left_leg.ankle_roll + swayed.left_leg.hip_roll).abs() < 1e-5);
    }

    #[test]
    fn balance_puts_the_centre_of_mass_over_the_loaded_foot_with_soles_flat() {
        let robot = op3();
        let masses = robot.masses.unwrap();
        let r = Retargeter::new(
            &robot,
            Options {
                leg_mode: LegMode::Balance,
                ..Options::default()
            },
        );
        let mut human = HumanFrame::from_globals(&fk::forward(&Pose::standing()));
        let reference = StanceReference {
            standing_height: human.pelvis_height,
            sway_centre: human.pelvis_sway,
        };
        let half = 0.5 * robot.kinematics.hip_width.0;
        let most = half - BalanceLimits::default().com_margin;
        for (weight_left, want) in [(0.5, 0.0), (1.0, most), (0.0, -most)] {
            human.support.weight_left = weight_left;
            let a = r.frame(&human, &reference);
            // The centre of mass, in the floor frame: the pelvis sits above the feet's midpoint
            // shifted by what puts the centre of mass on its target.
            let p = robot_fk::points(&robot, &a);
            let feet_mid = 0.5 * (p.legs[0][2] + p.legs[1][2]);
            let com = balance::centre_of_mass(&robot, &masses, &a) - feet_mid;
            assert!((com.y - want).abs() < 2e-3, "weight {weight_left}: {com}");
            // Fore and aft the hips stay over the ankles, as in stance.
            let hips_mid = 0.5 * (p.legs[0][0] + p.legs[1][0]);
            assert!(
                (hips_mid.x - feet_mid.x).abs() < 1e-3,
                "{hips_mid} over {feet_mid}"
            );
            for (leg, side) in [(a.left_leg, Side::Left), (a.right_leg, Side::Right)] {
                let sole = chains::foot_frame(&leg, side) * glam::Vec3::Z;
                assert!(
                    (sole - glam::Vec3::Z).length() < 1e-3,
                    "{side:?} sole {sole}"
                );
            }
            // The feet stay a hip width apart, on their spots.
            assert!((p.legs[0][2].y - p.legs[1][2].y - 2.0 * half).abs() < 1e-3);
        }
    }
}
