//! Checks a parsed robot file and builds the [`Robot`], collecting every problem with the
//! line, joint and field it concerns, so a user fixes a file in one pass.

use super::error::{Problem, Problems, RobotError};
use super::file::{JointEntry, RobotFile};
use super::{BodyEnvelope, Joint, JointFunction, Kinematics, MassModel, Power, Robot, baud};
use crate::units::{Degrees, DegreesPerSecond, DegreesPerSecond2, Metres};
use bridge::control_table::{self, MODELS, ServoModel};
use bridge::{Protocol, ServoId};
use glam::Vec3;
use std::collections::{HashMap, HashSet};
use toml::Spanned;

/// Longest segment a servo humanoid plausibly has; longer is a unit mistake (mm for m).
const MAX_SEGMENT_M: f32 = 2.0;
/// Largest acceleration accepted; beyond it a value is surely not in °/s².
const MAX_ACCEL_DPS2: f32 = 100_000.0;

/// 1-based line of a byte offset.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()
        .iter()
        .take(offset)
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

struct Collector<'a> {
    text: &'a str,
    problems: Vec<Problem>,
}

impl Collector<'_> {
    /// A number as the file wrote it where the f32 it was read into cannot show it (1e300
    /// reads as inf).
    fn shown(&self, at: &Spanned<f32>) -> String {
        let v = *at.get_ref();
        let span = at.span();
        match self.text.get(span.clone()) {
            Some(written) if !v.is_finite() && !written.trim().is_empty() => {
                written.trim().to_string()
            }
            _ => v.to_string(),
        }
    }

    fn push<T>(&mut self, at: &Spanned<T>, joint: Option<&str>, field: &str, message: String) {
        let span = at.span();
        // Defaulted values carry an empty span at 0: no line to point at.
        let line = (span.end > 0).then(|| line_of(self.text, span.start));
        self.problems.push(Problem {
            line,
            joint: joint.map(str::to_string),
            field: field.to_string(),
            message,
        });
    }
}

/// The protocol named in a robot file: `1.0`, `2.0`, `sts`, `scs`, or the CLI names.
pub(crate) fn parse_protocol(s: &str) -> Option<Protocol> {
    match s.to_ascii_lowercase().as_str() {
        "1.0" | "1" | "dxl1" => Some(Protocol::Dxl1),
        "2.0" | "2" | "dxl2" => Some(Protocol::Dxl2),
        "sts" => Some(Protocol::Sts),
        "scs" => Some(Protocol::Scs),
        _ => None,
    }
}

/// The servo angles a model's position ticks cover, degrees from its centre tick.
pub(crate) fn servo_range(model: &ServoModel) -> (f32, f32) {
    let p = model.position;
    let dpt = p.degrees_per_tick();
    (
        (p.min_tick - p.center_tick) as f32 * dpt,
        (p.max_tick - p.center_tick) as f32 * dpt,
    )
}

