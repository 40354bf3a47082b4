//! A robot recording (`pamd play/live --record`) checked against its robot: goals outside
//! the joint limits, goal steps faster than the velocity limit, and how far the servos were
//! from their goals (present vs goal, degrees) per joint group.

use super::error::EvalError;
use super::plausibility::quantile;
use crate::motion::io::npz::{self, Npz};
use crate::robot::Robot;
use crate::robot::function::JointFunction;
use crate::units::{Degrees, Radians};
use std::cmp::Ordering;
use std::path::{Path, PathBuf};

/// A recording's arrays, checked for shape.
#[derive(Debug, Clone)]
pub struct RobotRecording {
    /// The file.
    pub path: PathBuf,
    /// Seconds since the output loop started, a row a tick.
    pub t_s: Vec<f32>,
    /// Loop phase of each row (0 soft start, 1 dance, 2 to rest); all 1 where not recorded.
    pub phase: Vec<u8>,
    /// Servos a row.
    pub joints: usize,
    /// Goal ticks, rows × joints.
    pub goal_ticks: Vec<f32>,
    /// Goals in the joint frame, radians, rows × joints.
    pub goal_rad: Vec<f32>,
    /// Read-back positions in the joint frame, radians (NaN where a read failed).
    pub present_rad: Vec<f32>,
    /// The robot named in `meta`, if any.
    pub robot: Option<String>,
    /// The joint names in `meta`, if any.
    pub joint_names: Vec<String>,
    /// The output loop's rate in `meta`, Hz, if any.
    pub rate_hz: Option<f64>,
    /// Song time of the dance's first tick, seconds (`meta.music_at_dance_start_s`; 0 where
    /// absent, as in `pamd play`, whose dance starts the song).
    pub music_at_dance_start_s: f64,
}

/// Prefix of the row members a streaming `--record` appends, `rows_000000.npy` and on.
pub const ROWS_PREFIX: &str = "rows_";

/// Whether an archive is a robot recording rather than a dance (finished, or the partial
/// file of a run that was streaming when it died).
pub fn is_recording(npz: &Npz) -> bool {
    (npz.has("goal_ticks") && npz.has("t")) || !streamed_rows(npz).is_empty()
}

/// The streamed row members of a partial recording, in order.
fn streamed_rows(npz: &Npz) -> Vec<String> {
    let mut names: Vec<String> = npz
        .names()
        .into_iter()
        .filter(|n| n.starts_with(ROWS_PREFIX))
        .collect();
    names.sort();
    names
}

/// A partial recording's rows (`t`, `phase`, goal ticks, present ticks, goal and present
/// radians per row) as a recording.
fn from_streamed_rows(
    path: &Path,
    archive: &Npz,
    names: &[String],
) -> Result<RobotRecording, EvalError> {
    let mut rows: Vec<f32> = Vec::new();
    let mut columns = None;
    for name in names {
        let a = archive.get(name)?;
        let width = match a.shape.as_slice() {
            [_, w] if *w >= 6 && (w - 2) % 4 == 0 && columns.is_none_or(|c| c == *w) => *w,
            other => {
                return Err(field(
                    path,
                    name,
                    "shape (rows, 2 + 4 × joints), the same in every member".into(),
                    format!("{other:?}"),
                ));
            }
        };
        columns = Some(width);
        rows.extend(a.to_f32());
    }
    let width = columns.unwrap_or(6);
    let joints = (width - 2) / 4;
    let column = |from: usize, len: usize| -> Vec<f32> {
        rows.chunks_exact(width)
            .flat_map(|r| r[from..from + len].iter().copied())
            .collect()
    };
    let (robot, joint_names, rate_hz, music_at_dance_start_s) = match archive.get("meta") {
        Ok(meta) => parse_meta(path, meta.bytes())?,
        Err(_) => (None, Vec::new(), None, 0.0),
    };
    Ok(RobotRecording {
        path: path.into(),
        t_s: column(0, 1),
        phase: column(1, 1).iter().map(|&p| p as u8).collect(),
        joints,
        goal_ticks: column(2, joints),
        goal_rad: column(2 + 2 * joints, joints),
        present_rad: column(2 + 3 * joints, joints),
        robot,
        joint_names,
        rate_hz,
        music_at_dance_start_s,
    })
}

fn field(path: &Path, name: &str, expected: String, got: String) -> EvalError {
    EvalError::Field {
        path: path.into(),
        field: name.into(),
        expected,
        got,
    }
}

