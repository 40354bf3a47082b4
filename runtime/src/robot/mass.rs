//! The robot's link masses, placed on the simple chain of [`super::Kinematics`]: what its
//! centre of mass is in any pose, for balancing the legs under it.

use glam::Vec3;

/// Kilograms per segment and where along the segment each mass sits; both sides alike.
///
/// The torso takes everything fixed to the pelvis frame (body, head, battery); a hip mass
/// sits at the hip joint, a foot mass at the ankle. Fractions run from the segment's
/// proximal joint (0) to its distal one (1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassModel {
    /// Torso, head and pelvis, kg.
    pub torso_kg: f32,
    /// Their centre of mass in the pelvis frame at the zero pose (x forward, y left, z up), m.
    pub torso_com: Vec3,
    /// One upper arm, kg.
    pub upper_arm_kg: f32,
    /// Its centre along shoulder → elbow.
    pub upper_arm_com: f32,
    /// One forearm and hand, kg.
    pub forearm_kg: f32,
    /// Its centre along elbow → wrist.
    pub forearm_com: f32,
    /// The links at one hip joint, kg.
    pub hip_kg: f32,
    /// One thigh, kg.
    pub thigh_kg: f32,
    /// Its centre along hip → knee.
    pub thigh_com: f32,
    /// One shank, kg.
    pub shank_kg: f32,
    /// Its centre along knee → ankle.
    pub shank_com: f32,
    /// One foot and the links at its ankle, kg.
    pub foot_kg: f32,
}

impl MassModel {
    /// The whole robot's mass, kg.
    pub fn total_kg(&self) -> f32 {
        self.torso_kg
            + 2.0
                * (self.upper_arm_kg
                    + self.forearm_kg
                    + self.hip_kg
                    + self.thigh_kg
                    + self.shank_kg
                    + self.foot_kg)
    }

    /// The centre of mass of a body posed with the torso turned by `trunk` (pelvis frame),
    /// arms at shoulder, elbow, wrist and legs at hip, knee, ankle (pelvis frame, metres),
    /// left then right.
    pub fn centre(&self, trunk: glam::Mat3, arms: &[[Vec3; 3]; 2], legs: &[[Vec3; 3]; 2]) -> Vec3 {
        let mut sum = self.torso_kg * (trunk * self.torso_com);
        for [shoulder, elbow, wrist] in arms {
            sum += self.upper_arm_kg * shoulder.lerp(*elbow, self.upper_arm_com);
            sum += self.forearm_kg * elbow.lerp(*wrist, self.forearm_com);
        }
        for [hip, knee, ankle] in legs {
            sum += self.hip_kg * *hip;
            sum += self.thigh_kg * hip.lerp(*knee, self.thigh_com);
            sum += self.shank_kg * knee.lerp(*ankle, self.shank_com);
            sum += self.foot_kg * *ankle;
        }
        sum / self.total_kg()
    }
}