/// Check `file` (parsed from `text`, read from `origin`) and build the robot.
pub(crate) fn validate(file: RobotFile, text: &str, origin: &str) -> Result<Robot, RobotError> {
    let mut c = Collector {
        text,
        problems: Vec::new(),
    };

    let name = file.robot.name.get_ref().trim().to_string();
    if name.is_empty() {
        c.push(&file.robot.name, None, "robot.name", "is empty".into());
    }

    let protocol = parse_protocol(file.bus.protocol.get_ref());
    if protocol.is_none() {
        c.push(
            &file.bus.protocol,
            None,
            "bus.protocol",
            format!(
                "'{}' is no protocol (expected \"1.0\", \"2.0\", \"sts\" or \"scs\")",
                file.bus.protocol.get_ref()
            ),
        );
    }
    let baud_value = *file.bus.baud.get_ref();
    let baud = u32::try_from(baud_value).ok().filter(|&b| b > 0);
    if baud.is_none() {
        c.push(
            &file.bus.baud,
            None,
            "bus.baud",
            format!("{baud_value} is not a baud rate (bits per second, positive)"),
        );
    }

    for (key, value) in file.kinematics.fields() {
        let v = *value.get_ref();
        if !(v.is_finite() && v > 0.0 && v <= MAX_SEGMENT_M) {
            let shown = c.shown(value);
            c.push(
                value,
                None,
                &format!("kinematics.{key}"),
                format!("{shown} is not a length in metres in (0, {MAX_SEGMENT_M}]"),
            );
        }
    }
    for (key, value) in file.envelope.iter().flat_map(|e| e.fields()) {
        let v = *value.get_ref();
        if !(v.is_finite() && v > 0.0 && v <= MAX_SEGMENT_M) {
            let shown = c.shown(value);
            c.push(
                value,
                None,
                &format!("envelope.{key}"),
                format!("{shown} is not a length in metres in (0, {MAX_SEGMENT_M}]"),
            );
        }
    }
    let envelope = file.envelope.as_ref().map(|e| BodyEnvelope {
        torso_half_width: Metres(*e.torso_half_width_m.get_ref()),
        torso_front: Metres(*e.torso_front_m.get_ref()),
        torso_back: Metres(*e.torso_back_m.get_ref()),
        limb_radius: Metres(*e.limb_radius_m.get_ref()),
    });
    let masses = file.mass.as_ref().and_then(|m| check_masses(&mut c, m));
    let k = &file.kinematics;
    let kinematics = Kinematics {
        shoulder_width: Metres(*k.shoulder_width_m.get_ref()),
        hip_width: Metres(*k.hip_width_m.get_ref()),
        upper_arm: Metres(*k.upper_arm_m.get_ref()),
        forearm: Metres(*k.forearm_m.get_ref()),
        thigh: Metres(*k.thigh_m.get_ref()),
        shank: Metres(*k.shank_m.get_ref()),
        ankle_height: Metres(*k.ankle_height_m.get_ref()),
        torso: Metres(*k.torso_m.get_ref()),
        neck: Metres(*k.neck_m.get_ref()),
        envelope,
    };

    if file.joints.is_empty() {
        c.problems.push(Problem {
            line: None,
            joint: None,
            field: "joint".into(),
            message: "the file has no [[joint]] table".into(),
        });
    }

    let mut joints = Vec::new();
    let mut ids: HashMap<u8, String> = HashMap::new();
    let mut functions: HashMap<JointFunction, String> = HashMap::new();
    let mut names: HashSet<String> = HashSet::new();
    let mut baud_checked_for: Vec<&'static str> = Vec::new();
    for entry in &file.joints {
        let j = entry.get_ref();
        if let Some(joint) = check_joint(&mut c, j, protocol) {
            if let Some(other) = ids.insert(joint.id.0, joint.name.clone()) {
                c.push(
                    &j.id,
                    Some(&joint.name),
                    "id",
                    format!("id {} is already used by joint '{other}'", joint.id),
                );
            }
            if let Some(other) = functions.insert(joint.function, joint.name.clone()) {
                c.push(
                    &j.function,
                    Some(&joint.name),
                    "function",
                    format!("{} is already driven by joint '{other}'", joint.function),
                );
            }
            if !names.insert(joint.name.clone()) {
                c.push(
                    &j.name,
                    Some(&joint.name),
                    "name",
                    "another joint has this name".into(),
                );
            }
            if let Some(b) = baud {
                let supported = baud::supported(joint.model);
                if !supported.contains(&b) && !baud_checked_for.contains(&joint.model.name) {
                    baud_checked_for.push(joint.model.name);
                    c.push(
                        &file.bus.baud,
                        None,
                        "bus.baud",
                        format!(
                            "{} cannot run at {b} bps (supported: {})",
                            joint.model.name,
                            supported
                                .iter()
                                .map(u32::to_string)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    );
                }
            }
            joints.push(joint);
        }
    }

    let power = file
        .power
        .as_ref()
        .and_then(|p| check_power(&mut c, p, &joints));

    match (protocol, baud, c.problems.is_empty()) {
        (Some(protocol), Some(baud), true) => Ok(Robot {
            name,
            description: file.robot.description.trim().to_string(),
            // The masses' sources join the robot's; the power's stay with it.
            sources: file
                .robot
                .sources
                .into_iter()
                .chain(file.mass.into_iter().flat_map(|m| m.sources))
                .collect(),
            protocol,
            baud,
            kinematics,
            joints,
            masses,
            power,
        }),
        _ => Err(RobotError::Invalid {
            file: origin.to_string(),
            problems: Problems(c.problems),
        }),
    }
}

/// Check one `[[joint]]`; `None` if it is too broken to build (its problems are recorded).
fn check_joint(c: &mut Collector<'_>, j: &JointEntry, protocol: Option<Protocol>) -> Option<Joint> {
    let id_value = *j.id.get_ref();
    let label = if j.name.get_ref().trim().is_empty() {
        c.push(
            &j.name,
            None,
            "name",
            format!("joint with id {id_value} has an empty name"),
        );
        format!("id {id_value}")
    } else {
        j.name.get_ref().trim().to_string()
    };
    let who = Some(label.as_str());
    let before = c.problems.len();

    let id = match u8::try_from(id_value) {
        Ok(v) if v <= ServoId::MAX => Some(ServoId(v)),
        _ => {
            c.push(
                &j.id,
                who,
                "id",
                format!("{id_value} is not a servo id (0..={})", ServoId::MAX),
            );
            None
        }
    };

    let model = control_table::model_by_name(j.model.get_ref());
    match model {
        None => c.push(
            &j.model,
            who,
            "model",
            format!(
                "unknown servo model '{}' (known: {})",
                j.model.get_ref(),
                MODELS.iter().map(|m| m.name).collect::<Vec<_>>().join(", ")
            ),
        ),
        Some(m) => {
            if let Some(p) = protocol
                && m.protocol != p
            {
                c.push(
                    &j.model,
                    who,
                    "model",
                    format!("{} speaks {}, the bus is {}", m.name, m.protocol, p),
                );
            }
        }
    }

    let function = match j.function.get_ref().parse::<JointFunction>() {
        Ok(f) => Some(f),
        Err(e) => {
            c.push(&j.function, who, "function", e.to_string());
            None
        }
    };

    let axis = match &j.axis {
        None => function.map(JointFunction::canonical_axis),
        Some(a) => {
            let v = a.get_ref();
            let vec = (v.len() == 3).then(|| Vec3::new(v[0], v[1], v[2]));
            match vec.filter(|v| v.is_finite() && v.length() > 1e-3) {
                Some(v) => Some(v.normalize()),
                None => {
                    c.push(
                        a,
                        who,
                        "axis",
                        format!("{v:?} is not a non-zero 3-vector [x, y, z]"),
                    );
                    None
                }
            }
        }
    };

    let direction = *j.direction.get_ref();
    if direction != 1.0 && direction != -1.0 {
        c.push(
            &j.direction,
            who,
            "direction",
            format!("{direction} is neither 1 nor -1"),
        );
    }

    let finite = |c: &mut Collector<'_>, v: &Spanned<f32>, field: &str| -> bool {
        let ok = v.get_ref().is_finite();
        if !ok {
            let shown = c.shown(v);
            c.push(
                v,
                who,
                field,
                format!("{shown} is out of range (a finite f32 number)"),
            );
        }
        ok
    };
    let offset = *j.zero_offset_deg.get_ref();
    let (min, max) = (*j.min_deg.get_ref(), *j.max_deg.get_ref());
    let (rest, safe) = (*j.rest_deg.get_ref(), *j.safe_deg.get_ref());
    let all_finite = [
        (&j.zero_offset_deg, "zero_offset_deg"),
        (&j.min_deg, "min_deg"),
        (&j.max_deg, "max_deg"),
        (&j.rest_deg, "rest_deg"),
        (&j.safe_deg, "safe_deg"),
    ]
    .into_iter()
    .fold(true, |ok, (v, f)| finite(c, v, f) && ok);

    if all_finite {
        if min >= max {
            c.push(
                &j.min_deg,
                who,
                "min_deg",
                format!("{min} is not below max_deg {max}"),
            );
        } else {
            for (v, value, field) in [
                (&j.rest_deg, rest, "rest_deg"),
                (&j.safe_deg, safe, "safe_deg"),
            ] {
                if value < min || value > max {
                    c.push(
                        v,
                        who,
                        field,
                        format!("{value} is outside the joint limits [{min}, {max}]"),
                    );
                }
            }
        }
        if let Some(m) = model
            && direction.abs() == 1.0
        {
            let (lo, hi) = servo_range(m);
            for (v, value, field) in [(&j.min_deg, min, "min_deg"), (&j.max_deg, max, "max_deg")] {
                let servo = direction * value + offset;
                if servo < lo - 1e-3 || servo > hi + 1e-3 {
                    c.push(
                        v,
                        who,
                        field,
                        format!(
                            "{value}° puts the servo at {servo:.1}° (direction {direction}, zero_offset_deg {offset}), outside the {} range [{lo:.1}, {hi:.1}]°",
                            m.name
                        ),
                    );
                }
            }
        }
    }

    let velocity = *j.max_velocity_dps.get_ref();
    if !(velocity.is_finite() && velocity > 0.0) {
        let shown = c.shown(&j.max_velocity_dps);
        c.push(
            &j.max_velocity_dps,
            who,
            "max_velocity_dps",
            format!("{shown} is not a positive speed"),
        );
    } else if let Some(m) = model {
        let rated = DegreesPerSecond::from_rpm(m.max_speed_rpm).0;
        if velocity > rated {
            c.push(
                &j.max_velocity_dps,
                who,
                "max_velocity_dps",
                format!("{velocity} °/s is above the {}'s rated no-load speed of {rated:.0} °/s ({} rpm)", m.name, m.max_speed_rpm),
            );
        }
    }
    let accel = *j.max_accel_dps2.get_ref();
    if !(accel.is_finite() && accel > 0.0 && accel <= MAX_ACCEL_DPS2) {
        c.push(
            &j.max_accel_dps2,
            who,
            "max_accel_dps2",
            format!("{accel} is not a positive acceleration of at most {MAX_ACCEL_DPS2} °/s²"),
        );
    }

    if c.problems.len() != before {
        return None;
    }
    Some(Joint {
        name: label,
        id: id?,
        model: model?,
        function: function?,
        axis: axis?,
        direction,
        zero_offset: Degrees(offset),
        min: Degrees(min),
        max: Degrees(max),
        max_velocity: DegreesPerSecond(velocity),
        max_accel: DegreesPerSecond2(accel),
        rest: Degrees(rest),
        safe: Degrees(safe),
    })
}