/// Read a recording written by [`crate::playback::Recording::save`], or the partial file a
/// streaming run left ([`crate::playback::record_stream`]).
pub fn read_recording(path: &Path) -> Result<RobotRecording, EvalError> {
    let archive = npz::read(path)?;
    let streamed = streamed_rows(&archive);
    if !archive.has("t") && !streamed.is_empty() {
        return from_streamed_rows(path, &archive, &streamed);
    }
    let t = archive.get("t")?;
    if t.shape.len() != 1 {
        return Err(field(
            path,
            "t",
            "shape (ticks,)".into(),
            format!("{:?}", t.shape),
        ));
    }
    let rows = t.shape[0];
    let goal = archive.get("goal_ticks")?;
    let joints = match goal.shape.as_slice() {
        [r, j] if *r == rows => *j,
        other => {
            return Err(field(
                path,
                "goal_ticks",
                format!("shape ({rows}, joints) to match 't'"),
                format!("{other:?}"),
            ));
        }
    };
    let matrix = |name: &str| -> Result<Vec<f32>, EvalError> {
        let a = archive.get(name)?;
        if a.shape != [rows, joints] {
            return Err(field(
                path,
                name,
                format!("shape ({rows}, {joints}) to match 'goal_ticks'"),
                format!("{:?}", a.shape),
            ));
        }
        Ok(a.to_f32())
    };
    let t_s = t.to_f32();
    if let Some(i) = (1..rows).find(|&i| t_s[i].partial_cmp(&t_s[i - 1]) != Some(Ordering::Greater))
    {
        return Err(field(
            path,
            "t",
            "strictly increasing times".into(),
            format!("t[{i}] = {} after t[{}] = {}", t_s[i], i - 1, t_s[i - 1]),
        ));
    }
    let phase = if archive.has("phase") {
        let p = archive.get("phase")?;
        if p.shape != [rows] {
            return Err(field(
                path,
                "phase",
                format!("shape ({rows},) to match 't'"),
                format!("{:?}", p.shape),
            ));
        }
        p.to_f32().iter().map(|&v| v as u8).collect()
    } else {
        vec![1; rows]
    };
    let (robot, joint_names, rate_hz, music_at_dance_start_s) = match archive.get("meta") {
        Ok(meta) => parse_meta(path, meta.bytes())?,
        Err(_) => (None, Vec::new(), None, 0.0),
    };
    Ok(RobotRecording {
        path: path.into(),
        t_s,
        phase,
        joints,
        goal_ticks: goal.to_f32(),
        goal_rad: matrix("goal_rad")?,
        present_rad: matrix("present_rad")?,
        robot,
        joint_names,
        rate_hz,
        music_at_dance_start_s,
    })
}

type Meta = (Option<String>, Vec<String>, Option<f64>, f64);

fn parse_meta(path: &Path, bytes: &[u8]) -> Result<Meta, EvalError> {
    let bad = |got: String| field(path, "meta", "UTF-8 JSON with robot and joints".into(), got);
    let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| bad(e.to_string()))?;
    let robot = value
        .get("robot")
        .and_then(|r| r.as_str())
        .map(str::to_owned);
    let joints = value
        .get("joints")
        .and_then(|j| j.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|n| n.as_str().map(str::to_owned))
                .collect()
        })
        .unwrap_or_default();
    let rate = value
        .get("rate_hz")
        .and_then(|r| r.as_f64())
        .filter(|r| r.is_finite() && *r > 0.0);
    let music_start = match value.get("music_at_dance_start_s") {
        None => 0.0,
        Some(v) => v.as_f64().filter(|s| s.is_finite()).ok_or_else(|| {
            field(
                path,
                "meta.music_at_dance_start_s",
                "a finite number of seconds".into(),
                v.to_string(),
            )
        })?,
    };
    Ok((robot, joints, rate, music_start))
}

/// The joint groups tracking error is reported by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum JointGroup {
    /// Shoulders and elbows.
    Arms,
    /// Hips, knees and ankles.
    Legs,
    /// Waist and chest.
    Torso,
    /// Head pan and tilt.
    Head,
}

impl JointGroup {
    /// The group of a joint function.
    pub fn of(function: JointFunction) -> JointGroup {
        use JointFunction as F;
        match function {
            F::LShoulderPitch
            | F::LShoulderRoll
            | F::LShoulderYaw
            | F::LElbow
            | F::RShoulderPitch
            | F::RShoulderRoll
            | F::RShoulderYaw
            | F::RElbow => JointGroup::Arms,
            F::HeadPan | F::HeadTilt => JointGroup::Head,
            F::WaistYaw | F::WaistPitch | F::WaistRoll | F::ChestPitch | F::ChestRoll => {
                JointGroup::Torso
            }
            _ => JointGroup::Legs,
        }
    }

    /// Lower-case name for tables.
    pub fn name(self) -> &'static str {
        match self {
            JointGroup::Arms => "arms",
            JointGroup::Legs => "legs",
            JointGroup::Torso => "torso",
            JointGroup::Head => "head",
        }
    }
}

