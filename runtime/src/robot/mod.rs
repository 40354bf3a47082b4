//! Robots: one TOML file per robot describes its servos, the joint each drives in the
//! anatomical convention of [`function`], its limits and poses, and its segment lengths.
//!
//! For the retargeting and playback: [`load`] a shipped robot or a user's file, find joints
//! with [`Robot::joint`], turn joint angles into goals with [`Joint::to_ticks`] (clamped to
//! the joint limits, so no goal outside them can be produced) and positions back with
//! [`Joint::from_ticks`]; [`Robot::bus`] or [`Robot::apply_goal_limits`] narrow the bus's own
//! goal clamp to the same limits, a second safety layer; [`Robot::sim_bus`] builds simulated
//! servos for tests and `--sim`. [`calibrate`] measures zero offsets and ranges by hand.
//!
//! # The robot file
//!
//! ```toml
//! [robot]
//! name = "op3"                      # what --robot takes for a shipped robot
//! description = "one line"
//! sources = ["where each fact comes from"]
//!
//! [bus]
//! protocol = "2.0"                  # "1.0", "2.0", "sts" or "scs"
//! baud = 2000000                    # must be a rate every servo model supports
//!
//! [kinematics]                      # metres, see Kinematics
//! shoulder_width_m = 0.177
//! hip_width_m = 0.108
//! upper_arm_m = 0.0904
//! forearm_m = 0.145
//! thigh_m = 0.11015
//! shank_m = 0.110
//! ankle_height_m = 0.0305
//! torso_m = 0.1295
//! neck_m = 0.064
//!
//! [envelope]                        # optional, metres, see BodyEnvelope: keeps the arms
//! torso_half_width_m = 0.065        #   off the torso, the thighs and each other
//! torso_front_m = 0.045
//! torso_back_m = 0.076
//! limb_radius_m = 0.021
//!
//! [mass]                            # optional, see MassModel: what --legs balance needs
//! torso_kg = 1.497                  # torso, head and pelvis
//! torso_com_m = [-0.0125, 0.0, 0.1067]  # pelvis frame, zero pose
//! upper_arm_kg = 0.1893             # each side; *_com = fraction along the segment
//! upper_arm_com = 0.47
//! forearm_kg = 0.0413
//! forearm_com = 0.49
//! hip_kg = 0.1907                   # at the hip joint
//! thigh_kg = 0.1154
//! thigh_com = 0.76
//! shank_kg = 0.0402
//! shank_com = 0.50
//! foot_kg = 0.2482                  # at the ankle
//!
//! [power]                           # optional: what effort is judged against
//! supply_v = 11.1
//! stall_torque_nm = { "XM430-W350" = 3.8 }  # every joint's model, at supply_v
//!
//! [[joint]]                         # one per servo
//! name = "r_knee"                   # free text, unique
//! id = 13                           # servo id, unique, 0..=252
//! model = "XM430-W350"              # a model of `pamd models`, speaking bus.protocol
//! function = "r_knee"               # a JointFunction, unique
//! # axis = [0.0, 1.0, 0.0]          # only where it differs from the function's canonical axis
//! direction = -1                    # 1 or -1: servo_deg = direction * joint_deg + zero_offset_deg
//! zero_offset_deg = 0.0             # servo angle in the zero pose, from the centre tick
//! min_deg = 0.0                     # joint limits, joint frame; min < max, both within
//! max_deg = 140.0                   #   the servo's range after direction and offset
//! max_velocity_dps = 230.0          # positive, at most the model's no-load speed
//! max_accel_dps2 = 1500.0           # positive
//! rest_deg = 140.0                  # within the limits (see Joint::rest)
//! safe_deg = 20.0                   # within the limits (see Joint::safe)
//! ```
//!
//! Unknown keys are refused; `pamd robot check FILE` lists every problem with its line.

mod baud;
pub mod calibrate;
mod error;
mod file;
pub mod function;
pub mod limits;
pub mod link;
pub mod mass;
mod shipped;
mod validate;

pub use error::{Problem, Problems, RobotError};
pub use function::{JointFunction, Side};
pub use mass::MassModel;
pub use shipped::shipped;

