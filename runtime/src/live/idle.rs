//! What the robot does while there is no music: a slow breathing sway, and the blend that
//! carries it into the dance and back without a jump.
//!
//! The sway is made once per robot from a human pose (arms down, a breath every 4 s in the
//! chest, collars and head, a small bob of the pelvis, a weight shift every 8 s) retargeted
//! like a dance, so every robot idles within its own limits and leg mode. The output side
//! blends servo angles: `idle + w (dance - idle)`, with `w` eased between 0 and 1 over
//! [`BLEND_S`] as the music comes and goes.

use super::presence::Transition;
use crate::features::FRAME_RATE;
use crate::motion::{Fps, Metadata, Motion, Pose};
use crate::retarget::{LegMode, Options, Retargeter};
use crate::robot::Robot;
use glam::{Quat, Vec3};

/// Seconds the blend takes from idle to dance or back: 0.8, slow enough that the blend's
/// own speed stays a fraction of a joint's limit, quick enough to idle within 2 s of the
/// music's end.
pub const BLEND_S: f64 = 0.8;

/// Frames of one idle cycle: 8 s, two breaths and one weight shift.
pub const CYCLE_FRAMES: usize = 8 * FRAME_RATE as usize;

/// The idle sway for one robot: servo angles over one cycle, looped.
#[derive(Debug, Clone, PartialEq)]
pub struct IdleCycle {
    joints: usize,
    /// `CYCLE_FRAMES` × joints, radians.
    angles: Vec<f32>,
}

/// The human idle pose `t` seconds into its cycle.
pub fn idle_pose(t: f64) -> Pose {
    let breath = (std::f64::consts::TAU * t / 4.0).sin() as f32;
    let shift = (std::f64::consts::TAU * t / 8.0).sin() as f32;
    let deg = f32::to_radians;
    let mut pose = Pose::standing();
    // SMPL's joints are y-up in their own frames: x pitches, z rolls.
    let r = &mut pose.rotations;
    r[9] = Quat::from_rotation_x(deg(-1.5 * breath));
    r[13] = Quat::from_rotation_z(deg(3.0 + 2.0 * breath));
    r[14] = Quat::from_rotation_z(deg(-3.0 - 2.0 * breath));
    r[15] = Quat::from_rotation_x(deg(2.0 * breath));
    r[16] = Quat::from_rotation_z(deg(-72.0)) * Quat::from_rotation_x(deg(4.0 * shift));
    r[17] = Quat::from_rotation_z(deg(72.0)) * Quat::from_rotation_x(deg(-4.0 * shift));
    r[18] = Quat::from_rotation_y(deg(-12.0));
    r[19] = Quat::from_rotation_y(deg(12.0));
    pose.root = Vec3::new(0.012 * shift, 0.0, 0.006 * (breath - 1.0));
    pose
}

impl IdleCycle {
    /// The cycle for `robot`, its legs in `legs` mode: [`idle_pose`] retargeted and fitted
    /// to the joints' speed and acceleration limits as a dance is.
    pub fn new(robot: &Robot, legs: LegMode) -> Self {
        // Three cycles retargeted as a dance is, the middle one kept: the rate fit has no
        // edge inside it.
        let motion = Motion {
            fps: Fps::CONTRACT,
            poses: (0..3 * CYCLE_FRAMES)
                .map(|i| idle_pose(i as f64 / FRAME_RATE))
                .collect(),
            contacts: None,
            meta: Metadata::default(),
        };
        let trajectory = Retargeter::new(
            robot,
            Options {
                leg_mode: legs,
                ..Options::default()
            },
        )
        .motion(&motion);
        let angles = (CYCLE_FRAMES..2 * CYCLE_FRAMES)
            .flat_map(|i| trajectory.frame(i).iter().copied())
            .collect();
        IdleCycle {
            joints: robot.joints.len(),
            angles,
        }
    }

    /// The idle angles at frame time `frame` (30 fps, fractional), looped.
    pub fn at(&self, frame: f64, out: &mut [f32]) {
        let x = frame.rem_euclid(CYCLE_FRAMES as f64);
        let i = (x.floor() as usize).min(CYCLE_FRAMES - 1);
        let w = (x - i as f64) as f32;
        let n = self.joints;
        let a = &self.angles[i * n..(i + 1) * n];
        let j = (i + 1) % CYCLE_FRAMES;
        let b = &self.angles[j * n..(j + 1) * n];
        for ((o, a), b) in out.iter_mut().zip(a).zip(b) {
            *o = a + w * (b - a);
        }
    }
}

/// How much of the dance shows over the idle sway, eased between 0 (idle) and 1 (dance).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Blend {
    /// Progress from idle to dance, 0 to 1, moved at 1 / [`BLEND_S`] a second.
    progress: f64,
}

impl Blend {
    /// All idle.
    pub fn idle() -> Self {
        Blend { progress: 0.0 }
    }