/// Heaviest segment a servo humanoid plausibly has; heavier is a unit mistake (g for kg).
const MAX_SEGMENT_KG: f32 = 100.0;

fn check_masses(c: &mut Collector<'_>, m: &super::file::MassSection) -> Option<MassModel> {
    let before = c.problems.len();
    for (key, value) in m.masses() {
        let v = *value.get_ref();
        if !(v.is_finite() && (0.0..=MAX_SEGMENT_KG).contains(&v)) {
            let shown = c.shown(value);
            c.push(
                value,
                None,
                &format!("mass.{key}"),
                format!("{shown} is not a mass in kg in [0, {MAX_SEGMENT_KG}]"),
            );
        }
    }
    if *m.torso_kg.get_ref() <= 0.0 {
        c.push(&m.torso_kg, None, "mass.torso_kg", "must be above 0".into());
    }
    for (key, value) in m.fractions() {
        let v = *value.get_ref();
        if !(0.0..=1.0).contains(&v) {
            let shown = c.shown(value);
            c.push(
                value,
                None,
                &format!("mass.{key}"),
                format!("{shown} is not a fraction of the segment in [0, 1]"),
            );
        }
    }
    let com = m.torso_com_m.get_ref();
    if com.len() != 3
        || com
            .iter()
            .any(|v| !(v.is_finite() && v.abs() <= MAX_SEGMENT_M))
    {
        c.push(
            &m.torso_com_m,
            None,
            "mass.torso_com_m",
            format!(
                "{com:?} is not a point [x, y, z] in metres within {MAX_SEGMENT_M} of the pelvis"
            ),
        );
    }
    (c.problems.len() == before).then(|| MassModel {
        torso_kg: *m.torso_kg.get_ref(),
        torso_com: Vec3::new(com[0], com[1], com[2]),
        upper_arm_kg: *m.upper_arm_kg.get_ref(),
        upper_arm_com: *m.upper_arm_com.get_ref(),
        forearm_kg: *m.forearm_kg.get_ref(),
        forearm_com: *m.forearm_com.get_ref(),
        hip_kg: *m.hip_kg.get_ref(),
        thigh_kg: *m.thigh_kg.get_ref(),
        thigh_com: *m.thigh_com.get_ref(),
        shank_kg: *m.shank_kg.get_ref(),
        shank_com: *m.shank_com.get_ref(),
        foot_kg: *m.foot_kg.get_ref(),
    })
}

