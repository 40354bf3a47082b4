//! `--record`: what the servos were sent and where they were, tick by tick, as an `.npz`
//! that numpy and the physics check read directly.
//!
//! Arrays: `t` (ticks,) seconds since the loop started; `phase` (ticks,) 0 soft start,
//! 1 dance, 2 to rest; `goal_ticks` and `present_ticks` (ticks, joints) in servo ticks
//! (present is NaN where the read failed); `goal_rad` and `present_rad` (ticks, joints) in the
//! joint frame; `ids` (joints,); `meta` UTF-8 JSON bytes: robot, joints, rate, source.

use super::record_stream::RecordStream;
use crate::bus::{Goal, Reading, Ticks};
use crate::eval::tracking::RobotRecording;
use crate::motion::MotionError;
use crate::robot::Robot;
use std::path::Path;
use std::time::Duration;

/// Which phase a tick belongs to (recorded with it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Phase {
    /// Easing from where the servos were to the first frame.
    SoftStart = 0,
    /// Playing the trajectory.
    Dance = 1,
    /// Easing to the rest pose.
    ToRest = 2,
}

/// Rows gathered by the output loop; room is reserved up front so recording never
/// allocates inside a tick (rows beyond the reservation are counted and dropped). With
/// [`Recording::stream_to`] the rows also reach the disk while the loop runs.
#[derive(Debug)]
pub struct Recording {
    joints: usize,
    capacity: usize,
    t: Vec<f32>,
    phase: Vec<f32>,
    goal: Vec<f32>,
    present: Vec<f32>,
    dropped: u64,
    music_at_dance_start_s: f64,
    stream: Option<RecordStream>,
}

impl Recording {
    /// Room for `ticks` rows of `joints` servos, resident before the loop writes them.
    pub fn with_capacity(joints: usize, ticks: usize) -> Self {
        use super::resident::resident_vec;
        Recording {
            joints,
            capacity: ticks,
            t: resident_vec(ticks),
            phase: resident_vec(ticks),
            goal: resident_vec(ticks * joints),
            present: resident_vec(ticks * joints),
            dropped: 0,
            music_at_dance_start_s: 0.0,
            stream: None,
        }
    }

    /// Also write every row to `path` as the loop runs (see [`super::record_stream`]): the
    /// file is a valid `.npz` from now on, its rows at most a second behind. [`Recording::save`]
    /// later replaces it with the whole recording.
    pub fn stream_to(
        &mut self,
        path: &Path,
        robot: &Robot,
        rate_hz: f64,
        source: &str,
    ) -> Result<(), MotionError> {
        use crate::motion::io::npz::{Member, write};
        let ids: Vec<f32> = robot.joints.iter().map(|jt| f32::from(jt.id.0)).collect();
        let meta = self.meta(robot, rate_hz, source);
        write(
            path,
            &[
                ("ids", Member::F32(&[ids.len()], &ids)),
                ("meta", Member::U8(meta.as_bytes())),
            ],
        )?;
        self.stream = Some(RecordStream::start(path, robot.joints.clone())?);
        Ok(())
    }

    /// Stop streaming, once what is queued is on disk; rows the stream dropped (its ring
    /// full) are in the returned count's shortfall against [`Recording::len`].
    pub fn end_stream(&mut self) -> Result<u64, MotionError> {
        match self.stream.take() {
            Some(stream) => stream.finish(),
            None => Ok(0),
        }
    }

    /// Rows recorded.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Rows that did not fit the reservation.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Add one tick: the goals sent and what each servo read back (NaN where it gave no
    /// position, or the tick read nothing).
    pub fn push(&mut self, t: Duration, phase: Phase, goals: &[Goal], present: &[Reading]) {
        if goals.len() != self.joints || present.len() != self.joints {
            self.dropped += 1;
            return;
        }
        if let Some(stream) = self.stream.as_mut() {
            stream.push(t.as_secs_f32(), phase as u8, goals, present);
        }
        if self.t.len() >= self.capacity {
            self.dropped += 1;
            return;
        }
        self.t.push(t.as_secs_f32());
        self.phase.push(f32::from(phase as u8));
        self.goal.extend(goals.iter().map(|g| g.position.0 as f32));
        self.present.extend(
            present
                .iter()
                .map(|r| r.ticks().map_or(f32::NAN, |p| p.0 as f32)),
        );
    }

    /// Goal ticks of row `i`.
    pub fn goal_row(&self, i: usize) -> &[f32] {
        &self.goal[i * self.joints..(i + 1) * self.joints]
    }

    /// Say which song time the dance's first tick played, seconds (0 for `pamd play`, where
    /// the dance starts the song; live mode's music has played through the soft start; in
    /// delay mode the song time of the frames played, so less the delay). Saved as
    /// `meta.music_at_dance_start_s`, which `pamd eval --record` puts the beats on.
    pub fn set_music_at_dance_start(&mut self, seconds: f64) {
        self.music_at_dance_start_s = seconds;
    }

    /// Time of row `i`, seconds.
    pub fn time(&self, i: usize) -> f32 {
        self.t[i]
    }

