//! Turning a file's SMPL arrays into a [`Motion`]: shape checks, the non-finite policy and
//! the world's up axis. Every reader ends here, so they all check and report alike.

use std::ops::Range;
use std::path::Path;

use glam::{Quat, Vec3};

use super::LoadOptions;
use super::error::MotionError;
use super::limits;
use super::pickle::Value;
use crate::motion::axes;
use crate::motion::pose::{Fps, Metadata, Motion, Pose, Trimmed};
use crate::motion::rotation::axis_angle_to_quat;
use crate::motion::skeleton::JOINTS;
use crate::npy::{Array, Dtype};

/// The up axis of a file's world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Up {
    /// +y is up (AIST++, dance-with-melody, BVH): turned to z-up on load.
    Y,
    /// +z is up (AMASS, EDGE output, the project's own files).
    Z,
}

/// A 2-D (or `(N, J, 3)`) array's rows, width and values, checked: `cols` lists the widths
/// the format allows; with `at_least`, any wider array is taken too.
pub fn matrix(
    path: &Path,
    field: &str,
    array: &Array,
    cols: &[usize],
    at_least: bool,
) -> Result<(usize, usize, Vec<f32>), MotionError> {
    let want = || {
        let list = cols
            .iter()
            .map(|c| format!("(N, {c})"))
            .collect::<Vec<_>>()
            .join(" or ");
        if at_least {
            format!("{list} or wider")
        } else {
            list
        }
    };
    let bad = || MotionError::BadField {
        path: path.into(),
        field: field.into(),
        expected: want(),
        got: format!("shape {:?}", array.shape),
    };
    let (rows, width) = match array.shape.as_slice() {
        [r, c] => (*r, *c),
        // (N, 24, 3) joint arrays are (N, 72) rows.
        [r, a, b] => (*r, a * b),
        _ => return Err(bad()),
    };
    let ok = cols.contains(&width) || (at_least && cols.iter().any(|&c| width >= c));
    if !ok {
        return Err(bad());
    }
    Ok((rows, width, array.to_f32()))
}

/// A field of an unpickled dict as an array (plain numbers become 0-D arrays).
pub fn pickle_field(path: &Path, dict: &Value, field: &str) -> Result<Array, MotionError> {
    let bad = |got: &str| MotionError::BadField {
        path: path.into(),
        field: field.into(),
        expected: "a numpy array".into(),
        got: got.into(),
    };
    match dict.get(field) {
        Some(Value::Array(a)) => Ok(a.clone()),
        Some(Value::Float(v)) => {
            Array::from_le_bytes(Vec::new(), Dtype::F64, v.to_le_bytes().to_vec())
                .map_err(|_| bad("float"))
        }
        Some(Value::Int(v)) => {
            Array::from_le_bytes(Vec::new(), Dtype::Int(8), v.to_le_bytes().to_vec())
                .map_err(|_| bad("int"))
        }
        Some(other) => Err(bad(other.type_name())),
        None => Err(MotionError::MissingField {
            path: path.into(),
            field: field.into(),
            found: dict.keys(),
        }),
    }
}

/// A one-element array's value. A `float32` is taken as the decimal it was written from
/// (`25.825`, not `25.825000762939453`).
pub fn scalar(path: &Path, field: &str, array: &Array) -> Result<f64, MotionError> {
    let shortest = |v: f32| v.to_string().parse::<f64>().unwrap_or(f64::from(v));
    match (array.dtype, array.to_f64().as_slice()) {
        (Dtype::F32, [v]) => Ok(shortest(*v as f32)),
        (_, [v]) => Ok(*v),
        _ => Err(MotionError::BadField {
            path: path.into(),
            field: field.into(),
            expected: "a single number".into(),
            got: format!("shape {:?}", array.shape),
        }),
    }
}

/// A frame rate read from a file, checked.
pub fn fps(path: &Path, field: &str, value: f64) -> Result<Fps, MotionError> {
    Fps::new(value).map_err(|_| MotionError::BadField {
        path: path.into(),
        field: field.into(),
        expected: format!("a frame rate of {}-{} fps", Fps::MIN.get(), Fps::MAX.get()),
        got: format!("{value} fps"),
    })
}