use crate::bus::sim::SimBus;
use crate::bus::{BusConfig, Goal, ProtocolBus, ServoBus, Transport};
use crate::robot::limits::RateLimiter;
use crate::units::{Degrees, DegreesPerSecond, DegreesPerSecond2, Metres, Radians};
use bridge::control_table::{ServoModel, names};
use bridge::{Protocol, ServoId, Ticks};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// Segment lengths for a simple forward kinematics of the robot in its zero pose.
///
/// Shoulders and hips are the joint centres where the upper arm and thigh rotate; the torso
/// runs from the hip line up to the shoulder line, the neck from the shoulder line up to the
/// head's tilt axis, the ankle height from the ankle axis down to the sole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Distance between the two shoulder joint centres.
    pub shoulder_width: Metres,
    /// Distance between the two hip joint centres.
    pub hip_width: Metres,
    /// Shoulder to elbow.
    pub upper_arm: Metres,
    /// Elbow to wrist (or hand tip where the robot has no wrist).
    pub forearm: Metres,
    /// Hip to knee.
    pub thigh: Metres,
    /// Knee to ankle.
    pub shank: Metres,
    /// Ankle axis to the sole.
    pub ankle_height: Metres,
    /// Hip line to shoulder line, vertically.
    pub torso: Metres,
    /// Shoulder line to the head's tilt axis, vertically.
    pub neck: Metres,
    /// The body's volume, where the robot file gives it: retargeting keeps the arms out.
    pub envelope: Option<BodyEnvelope>,
}

/// The torso as a box and the limbs as capsules, in the body frame at the zero pose: what
/// the arms must not press into (the torso from the hip line to the shoulder line, the thighs
/// swept out to the torso's width, and the other arm across the midline).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyEnvelope {
    /// Half the width of the torso and hips, from the midline.
    pub torso_half_width: Metres,
    /// How far the torso reaches forward of the hip and shoulder joint centres.
    pub torso_front: Metres,
    /// How far the torso reaches behind them.
    pub torso_back: Metres,
    /// Radius of the arm and thigh links.
    pub limb_radius: Metres,
}

/// One servo and the joint it drives.
///
/// Angles are in the joint frame of [`function`] (degrees, 0 in the zero pose). The servo
/// angle, measured from the model's centre tick, is `direction * joint + zero_offset`.
#[derive(Debug, Clone)]
pub struct Joint {
    /// The name in the robot file (often the vendor's name for the joint).
    pub name: String,
    /// The servo's id on the bus.
    pub id: ServoId,
    /// The servo model.
    pub model: &'static ServoModel,
    /// What the joint does.
    pub function: JointFunction,
    /// Unit rotation axis of a positive angle, body frame, zero pose (the function's
    /// canonical axis unless the file says otherwise).
    pub axis: Vec3,
    /// `1.0` where a positive joint angle turns the servo positive, else `-1.0`.
    pub direction: f32,
    /// Servo angle at the joint's zero.
    pub zero_offset: Degrees,
    /// Lowest joint angle allowed.
    pub min: Degrees,
    /// Highest joint angle allowed.
    pub max: Degrees,
    /// Fastest the joint may be driven.
    pub max_velocity: DegreesPerSecond,
    /// Hardest the joint may be accelerated.
    pub max_accel: DegreesPerSecond2,
    /// Rest pose: where playback leaves the robot before torque goes off, chosen to be
    /// stable without torque (crouched or sitting).
    pub rest: Degrees,
    /// Safe pose: a standing pose held with torque on, reachable from anywhere; playback
    /// eases into it at the start and holds it when it has nothing newer to play.
    pub safe: Degrees,
}

/// Ticks a goal may lie beyond an exact limit through float rounding.
const TICK_EPSILON: f32 = 1e-3;

impl Joint {
    /// The output loop's rate limiter for this joint, at rest at `position`.
    pub fn rate_limiter(&self, position: Radians) -> RateLimiter {
        RateLimiter::new(
            position.0,
            self.max_velocity.to_radians_per_second().0,
            self.max_accel.to_radians_per_second2().0,
        )
    }

