//! The robot file as written: TOML tables deserialised with their byte spans, before any
//! check. [`super::validate`] turns a [`RobotFile`] into a [`super::Robot`].

use serde::Deserialize;
use toml::Spanned;

/// A whole robot file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RobotFile {
    pub robot: RobotSection,
    pub bus: BusSection,
    pub kinematics: KinematicsSection,
    pub envelope: Option<EnvelopeSection>,
    pub mass: Option<MassSection>,
    pub power: Option<PowerSection>,
    #[serde(rename = "joint", default)]
    pub joints: Vec<Spanned<JointEntry>>,
}

/// `[robot]`: who it is and where its facts come from.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RobotSection {
    pub name: Spanned<String>,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub sources: Vec<String>,
}

/// `[bus]`: protocol and baud rate of the servo bus.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BusSection {
    pub protocol: Spanned<String>,
    pub baud: Spanned<i64>,
}

/// `[kinematics]`: segment lengths in metres.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct KinematicsSection {
    pub shoulder_width_m: Spanned<f32>,
    pub hip_width_m: Spanned<f32>,
    pub upper_arm_m: Spanned<f32>,
    pub forearm_m: Spanned<f32>,
    pub thigh_m: Spanned<f32>,
    pub shank_m: Spanned<f32>,
    pub ankle_height_m: Spanned<f32>,
    pub torso_m: Spanned<f32>,
    pub neck_m: Spanned<f32>,
}

impl KinematicsSection {
    /// Every length with its key, in file order.
    pub fn fields(&self) -> [(&'static str, &Spanned<f32>); 9] {
        [
            ("shoulder_width_m", &self.shoulder_width_m),
            ("hip_width_m", &self.hip_width_m),
            ("upper_arm_m", &self.upper_arm_m),
            ("forearm_m", &self.forearm_m),
            ("thigh_m", &self.thigh_m),
            ("shank_m", &self.shank_m),
            ("ankle_height_m", &self.ankle_height_m),
            ("torso_m", &self.torso_m),
            ("neck_m", &self.neck_m),
        ]
    }
}

/// `[envelope]`: the volume of the torso and the thickness of the limbs, metres (optional).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct EnvelopeSection {
    pub torso_half_width_m: Spanned<f32>,
    pub torso_front_m: Spanned<f32>,
    pub torso_back_m: Spanned<f32>,
    pub limb_radius_m: Spanned<f32>,
}

impl EnvelopeSection {
    /// Every length with its key, in file order.
    pub fn fields(&self) -> [(&'static str, &Spanned<f32>); 4] {
        [
            ("torso_half_width_m", &self.torso_half_width_m),
            ("torso_front_m", &self.torso_front_m),
            ("torso_back_m", &self.torso_back_m),
            ("limb_radius_m", &self.limb_radius_m),
        ]
    }
}

/// `[mass]`: link masses in kilograms and where along each segment they sit (optional).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MassSection {
    pub torso_kg: Spanned<f32>,
    pub torso_com_m: Spanned<Vec<f32>>,
    pub upper_arm_kg: Spanned<f32>,
    pub upper_arm_com: Spanned<f32>,
    pub forearm_kg: Spanned<f32>,
    pub forearm_com: Spanned<f32>,
    pub hip_kg: Spanned<f32>,
    pub thigh_kg: Spanned<f32>,
    pub thigh_com: Spanned<f32>,
    pub shank_kg: Spanned<f32>,
    pub shank_com: Spanned<f32>,
    pub foot_kg: Spanned<f32>,
    #[serde(default)]
    pub sources: Vec<String>,
}

impl MassSection {
    /// Every mass with its key, in file order.
    pub fn masses(&self) -> [(&'static str, &Spanned<f32>); 7] {
        [
            ("torso_kg", &self.torso_kg),
            ("upper_arm_kg", &self.upper_arm_kg),
            ("forearm_kg", &self.forearm_kg),
            ("hip_kg", &self.hip_kg),
            ("thigh_kg", &self.thigh_kg),
            ("shank_kg", &self.shank_kg),
            ("foot_kg", &self.foot_kg),
        ]
    }

    /// Every fraction along a segment with its key, in file order.
    pub fn fractions(&self) -> [(&'static str, &Spanned<f32>); 4] {
        [
            ("upper_arm_com", &self.upper_arm_com),
            ("forearm_com", &self.forearm_com),
            ("thigh_com", &self.thigh_com),
            ("shank_com", &self.shank_com),
        ]
    }
}

/// `[power]`: the supply voltage and each servo model's stall torque there (optional).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PowerSection {
    pub supply_v: Spanned<f32>,
    /// Servo model name to its stall torque at `supply_v`, N·m (datasheet).
    pub stall_torque_nm: Spanned<std::collections::BTreeMap<String, f32>>,
    #[serde(default)]
    pub sources: Vec<String>,
}

/// One `[[joint]]`: a servo and the joint it drives.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct JointEntry {
    pub name: Spanned<String>,
    pub id: Spanned<i64>,
    pub model: Spanned<String>,
    pub function: Spanned<String>,
    pub axis: Option<Spanned<Vec<f32>>>,
    pub direction: Spanned<f32>,
    #[serde(default = "zero")]
    pub zero_offset_deg: Spanned<f32>,
    pub min_deg: Spanned<f32>,
    pub max_deg: Spanned<f32>,
    pub max_velocity_dps: Spanned<f32>,
    pub max_accel_dps2: Spanned<f32>,
    pub rest_deg: Spanned<f32>,
    pub safe_deg: Spanned<f32>,
}

fn zero() -> Spanned<f32> {
    Spanned::new(0..0, 0.0)
}