/// The frames to keep given which are bad: all of them, or (with trimming) the longest
/// run of good ones, with a record of what was cut.
pub fn finite_range(
    path: &Path,
    bad: &[bool],
    options: &LoadOptions,
) -> Result<(Range<usize>, Option<Trimmed>), MotionError> {
    let n_bad = bad.iter().filter(|&&b| b).count();
    if bad.is_empty() {
        return Err(MotionError::Empty { path: path.into() });
    }
    if n_bad == 0 {
        return Ok((0..bad.len(), None));
    }
    let first = bad.iter().position(|&b| b).unwrap_or(0);
    if !options.trim_non_finite || n_bad == bad.len() {
        return Err(MotionError::NonFinite {
            path: path.into(),
            first_frame: first,
            frames: n_bad,
        });
    }
    let mut best = 0..0;
    let mut start = 0;
    for i in 0..=bad.len() {
        if i == bad.len() || bad[i] {
            if i - start > best.len() {
                best = start..i;
            }
            start = i + 1;
        }
    }
    let trimmed = Trimmed {
        source_frames: bad.len(),
        kept_start: best.start,
        kept_end: best.end,
        non_finite_frames: n_bad,
    };
    Ok((best, Some(trimmed)))
}

/// SMPL arrays as a file holds them.
#[derive(Debug)]
pub struct SmplArrays<'a> {
    /// The file, for messages.
    pub path: &'a Path,
    /// Name of the pose field, for messages.
    pub poses_field: &'a str,
    /// Axis-angle rows (radians), `width` floats each; the first 72 are the 24 body joints.
    pub poses: &'a [f32],
    /// Floats per pose row.
    pub width: usize,
    /// Name of the translation field, for messages.
    pub trans_field: &'a str,
    /// Translation rows, 3 floats each, in the file's unit.
    pub trans: &'a [f32],
    /// Metres per unit of `trans`.
    pub metres_per_unit: f32,
    /// The motion's frame rate.
    pub fps: Fps,
    /// The file's up axis.
    pub up: Up,
}

/// Build a z-up motion from axis-angle poses and translations.
pub fn from_axis_angle(
    a: &SmplArrays<'_>,
    mut meta: Metadata,
    options: &LoadOptions,
) -> Result<Motion, MotionError> {
    let frames = a.poses.len() / a.width.max(1);
    if a.trans.len() != frames * 3 {
        return Err(MotionError::BadField {
            path: a.path.into(),
            field: a.trans_field.into(),
            expected: format!("(N, 3) with N = {frames} as in '{}'", a.poses_field),
            got: format!("{} values", a.trans.len()),
        });
    }
    let bad: Vec<bool> = (0..frames)
        .map(|i| {
            let row = &a.poses[i * a.width..i * a.width + 3 * JOINTS];
            let t = &a.trans[3 * i..3 * i + 3];
            row.iter().chain(t).any(|&v| !limits::usable(v))
        })
        .collect();
    let (range, trimmed) = finite_range(a.path, &bad, options)?;
    meta.trimmed = trimmed;
    let poses = range
        .map(|i| {
            let row = &a.poses[i * a.width..i * a.width + 3 * JOINTS];
            let mut rotations = [Quat::IDENTITY; JOINTS];
            for (j, q) in rotations.iter_mut().enumerate() {
                *q = axis_angle_to_quat(Vec3::new(row[3 * j], row[3 * j + 1], row[3 * j + 2]));
            }
            let t = &a.trans[3 * i..3 * i + 3];
            let pose = Pose {
                root: Vec3::new(t[0], t[1], t[2]) * a.metres_per_unit,
                rotations,
            };
            match a.up {
                Up::Y => axes::pose_y_up_to_z_up(&pose),
                Up::Z => pose,
            }
        })
        .collect();
    Ok(Motion {
        fps: a.fps,
        poses,
        contacts: None,
        meta,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn longest_finite_run_is_kept() {
        let p = Path::new("x.npz");
        let bad = [true, false, false, true, false, false, false, true];
        let trim = LoadOptions {
            trim_non_finite: true,
            ..LoadOptions::default()
        };
        let (r, t) = finite_range(p, &bad, &trim).unwrap();
        assert_eq!(r, 4..7);
        assert_eq!(
            t,
            Some(Trimmed {
                source_frames: 8,
                kept_start: 4,
                kept_end: 7,
                non_finite_frames: 3
            })
        );
        let e = finite_range(p, &bad, &LoadOptions::default()).unwrap_err();
        assert!(matches!(
            e,
            MotionError::NonFinite {
                first_frame: 0,
                frames: 3,
                ..
            }
        ));
        assert!(finite_range(p, &[true, true], &trim).is_err());
        assert!(matches!(
            finite_range(p, &[], &trim),
            Err(MotionError::Empty { .. })
        ));
    }
}