    /// The `meta` member: robot, joints, rate, source, dropped rows, music time at the start.
    fn meta(&self, robot: &Robot, rate_hz: f64, source: &str) -> String {
        format!(
            "{{\"robot\":{:?},\"joints\":[{}],\"rate_hz\":{rate_hz},\"source\":{:?},\"dropped_rows\":{},\"music_at_dance_start_s\":{}}}",
            robot.name,
            robot
                .joints
                .iter()
                .map(|jt| format!("{:?}", jt.name))
                .collect::<Vec<_>>()
                .join(","),
            source,
            self.dropped,
            self.music_at_dance_start_s
        )
    }

    /// Write the recording for `robot` to `path` (.npz).
    pub fn save(
        &self,
        path: &Path,
        robot: &Robot,
        rate_hz: f64,
        source: &str,
    ) -> Result<(), MotionError> {
        let n = self.len();
        let j = self.joints;
        let ids: Vec<f32> = robot.joints.iter().map(|jt| f32::from(jt.id.0)).collect();
        let meta = self.meta(robot, rate_hz, source);
        let (goal_rad, present_rad) = (
            self.radians(robot, &self.goal),
            self.radians(robot, &self.present),
        );
        use crate::motion::io::npz::{Member, write};
        write(
            path,
            &[
                ("t", Member::F32(&[n], &self.t)),
                ("phase", Member::F32(&[n], &self.phase)),
                ("goal_ticks", Member::F32(&[n, j], &self.goal)),
                ("present_ticks", Member::F32(&[n, j], &self.present)),
                ("goal_rad", Member::F32(&[n, j], &goal_rad)),
                ("present_rad", Member::F32(&[n, j], &present_rad)),
                ("ids", Member::F32(&[j], &ids)),
                ("meta", Member::U8(meta.as_bytes())),
            ],
        )
    }

    /// The recording as `pamd eval` reads it back from [`Self::save`]'s file, without the
    /// file: for scoring a run made in the same process.
    pub fn read_back(&self, robot: &Robot, rate_hz: f64, source: &str) -> RobotRecording {
        RobotRecording {
            path: source.into(),
            t_s: self.t.clone(),
            phase: self.phase.iter().map(|&p| p as u8).collect(),
            joints: self.joints,
            goal_ticks: self.goal.clone(),
            goal_rad: self.radians(robot, &self.goal),
            present_rad: self.radians(robot, &self.present),
            robot: Some(robot.name.clone()),
            joint_names: robot.joints.iter().map(|j| j.name.clone()).collect(),
            rate_hz: Some(rate_hz),
            music_at_dance_start_s: self.music_at_dance_start_s,
        }
    }

    /// Rows of `ticks` in the joint frame, radians (NaN stays NaN).
    fn radians(&self, robot: &Robot, ticks: &[f32]) -> Vec<f32> {
        ticks
            .chunks(self.joints.max(1))
            .flat_map(|row| {
                row.iter().zip(&robot.joints).map(|(&t, joint)| {
                    if t.is_nan() {
                        f32::NAN
                    } else {
                        joint.from_ticks(Ticks(t as i32)).0
                    }
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn read_back_is_what_eval_reads_from_the_saved_file() {
        let robot = crate::robot::load("op3").expect("op3");
        let mut rec = Recording::with_capacity(robot.joints.len(), 4);
        let goals = |offset: i32| -> Vec<Goal> {
            robot
                .joints
                .iter()
                .map(|j| Goal {
                    id: j.id,
                    position: Ticks(2048 + offset),
                })
                .collect()
        };
        let present: Vec<Reading> = (0..robot.joints.len())
            .map(|i| Reading::Position {
                ticks: Ticks(2000 + i as i32),
                error: None,
            })
            .collect();
        let nothing = vec![Reading::Missing; robot.joints.len()];
        rec.push(
            Duration::from_millis(10),
            Phase::SoftStart,
            &goals(0),
            &nothing,
        );
        rec.push(
            Duration::from_millis(20),
            Phase::Dance,
            &goals(40),
            &present,
        );
        rec.set_music_at_dance_start(1.25);
        let path = std::env::temp_dir().join(format!("pamd-read-back-{}.npz", std::process::id()));
        rec.save(&path, &robot, 100.0, "test").expect("save");
        let saved = crate::eval::tracking::read_recording(&path);
        let _ = std::fs::remove_file(&path);
        let saved = saved.expect("read");
        let back = rec.read_back(&robot, 100.0, "test");
        assert_eq!(back.t_s, saved.t_s);
        assert_eq!(back.phase, saved.phase);
        assert_eq!(back.goal_ticks, saved.goal_ticks);
        assert_eq!(back.goal_rad, saved.goal_rad);
        // NaN where the first row read nothing back, the same radians after.
        let n = robot.joints.len();
        assert!(back.present_rad[..n].iter().all(|r| r.is_nan()));
        assert_eq!(back.present_rad[n..], saved.present_rad[n..]);
        assert_eq!(back.robot, saved.robot);
        assert_eq!(back.joint_names, saved.joint_names);
        assert_eq!(back.rate_hz, saved.rate_hz);
        assert_eq!(back.music_at_dance_start_s, saved.music_at_dance_start_s);
    }
}