    /// The joint limits as plain radians, lowest first: the units the retargeting's angle
    /// columns and the output loop's limiters work in.
    pub fn limits_radians(&self) -> (f32, f32) {
        (self.min.to_radians().0, self.max.to_radians().0)
    }

    /// The servo angle of a joint angle.
    pub fn joint_to_servo(&self, joint: Degrees) -> Degrees {
        Degrees(self.direction * joint.0 + self.zero_offset.0)
    }

    /// The joint angle of a servo angle.
    pub fn servo_to_joint(&self, servo: Degrees) -> Degrees {
        Degrees((servo.0 - self.zero_offset.0) * self.direction)
    }

    /// The servo angle of a position, from the model's centre tick.
    pub fn servo_degrees(&self, position: Ticks) -> Degrees {
        let p = self.model.position;
        Degrees((position.0 - p.center_tick) as f32 * p.degrees_per_tick())
    }

    fn exact_ticks(&self, joint: Degrees) -> f32 {
        let p = self.model.position;
        p.center_tick as f32 + self.joint_to_servo(joint).0 / p.degrees_per_tick()
    }

    /// `angle` within the joint limits; NaN becomes the safe pose.
    pub fn clamp(&self, angle: Degrees) -> Degrees {
        let (lo, hi) = (self.min.0, self.max.0.max(self.min.0));
        let a = if angle.0.is_nan() {
            self.safe.0
        } else {
            angle.0
        };
        // f32::max/min rather than clamp: no panic even on a hand-built joint with NaN limits.
        Degrees(a.max(lo).min(hi))
    }

    /// The goal for a joint angle, clamped into [`Joint::tick_limits`]: never outside the
    /// joint limits, whatever the angle (±∞ go to the nearer limit, NaN to the safe pose).
    pub fn to_ticks(&self, angle: Radians) -> Ticks {
        let exact = self.exact_ticks(self.clamp(angle.to_degrees()));
        let (lo, hi) = self.tick_limits();
        let t = if exact.is_finite() {
            exact.round() as i32
        } else {
            lo.0
        };
        Ticks(t).clamp(lo, hi)
    }

    /// The joint angle of a servo position (not clamped: a servo moved by hand may be
    /// anywhere).
    pub fn from_ticks(&self, position: Ticks) -> Radians {
        self.servo_to_joint(self.servo_degrees(position))
            .to_radians()
    }

    /// The lowest and highest goal ticks whose angles lie within the joint limits (and
    /// within the model's tick range).
    pub fn tick_limits(&self) -> (Ticks, Ticks) {
        let (a, b) = (self.exact_ticks(self.min), self.exact_ticks(self.max));
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let p = self.model.position;
        let lo = ((lo - TICK_EPSILON).ceil() as i32).clamp(p.min_tick, p.max_tick);
        let hi = ((hi + TICK_EPSILON).floor() as i32).clamp(p.min_tick, p.max_tick);
        (Ticks(lo), Ticks(hi.max(lo)))
    }
}

/// A robot: its bus and its joints.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Short name (`op3`).
    pub name: String,
    /// One line about it.
    pub description: String,
    /// Where each fact in its file comes from.
    pub sources: Vec<String>,
    /// The bus protocol.
    pub protocol: Protocol,
    /// The bus baud rate, bits per second.
    pub baud: u32,
    /// Segment lengths.
    pub kinematics: Kinematics,
    /// Every servo, in file order.
    pub joints: Vec<Joint>,
    /// Link masses, where the robot file gives them: what balanced legs need.
    pub masses: Option<MassModel>,
    /// The supply and the servos' stall torque there, where the robot file gives them.
    pub power: Option<Power>,
}

/// `[power]`: the robot's supply voltage and each servo model's stall torque at it, from
/// the datasheets: what effort is judged against.
#[derive(Debug, Clone, PartialEq)]
pub struct Power {
    /// Supply voltage, volts.
    pub supply_v: f32,
    /// Stall torque per servo model name at `supply_v`, N·m.
    pub stall_torque_nm: std::collections::BTreeMap<String, f32>,
    /// Where the figures come from.
    pub sources: Vec<String>,
}

impl Robot {
    /// The joint that does `function`, if the robot has one.
    pub fn joint(&self, function: JointFunction) -> Option<&Joint> {
        self.joints.iter().find(|j| j.function == function)
    }

