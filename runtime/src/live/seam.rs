//! The seam between the frames a live dance has played and a new window's first new frame.
//!
//! A window inpainted from the frames played does not continue them exactly: its own
//! version of the last frame played (the model's clean sample there, which its new frames
//! do continue) is off by centimetres to decimetres of root and up to a radian of joint
//! rotation. Played as it comes, the dance jumps at every hop. So the gap between the frame
//! played and the window's own version of it is carried into the new frames: the pelvis's
//! ground position for good (a dance means the same wherever it stands), its height and
//! every joint rotation eased out over [`SEAM_FRAMES`] with zero slope at both ends.

use crate::motion::Pose;
use crate::motion::skeleton::JOINTS;
use glam::{Quat, Vec3};

/// Frames over which the gap in pelvis height and joint rotations is eased out.
pub const SEAM_FRAMES: usize = 30;

/// How far a window's own version of the last frame played is from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeamGap {
    /// The pelvis's ground (x, y) distance, metres.
    pub ground_m: f32,
    /// The joints' rotation angle, mean over the joints, radians.
    pub joints_rad: f32,
}

impl SeamGap {
    /// The gap between `played` and `own`.
    pub fn between(played: &Pose, own: &Pose) -> Self {
        let d = played.root - own.root;
        let joints_rad = played
            .rotations
            .iter()
            .zip(&own.rotations)
            .map(|(p, o)| p.angle_between(*o))
            .sum::<f32>()
            / JOINTS as f32;
        SeamGap {
            ground_m: d.x.hypot(d.y),
            joints_rad,
        }
    }
}

/// Carry the gap between `played` (the last frame played) and `own` (the window's version
/// of it) into `fresh`, the window's frames after it.
pub fn ease_seam(played: &Pose, own: &Pose, fresh: &mut [Pose]) {
    if played == own {
        return;
    }
    let ground = Vec3::new(played.root.x - own.root.x, played.root.y - own.root.y, 0.0);
    let height = played.root.z - own.root.z;
    let turns: [Quat; JOINTS] =
        std::array::from_fn(|j| (played.rotations[j] * own.rotations[j].inverse()).normalize());
    for (i, pose) in fresh.iter_mut().enumerate() {
        pose.root += ground;
        let w = remaining(i);
        if w == 0.0 {
            continue;
        }
        pose.root.z += w * height;
        for (r, turn) in pose.rotations.iter_mut().zip(&turns) {
            *r = (Quat::IDENTITY.slerp(*turn, w) * *r).normalize();
        }
    }
}

/// The share of the gap left at the `i`-th frame after the seam: 1 at the frame played,
/// falling by a smoothstep to 0 at [`SEAM_FRAMES`].
fn remaining(i: usize) -> f32 {
    let s = ((i + 1) as f32 / SEAM_FRAMES as f32).min(1.0);
    1.0 - s * s * (3.0 - 2.0 * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pose standing at `x` with every joint but the root turned by `angle` about z.
    fn pose(x: f32, z: f32, angle: f32) -> Pose {
        let mut p = Pose::standing();
        p.root = Vec3::new(x, 0.5, z);
        for r in &mut p.rotations[1..] {
            *r = Quat::from_rotation_z(angle);
        }
        p
    }

    #[test]
    fn the_new_frames_start_where_the_played_one_left_and_end_as_generated() {
        // The window walks along x at 1 cm a frame, turning 0.01 rad a frame, from its own
        // version of the frame played; the frame played stood 40 cm back, 5 cm lower and
        // turned 0.6 rad the other way.
        let own = pose(1.0, 0.9, 0.2);
        let played = pose(0.6, 0.85, -0.4);
        let generated: Vec<Pose> = (1..=60)
            .map(|i| pose(1.0 + 0.01 * i as f32, 0.9, 0.2 + 0.01 * i as f32))
            .collect();
        let mut fresh = generated.clone();
        ease_seam(&played, &own, &mut fresh);

        // Its first frame steps from the frame played as the window stepped from its own.
        let step = fresh[0].root - played.root;
        assert!((step - Vec3::new(0.01, 0.0, 0.0)).length() < 1e-3, "{step}");
        for j in 1..JOINTS {
            let turn = fresh[0].rotations[j].angle_between(played.rotations[j]);
            assert!((turn - 0.01).abs() < 2e-3, "joint {j}: {turn}");
        }
        // No frame moves further than the window's own step and the gap's share of it.
        let gap_turn = 0.6f32;
        let mut before = played;
        for p in &fresh {
            let turn = p.rotations[1].angle_between(before.rotations[1]);
            assert!(turn < 0.01 + 1.6 * gap_turn / SEAM_FRAMES as f32, "{turn}");
            before = *p;
        }
        // Past the seam, only the ground shift stays.
        for (p, g) in fresh.iter().zip(&generated).skip(SEAM_FRAMES) {
            assert!((p.root - g.root - Vec3::new(-0.4, 0.0, 0.0)).length() < 1e-5);
            for (a, b) in p.rotations.iter().zip(&g.rotations) {
                assert!(a.angle_between(*b) < 1e-3);
            }
        }
    }

    #[test]
    fn the_gap_is_the_ground_distance_and_the_mean_joint_angle() {
        let gap = SeamGap::between(&pose(0.3, 0.8, 0.2), &pose(0.0, 0.5, 0.0));
        assert!((gap.ground_m - 0.3).abs() < 1e-6, "{gap:?}");
        let moved = (JOINTS - 1) as f32 / JOINTS as f32;
        assert!((gap.joints_rad - 0.2 * moved).abs() < 1e-4, "{gap:?}");
        let same = SeamGap::between(&pose(0.1, 0.5, 0.1), &pose(0.1, 0.5, 0.1));
        assert!(same.ground_m == 0.0 && same.joints_rad < 1e-3, "{same:?}");
    }

    #[test]
    fn a_window_that_continues_the_frame_played_is_left_alone() {
        let own = pose(1.0, 0.9, 0.2);
        let generated: Vec<Pose> = (1..=40)
            .map(|i| pose(1.0, 0.9, 0.2 + 0.01 * i as f32))
            .collect();
        let mut fresh = generated.clone();
        ease_seam(&own, &own, &mut fresh);
        for (p, g) in fresh.iter().zip(&generated) {
            assert!((p.root - g.root).length() < 1e-6);
            for (a, b) in p.rotations.iter().zip(&g.rotations) {
                assert!(a.angle_between(*b) < 1e-3);
            }
        }
    }
}