/// Highest supply voltage accepted; beyond it a value is surely not volts.
const MAX_SUPPLY_V: f32 = 60.0;

fn check_power(
    c: &mut Collector<'_>,
    p: &super::file::PowerSection,
    joints: &[Joint],
) -> Option<Power> {
    let before = c.problems.len();
    let v = *p.supply_v.get_ref();
    if !(v.is_finite() && v > 0.0 && v <= MAX_SUPPLY_V) {
        let shown = c.shown(&p.supply_v);
        c.push(
            &p.supply_v,
            None,
            "power.supply_v",
            format!("{shown} is not a voltage in (0, {MAX_SUPPLY_V}]"),
        );
    }
    let stall = p.stall_torque_nm.get_ref();
    for (model, &nm) in stall {
        if !(nm.is_finite() && nm > 0.0) {
            c.push(
                &p.stall_torque_nm,
                None,
                "power.stall_torque_nm",
                format!("{model}: {nm} is not a torque in N·m above 0"),
            );
        }
    }
    for joint in joints {
        if !stall.contains_key(joint.model.name) {
            c.push(
                &p.stall_torque_nm,
                Some(&joint.name),
                "power.stall_torque_nm",
                format!("gives no stall torque for servo model {}", joint.model.name),
            );
        }
    }
    (c.problems.len() == before).then(|| Power {
        supply_v: v,
        stall_torque_nm: stall.clone(),
        sources: p.sources.clone(),
    })
}