    /// The joint with this name.
    pub fn joint_named(&self, name: &str) -> Option<&Joint> {
        self.joints.iter().find(|j| j.name == name)
    }

    /// The servo ids, in file order.
    pub fn ids(&self) -> Vec<ServoId> {
        self.joints.iter().map(|j| j.id).collect()
    }

    /// One goal per joint, in file order, for the joint angle `angle` gives each joint
    /// (clamped by [`Joint::to_ticks`]).
    pub fn goals(&self, mut angle: impl FnMut(&Joint) -> Radians) -> Vec<Goal> {
        self.joints
            .iter()
            .map(|j| Goal {
                id: j.id,
                position: j.to_ticks(angle(j)),
            })
            .collect()
    }

    /// Goals of the rest pose (see [`Joint::rest`]).
    pub fn rest_goals(&self) -> Vec<Goal> {
        self.goals(|j| j.rest.to_radians())
    }

    /// Goals of the safe pose (see [`Joint::safe`]).
    pub fn safe_goals(&self) -> Vec<Goal> {
        self.goals(|j| j.safe.to_radians())
    }

    /// Tell `bus` each servo's model (unless it already knows it from a ping) and narrow its
    /// goal clamp to the joint limits, so even a goal computed elsewhere cannot leave them.
    pub fn apply_goal_limits<T: Transport>(
        &self,
        bus: &mut ProtocolBus<T>,
    ) -> Result<(), RobotError> {
        for j in &self.joints {
            match bus.model(j.id) {
                Some(m)
                    if m.model_number != j.model.model_number || m.protocol != j.model.protocol =>
                {
                    return Err(RobotError::ModelMismatch {
                        id: j.id,
                        expected: j.model.name,
                        found: m.name,
                    });
                }
                Some(_) => {}
                None => bus.add_servo(j.id, j.model),
            }
            let (lo, hi) = j.tick_limits();
            bus.set_goal_limits(j.id, lo, hi)?;
        }
        Ok(())
    }

    /// A bus to this robot over `transport`: the robot's protocol, every servo declared,
    /// goal limits applied.
    pub fn bus<T: Transport>(&self, transport: T) -> Result<ProtocolBus<T>, RobotError> {
        let mut bus = ProtocolBus::new(transport, BusConfig::new(self.protocol));
        self.apply_goal_limits(&mut bus)?;
        Ok(bus)
    }

    /// Simulated servos for this robot, configured like a set-up robot: right models and
    /// ids, return delay 0, position limits at the joint limits, each shaft at its rest pose
    /// with torque off. Wire time is paced at the robot's baud rate.
    pub fn sim_bus(&self) -> Result<SimBus, RobotError> {
        let mut sim = SimBus::new(self.protocol, self.baud, true);
        for j in &self.joints {
            let servo = sim
                .add(j.id, j.model)
                .map_err(|reason| RobotError::Simulation { id: j.id, reason })?;
            let (lo, hi) = j.tick_limits();
            servo.set(names::RETURN_DELAY_TIME, 0);
            servo.set(names::MIN_POSITION_LIMIT, lo.0);
            servo.set(names::MAX_POSITION_LIMIT, hi.0);
            let rest = j.to_ticks(j.rest.to_radians());
            servo.set(names::GOAL_POSITION, rest.0);
            servo.set_position(f64::from(rest.0));
        }
        Ok(sim)
    }
}

/// A robot file's text and where it came from, before parsing.
#[derive(Debug, Clone)]
pub struct RobotSource {
    /// How to name it in messages: the path, or `robots/NAME.toml` for a shipped robot.
    pub origin: String,
    /// The file, if it was read from disk.
    pub path: Option<PathBuf>,
    /// The TOML text.
    pub text: String,
}

impl RobotSource {
    /// Parse and check it.
    pub fn parse(&self) -> Result<Robot, RobotError> {
        parse(&self.text, &self.origin)
    }
}

