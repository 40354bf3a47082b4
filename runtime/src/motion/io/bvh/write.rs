//! Writing motions as BVH with the SMPL skeleton: y-up, centimetres, `Zrotation Xrotation
//! Yrotation` degrees, the neutral SMPL offsets.

use std::fmt::Write as _;
use std::path::Path;

use glam::Vec3;

use crate::motion::axes::pose_z_up_to_y_up;
use crate::motion::io::error::MotionError;
use crate::motion::pose::Motion;
use crate::motion::rotation::quat_to_euler_zxy;
use crate::motion::skeleton::{JOINTS, Joint, OFFSETS, children};

/// Centimetres per metre: the unit of written files.
const CM_PER_M: f32 = 100.0;

/// The joints in the order they are written: depth first from the pelvis.
fn write_order() -> Vec<Joint> {
    fn visit(j: Joint, out: &mut Vec<Joint>) {
        out.push(j);
        for c in children(j) {
            visit(c, out);
        }
    }
    let mut out = Vec::with_capacity(JOINTS);
    visit(Joint::Pelvis, &mut out);
    out
}

/// A motion as BVH text (y-up, centimetres, ZXY degrees).
pub fn to_string(motion: &Motion) -> String {
    let mut s = String::from("HIERARCHY\n");
    let v = |v: Vec3| {
        let v = v * CM_PER_M;
        format!("{:.6} {:.6} {:.6}", v.x, v.y, v.z)
    };
    fn close(s: &mut String, depth: usize) {
        let _ = writeln!(s, "{}}}", "  ".repeat(depth));
    }
    let order = write_order();
    let mut open: Vec<Joint> = Vec::new();
    for &j in &order {
        while let Some(&top) = open.last() {
            if Some(top) == j.parent() {
                break;
            }
            open.pop();
            close(&mut s, open.len());
        }
        let pad = "  ".repeat(open.len());
        let kind = if j == Joint::Pelvis { "ROOT" } else { "JOINT" };
        let _ = writeln!(s, "{pad}{kind} {}\n{pad}{{", j.name());
        let _ = writeln!(s, "{pad}  OFFSET {}", v(OFFSETS[j.index()]));
        if j == Joint::Pelvis {
            let _ = writeln!(
                s,
                "{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            );
        } else {
            let _ = writeln!(s, "{pad}  CHANNELS 3 Zrotation Xrotation Yrotation");
        }
        if children(j).next().is_none() {
            // End sites carry no channel; this one continues the bone by half its length.
            let _ = writeln!(
                s,
                "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {}\n{pad}  }}",
                v(OFFSETS[j.index()] * 0.5)
            );
        }
        open.push(j);
    }
    while open.pop().is_some() {
        close(&mut s, open.len());
    }
    let _ = writeln!(
        s,
        "MOTION\nFrames: {}\nFrame Time: {:.12}",
        motion.len(),
        1.0 / motion.fps.get()
    );
    for pose in &motion.poses {
        let p = pose_z_up_to_y_up(pose);
        let mut line = v(p.root);
        for &j in &order {
            let [z, x, y] = quat_to_euler_zxy(p.rotations[j.index()]);
            let _ = write!(
                line,
                " {:.6} {:.6} {:.6}",
                z.to_degrees(),
                x.to_degrees(),
                y.to_degrees()
            );
        }
        s.push_str(&line);
        s.push('\n');
    }
    s
}

/// Write a motion as BVH.
pub fn write(path: &Path, motion: &Motion) -> Result<(), MotionError> {
    if motion.is_empty() {
        return Err(MotionError::Empty { path: path.into() });
    }
    std::fs::write(path, to_string(motion)).map_err(|source| MotionError::Io {
        path: path.into(),
        source,
    })
}
