//! Beat alignment of what a robot did: BAS (and its chance level) of a recording's dance
//! phase, from the robot's own forward kinematics of the read-back angles, against a song.
//!
//! Dance tick k played song time s0 + k / rate, where s0 is the recording's
//! `music_at_dance_start_s` (0 for `pamd play`; live mode's music played through the soft
//! start); the motion is sampled at 30 fps from those ticks and the song's beats are moved
//! onto them. Where a read-back failed (NaN) the goal stands in.

use super::bas::{BeatAlignment, beat_alignment};
use super::error::EvalError;
use super::tracking::RobotRecording;
use crate::retarget::robot_fk::{MOVING_POINTS, moving_points};
use crate::robot::Robot;
use glam::Vec3;

/// The recorded phase value of the dance (see [`crate::playback::player::Phase`]).
const DANCE: u8 = 1;

/// Robot body points (pelvis frame, metres) of the recording's dance phase at 30 fps.
pub fn dance_points(
    rec: &RobotRecording,
    robot: &Robot,
) -> Result<Vec<[Vec3; MOVING_POINTS]>, EvalError> {
    let rate = rec.rate_hz.ok_or_else(|| EvalError::Field {
        path: rec.path.clone(),
        field: "meta.rate_hz".into(),
        expected: "the output loop's rate, to put the dance on the song's clock".into(),
        got: "nothing".into(),
    })?;
    let n = rec.joints;
    let rows: Vec<usize> = (0..rec.phase.len())
        .filter(|&i| rec.phase[i] == DANCE)
        .collect();
    let frames = (rows.len() as f64 * 30.0 / rate).floor() as usize;
    let mut angles = vec![0.0f32; n];
    Ok((0..frames)
        .filter_map(|f| rows.get((f as f64 * rate / 30.0).round() as usize))
        .map(|&row| {
            for (j, a) in angles.iter_mut().enumerate() {
                let present = rec.present_rad[row * n + j];
                *a = if present.is_finite() {
                    present
                } else {
                    rec.goal_rad[row * n + j]
                };
            }
            moving_points(robot, &angles)
        })
        .collect())
}

/// BAS of the robot's dance against `music_beats` (frames at 30 fps), beside its chance.
pub fn robot_alignment(
    rec: &RobotRecording,
    robot: &Robot,
    music_beats: &[usize],
    seed: u64,
) -> Result<BeatAlignment, EvalError> {
    let pts = dance_points(rec, robot)?;
    let shift = (rec.music_at_dance_start_s * crate::features::FRAME_RATE).round() as i64;
    let beats: Vec<usize> = music_beats
        .iter()
        .filter_map(|&b| usize::try_from(b as i64 - shift).ok())
        .filter(|&b| b < pts.len())
        .collect();
    Ok(beat_alignment(&pts, &beats, seed))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::JointFunction;

    #[test]
    fn an_arm_swinging_on_the_beat_aligns_and_off_it_does_not() {
        let robot = crate::robot::load("op3").expect("op3");
        let n = robot.joints.len();
        let arm = robot
            .joints
            .iter()
            .position(|j| j.function == JointFunction::LShoulderPitch)
            .expect("a left shoulder");
        // 100 Hz for 10 s, the shoulder swinging at 1 Hz: it stops at t = 0.25 + 0.5 k s.
        let rows = 1000;
        let mut goal = vec![0.0f32; rows * n];
        for i in 0..rows {
            let t = i as f32 / 100.0;
            goal[i * n + arm] = 0.6 * (std::f32::consts::TAU * t).sin();
        }
        let rec = RobotRecording {
            path: "synthetic.npz".into(),
            t_s: (0..rows).map(|i| i as f32 / 100.0).collect(),
            phase: vec![DANCE; rows],
            joints: n,
            goal_ticks: vec![0.0; rows * n],
            goal_rad: goal,
            present_rad: vec![f32::NAN; rows * n],
            robot: None,
            joint_names: Vec::new(),
            rate_hz: Some(100.0),
            music_at_dance_start_s: 0.0,
        };
        let on: Vec<usize> = (0..19).map(|k| 7 + 15 * k).collect();
        let a = robot_alignment(&rec, &robot, &on, 0).expect("aligned");
        assert!(a.score > 0.9 && a.chance < 0.7, "{a:?}");
        let off: Vec<usize> = on.iter().map(|b| b + 7).collect();
        let b = robot_alignment(&rec, &robot, &off, 0).expect("aligned");
        assert!(b.score < 0.3, "{b:?}");
        // Danced from song time 7 frames on (live mode after its soft start): the beats 7
        // frames later are the ones the swing meets.
        let mut late_start = rec.clone();
        late_start.music_at_dance_start_s = 7.0 / 30.0;
        let c = robot_alignment(&late_start, &robot, &off, 0).expect("aligned");
        assert!(c.score > 0.9, "{c:?}");
        let mut no_rate = rec.clone();
        no_rate.rate_hz = None;
        assert!(matches!(
            robot_alignment(&no_rate, &robot, &on, 0),
            Err(EvalError::Field { field, .. }) if field == "meta.rate_hz"
        ));
    }
}