/// The text of a shipped robot (by name) or of a robot file (by path).
pub fn source(name_or_path: &str) -> Result<RobotSource, RobotError> {
    if let Some((name, text)) = shipped().iter().find(|(n, _)| *n == name_or_path) {
        return Ok(RobotSource {
            origin: format!("robots/{name}.toml"),
            path: None,
            text: (*text).to_string(),
        });
    }
    let path = Path::new(name_or_path);
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(RobotSource {
            origin: path.display().to_string(),
            path: Some(path.to_path_buf()),
            text,
        }),
        Err(source) if source.kind() == std::io::ErrorKind::NotFound => Err(RobotError::NotFound {
            name: name_or_path.to_string(),
            known: shipped()
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
            source,
        }),
        Err(source) => Err(RobotError::Read {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// Load a shipped robot by name (`op3`) or a robot file by path, and check it.
pub fn load(name_or_path: &str) -> Result<Robot, RobotError> {
    source(name_or_path)?.parse()
}

/// Parse and check robot-file `text`; `origin` names it in messages.
pub fn parse(text: &str, origin: &str) -> Result<Robot, RobotError> {
    let file: file::RobotFile = toml::from_str(text).map_err(|e| RobotError::Parse {
        file: origin.to_string(),
        line: e.span().map(|s| validate::line_of(text, s.start)),
        message: e.message().trim().to_string(),
    })?;
    validate::validate(file, text, origin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use bridge::control_table::{AX_12A, XM430_W350};

    fn joint(model: &'static ServoModel, direction: f32, offset: f32) -> Joint {
        Joint {
            name: "j".into(),
            id: ServoId(1),
            model,
            function: JointFunction::LKnee,
            axis: JointFunction::LKnee.canonical_axis(),
            direction,
            zero_offset: Degrees(offset),
            min: Degrees(-10.0),
            max: Degrees(120.0),
            max_velocity: DegreesPerSecond(200.0),
            max_accel: DegreesPerSecond2(1000.0),
            rest: Degrees(30.0),
            safe: Degrees(5.0),
        }
    }

    #[test]
    fn ticks_follow_direction_and_offset() {
        let j = joint(&XM430_W350, 1.0, 0.0);
        assert_eq!(j.to_ticks(Radians(0.0)), Ticks(2048));
        assert_eq!(j.to_ticks(Degrees(90.0).to_radians()), Ticks(3072));
        let j = joint(&XM430_W350, -1.0, 90.0);
        // servo = -90 + 90 = 0 at joint 90.
        assert_eq!(j.to_ticks(Degrees(90.0).to_radians()), Ticks(2048));
        assert!((j.from_ticks(Ticks(2048)).to_degrees().0 - 90.0).abs() < 1e-3);
        let a = joint(&AX_12A, 1.0, 0.0);
        assert_eq!(a.to_ticks(Radians(0.0)), Ticks(512));
    }

    #[test]
    fn goals_are_clamped_and_nan_holds_the_safe_pose() {
        let j = joint(&XM430_W350, -1.0, 10.0);
        let (lo, hi) = j.tick_limits();
        assert!(lo < hi);
        assert_eq!(
            j.to_ticks(Radians(f32::INFINITY)),
            j.to_ticks(Degrees(120.0).to_radians())
        );
        assert_eq!(
            j.to_ticks(Radians(f32::NEG_INFINITY)),
            j.to_ticks(Degrees(-10.0).to_radians())
        );
        assert_eq!(
            j.to_ticks(Radians(f32::NAN)),
            j.to_ticks(Degrees(5.0).to_radians())
        );
        // Direction -1: the highest joint angle is the lowest tick.
        assert_eq!(j.to_ticks(Degrees(1000.0).to_radians()), lo);
    }

    #[test]
    fn a_hand_built_joint_with_nonsense_limits_does_not_panic() {
        let mut j = joint(&XM430_W350, 1.0, 0.0);
        j.min = Degrees(f32::NAN);
        j.max = Degrees(-50.0);
        j.safe = Degrees(f32::NAN);
        let t = j.to_ticks(Radians(f32::NAN));
        let (lo, hi) = j.tick_limits();
        assert!(lo <= t && t <= hi);
        let p = XM430_W350.position;
        assert!(p.min_tick <= t.0 && t.0 <= p.max_tick);
    }
}