    /// Move `dt_s` seconds toward the dance (`dancing`) or toward idle.
    pub fn advance(&mut self, dt_s: f64, dancing: bool) {
        let step = dt_s.max(0.0) / BLEND_S;
        self.progress = if dancing {
            (self.progress + step).min(1.0)
        } else {
            (self.progress - step).max(0.0)
        };
    }

    /// The dance's weight: the progress through a smoothstep, so the blend starts and ends
    /// at rest.
    pub fn weight(&self) -> f32 {
        let p = self.progress as f32;
        p * p * (3.0 - 2.0 * p)
    }

    /// Whether only the idle sway shows.
    pub fn is_idle(&self) -> bool {
        self.progress <= 0.0
    }

    /// `out = idle + w (dance - idle)`, in place over `dance`.
    pub fn mix(&self, idle: &[f32], dance: &mut [f32]) {
        let w = self.weight();
        for (d, i) in dance.iter_mut().zip(idle) {
            *d = i + w * (*d - i);
        }
    }
}

/// What the output side plays of `angles` (frames × `joints` at 30 fps from the music's
/// start): each frame blended with `idle` as `changes` say, a frame at a time as the
/// output loop's ticks do. The played angles, and the dance's weight at each frame.
pub fn blend_frames(
    angles: &[f32],
    joints: usize,
    changes: &[Transition],
    idle: &IdleCycle,
) -> (Vec<f32>, Vec<f32>) {
    let mut blend = Blend::idle();
    let (mut dancing, mut next) = (false, changes.iter().peekable());
    let mut played = angles.to_vec();
    let mut weights = Vec::with_capacity(angles.len() / joints.max(1));
    let mut still = vec![0.0; joints];
    for (f, frame) in played.chunks_mut(joints.max(1)).enumerate() {
        while let Some(change) = next.next_if(|c| c.frame <= f) {
            dancing = change.to.is_music();
        }
        blend.advance(1.0 / FRAME_RATE, dancing);
        idle.at(f as f64, &mut still);
        blend.mix(&still, frame);
        weights.push(blend.weight());
    }
    (played, weights)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::fk;

    #[test]
    fn the_idle_pose_stands_with_its_hands_down() {
        for t in [0.0, 1.0, 3.0, 6.5] {
            let g = fk::forward(&idle_pose(t));
            for (shoulder, wrist) in [(16, 20), (17, 21)] {
                let drop = g.positions[shoulder].z - g.positions[wrist].z;
                assert!(drop > 0.3, "t {t}: wrist {drop} m under the shoulder");
            }
        }
    }

    #[test]
    fn every_robot_idles_inside_its_limits_and_moves_a_little() {
        for name in ["op3", "sts3215_humanoid", "poppy_humanoid"] {
            let robot = crate::robot::load(name).expect(name);
            let idle = IdleCycle::new(&robot, LegMode::Stance);
            let n = robot.joints.len();
            let mut frame = vec![0.0; n];
            let (mut lo, mut hi) = (vec![f32::MAX; n], vec![f32::MIN; n]);
            for i in 0..CYCLE_FRAMES * 2 {
                idle.at(i as f64 * 0.5, &mut frame);
                for (j, (&a, joint)) in frame.iter().zip(&robot.joints).enumerate() {
                    let (min, max) = joint.limits_radians();
                    assert!((min..=max).contains(&a), "{name} {}: {a}", joint.name);
                    lo[j] = lo[j].min(a);
                    hi[j] = hi[j].max(a);
                }
            }
            let swing = (0..n).map(|j| hi[j] - lo[j]).fold(0.0, f32::max);
            assert!(
                (1f32.to_radians()..15f32.to_radians()).contains(&swing),
                "{name}: largest swing {} deg",
                swing.to_degrees()
            );
            // Looped without a step: the wrap is as smooth as any other frame.
            let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
            idle.at(CYCLE_FRAMES as f64 - 1.0, &mut a);
            idle.at(CYCLE_FRAMES as f64, &mut b);
            let step = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f32::max);
            assert!(step < 0.5f32.to_radians(), "{name}: wrap step {step}");
        }
    }

    #[test]
    fn the_blend_eases_both_ways_over_its_time() {
        let mut blend = Blend::idle();
        assert_eq!(blend.weight(), 0.0);
        blend.advance(BLEND_S / 2.0, true);
        assert!((blend.weight() - 0.5).abs() < 1e-6);
        blend.advance(BLEND_S, true);
        assert_eq!(blend.weight(), 1.0);
        let mut dance = [1.0, -1.0];
        blend.mix(&[0.0, 0.0], &mut dance);
        assert_eq!(dance, [1.0, -1.0]);
        blend.advance(BLEND_S * 0.25, false);
        let w = blend.weight();
        assert!(w < 1.0 && w > 0.8, "{w}");
        blend.advance(10.0, false);
        assert!(blend.is_idle());
    }
}