/// Present-vs-goal error of one joint group.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupError {
    /// The group.
    pub group: JointGroup,
    /// Samples with a read-back (rows × joints of the group).
    pub samples: usize,
    /// Mean absolute error.
    pub mean: Degrees,
    /// 95th percentile.
    pub p95: Degrees,
    /// Largest.
    pub max: Degrees,
}

/// What a recording shows about limits, speed and tracking.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingReport {
    /// Rows (ticks) recorded.
    pub ticks: usize,
    /// Goal values outside their joint's tick limits, over all rows and joints.
    pub goals_outside_limits: usize,
    /// Consecutive goal pairs moving a joint faster than its velocity limit over the time
    /// measured between them (one tick of rounding allowed): what the servos were sent.
    pub steps_too_fast: usize,
    /// The same over the loop's nominal period (`meta.rate_hz`): steps the trajectory itself
    /// asked for, apart from loop jitter; `None` without a rate.
    pub steps_too_fast_nominal: Option<usize>,
    /// The joint with the most too-fast steps, and its count.
    pub fastest_joint: Option<(String, usize)>,
    /// Present vs goal, per group present on the robot.
    pub groups: Vec<GroupError>,
}

/// Check `rec` against `robot` (whose joints must match the recording's, in order).
pub fn check(rec: &RobotRecording, robot: &Robot) -> Result<TrackingReport, EvalError> {
    if rec.joints != robot.joints.len() {
        return Err(field(
            &rec.path,
            "goal_ticks",
            format!(
                "{} joints, as robot '{}' has",
                robot.joints.len(),
                robot.name
            ),
            format!("{} joints", rec.joints),
        ));
    }
    if !rec.joint_names.is_empty() {
        let names: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
        if rec
            .joint_names
            .iter()
            .map(String::as_str)
            .ne(names.iter().copied())
        {
            return Err(field(
                &rec.path,
                "meta.joints",
                format!("robot '{}' joints {names:?}", robot.name),
                format!("{:?}", rec.joint_names),
            ));
        }
    }
    let n = rec.joints;
    let rows = rec.t_s.len();
    let mut outside = 0;
    for row in rec.goal_ticks.chunks_exact(n) {
        for (g, joint) in row.iter().zip(&robot.joints) {
            let (lo, hi) = joint.tick_limits();
            if !(lo.0 as f32..=hi.0 as f32).contains(g) {
                outside += 1;
            }
        }
    }
    let mut fast = vec![0usize; n];
    let mut nominal = 0;
    for i in 1..rows {
        let dt = f64::from(rec.t_s[i] - rec.t_s[i - 1]);
        for (j, joint) in robot.joints.iter().enumerate() {
            let step = f64::from((rec.goal_rad[i * n + j] - rec.goal_rad[(i - 1) * n + j]).abs());
            let speed = f64::from(joint.max_velocity.to_radians_per_second().0);
            let tick = std::f64::consts::TAU / f64::from(joint.model.position.ticks_per_rev());
            if step > speed * dt + tick {
                fast[j] += 1;
            }
            if rec.rate_hz.is_some_and(|r| step > speed / r + tick) {
                nominal += 1;
            }
        }
    }
    let fastest_joint = (0..n)
        .max_by_key(|&j| fast[j])
        .filter(|&j| fast[j] > 0)
        .map(|j| (robot.joints[j].name.clone(), fast[j]));
    let mut by_group: Vec<(JointGroup, Vec<f32>)> = Vec::new();
    for (j, joint) in robot.joints.iter().enumerate() {
        let group = JointGroup::of(joint.function);
        let errors = (0..rows).filter_map(|i| {
            let (g, p) = (rec.goal_rad[i * n + j], rec.present_rad[i * n + j]);
            (g.is_finite() && p.is_finite()).then(|| Radians((p - g).abs()).to_degrees().0)
        });
        match by_group.iter_mut().find(|(g, _)| *g == group) {
            Some((_, v)) => v.extend(errors),
            None => by_group.push((group, errors.collect())),
        }
    }
    by_group.sort_by_key(|(g, _)| *g);
    let groups = by_group
        .into_iter()
        .filter_map(|(group, mut v)| {
            v.sort_by(f32::total_cmp);
            let mean = v.iter().map(|&e| f64::from(e)).sum::<f64>() / v.len().max(1) as f64;
            Some(GroupError {
                group,
                samples: v.len(),
                mean: Degrees(mean as f32),
                p95: Degrees(quantile(&v, 0.95)?),
                max: Degrees(*v.last()?),
            })
        })
        .collect();
    Ok(TrackingReport {
        ticks: rows,
        goals_outside_limits: outside,
        steps_too_fast: fast.iter().sum(),
        steps_too_fast_nominal: rec.rate_hz.map(|_| nominal),
        fastest_joint,
        groups,
    })
}
