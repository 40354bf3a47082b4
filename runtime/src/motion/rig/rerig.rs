//! An SMPL motion written onto another rig as BVH: a family's joint names, a T-pose, an
//! A-pose or bones laid along their joints' x axes, any units and channel order, y-up or
//! z-up, a root above the hips, CMU's hip joints, twist joints in the arms, six channels on
//! every joint. The reader's known-answer tests re-rig real dances this way and read them
//! back; it also hands a dance to a tool that wants one of these rigs.

use std::fmt::Write as _;

use glam::{EulerRot, Quat, Vec3};

use super::to_smpl::UpAxis;
use crate::motion::fk::forward;
use crate::motion::pose::{Motion, Pose};
use crate::motion::skeleton::{JOINTS, Joint, OFFSETS, Y_UP_TO_Z_UP};

/// A rig family's joint names, SMPL order; `None` where the family has no such joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Mixamo, as Blender exports it (`mixamorig:` prefix).
    Mixamo,
    /// CMU's BVH conversions, with `LHipJoint` above each thigh.
    Cmu,
    /// HumanIK / LAFAN1 (`LeftUpLeg`, `LeftToe`).
    HumanIk,
    /// Bandai-Namco style (`UpperLeg_L`), with `joint_Root` above the hips.
    BandaiNamco,
    /// Blender `.L`/`.R` (Rigify-like `thigh.L`).
    Blender,
    /// Unreal (`thigh_l`, `calf_l`, `upperarm_twist_01_l`).
    Unreal,
}

impl Family {
    /// Every family.
    pub const ALL: [Family; 6] = [
        Family::Mixamo,
        Family::Cmu,
        Family::HumanIk,
        Family::BandaiNamco,
        Family::Blender,
        Family::Unreal,
    ];

    /// The family's name for each SMPL joint.
    pub fn names(self) -> [Option<String>; JOINTS] {
        let table: [&str; JOINTS] = match self {
            Family::Mixamo | Family::HumanIk | Family::Cmu => [
                "Hips",
                "LeftUpLeg",
                "RightUpLeg",
                "Spine",
                "LeftLeg",
                "RightLeg",
                "Spine1",
                "LeftFoot",
                "RightFoot",
                "Spine2",
                "LeftToeBase",
                "RightToeBase",
                "Neck",
                "LeftShoulder",
                "RightShoulder",
                "Head",
                "LeftArm",
                "RightArm",
                "LeftForeArm",
                "RightForeArm",
                "LeftHand",
                "RightHand",
                "LeftHandMiddle1",
                "RightHandMiddle1",
            ],
            Family::BandaiNamco => [
                "Hips",
                "UpperLeg_L",
                "UpperLeg_R",
                "Spine",
                "LowerLeg_L",
                "LowerLeg_R",
                "Chest",
                "Foot_L",
                "Foot_R",
                "Chest2",
                "Toes_L",
                "Toes_R",
                "Neck",
                "Shoulder_L",
                "Shoulder_R",
                "Head",
                "UpperArm_L",
                "UpperArm_R",
                "LowerArm_L",
                "LowerArm_R",
                "Hand_L",
                "Hand_R",
                "-",
                "-",
            ],
            Family::Blender => [
                "hips",
                "thigh.L",
                "thigh.R",
                "spine",
                "shin.L",
                "shin.R",
                "spine.001",
                "foot.L",
                "foot.R",
                "chest",
                "toe.L",
                "toe.R",
                "neck",
                "shoulder.L",
                "shoulder.R",
                "head",
                "upper_arm.L",
                "upper_arm.R",
                "forearm.L",
                "forearm.R",
                "hand.L",
                "hand.R",
                "-",
                "-",
            ],
            Family::Unreal => [
                "pelvis",
                "thigh_l",
                "thigh_r",
                "spine_01",
                "calf_l",
                "calf_r",
                "spine_02",
                "foot_l",
                "foot_r",
                "spine_03",
                "ball_l",
                "ball_r",
                "neck_01",
                "clavicle_l",
                "clavicle_r",
                "head",
                "upperarm_l",
                "upperarm_r",
                "lowerarm_l",
                "lowerarm_r",
                "hand_l",
                "hand_r",
                "middle_01_l",
                "middle_01_r",
            ],
        };
        let mut out: [Option<String>; JOINTS] = Default::default();
        for (o, n) in out.iter_mut().zip(table) {
            if n != "-" {
                *o = Some(match self {
                    Family::Mixamo => format!("mixamorig:{n}"),
                    Family::HumanIk if n.ends_with("ToeBase") => n.replace("ToeBase", "Toe"),
                    Family::Cmu if n == "Spine" => "Spine".into(),
                    _ => n.to_string(),
                });
            }
        }
        if self == Family::Cmu {
            out[Joint::Spine1.index()] = Some("LowerBack".into());
            out[Joint::Spine2.index()] = Some("Spine".into());
            out[Joint::Spine3.index()] = Some("Spine1".into());
            out[Joint::LHand.index()] = Some("LeftFingerBase".into());
            out[Joint::RHand.index()] = Some("RightFingerBase".into());
        }
        out
    }
}

/// How the rig's joint frames sit at its rest pose (all channels zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RestStyle {
    /// Frames aligned with the world, arms out level: SMPL's own rest.
    TPose,
    /// Frames aligned with the world, arms lowered 45°.
    APose,
    /// Each joint's x axis along its bone, rolled about it by an arbitrary angle: the rest
    /// pose is a line.
    BonesAlongX,
}

/// A synthetic rig to write a motion onto.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigSpec {
    /// Its joint names.
    pub family: Family,
    /// Its rest pose.
    pub rest: RestStyle,
    /// File units a metre (100 for centimetres).
    pub units_per_metre: f32,
    /// Its world's up axis.
    pub up: UpAxis,
    /// A static root joint above the hips.
    pub root_above_hips: bool,
    /// Position channels on every joint, holding its offset (Maya, MotionBuilder).
    pub six_channels: bool,
    /// A twist joint halfway along each upper arm and forearm, turning about the bone.
    pub twist_joints: bool,
    /// Rotation channel order; the rotation is the product in this order.
    pub order: EulerRot,
    /// Put a T-pose before the motion's first frame, as many exporters do.
    pub tpose_first_frame: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Root,
    Smpl(Joint),
    /// CMU's zero-length joint above a thigh.
    HipJoint,
    /// A twist joint on the bone from this SMPL joint to its child.
    Twist(Joint),
}

struct OutJoint {
    name: String,
    parent: Option<usize>,
    role: Role,
    offset: Vec3,
}

/// The SMPL child a joint's bone points to, for laying bones along x.
fn bone_child(j: Joint) -> Option<Joint> {
    match j {
        Joint::Pelvis => Some(Joint::Spine1),
        Joint::Spine3 => Some(Joint::Neck),
        _ => super::to_smpl::primary_child(j),
    }
}

/// Each SMPL joint's rig frame at the rest pose, in SMPL's body frame: the rig's global
/// rotation is SMPL's times its inverse.
fn rest_frames(style: RestStyle, names: &[Option<String>; JOINTS]) -> [Quat; JOINTS] {
    let mut b = [Quat::IDENTITY; JOINTS];
    for j in Joint::ALL {
        let parent = j.parent().map_or(Quat::IDENTITY, |p| b[p.index()]);
        b[j.index()] = match style {
            RestStyle::TPose => Quat::IDENTITY,
            RestStyle::APose => match j {
                Joint::LShoulder => Quat::from_rotation_z(-45f32.to_radians()),
                Joint::RShoulder => Quat::from_rotation_z(45f32.to_radians()),
                _ => parent,
            },
            // A bone the rig does not carry (a hand without a joint inside it) has no
            // direction to lay along: it keeps its parent's frame.
            RestStyle::BonesAlongX => match bone_child(j).filter(|c| names[c.index()].is_some()) {
                Some(c) => {
                    let roll = (37.0 * (j.index() % 5) as f32 - 60.0).to_radians();
                    Quat::from_rotation_x(roll)
                        * Quat::from_rotation_arc(OFFSETS[c.index()].normalize(), Vec3::X)
                }
                None => parent,
            },
        };
    }
    b
}

fn layout(spec: &RigSpec, b: &[Quat; JOINTS]) -> Vec<OutJoint> {
    let names = spec.family.names();
    let u = spec.units_per_metre;
    let mut out: Vec<OutJoint> = Vec::new();
    let mut index = [usize::MAX; JOINTS];
    if spec.root_above_hips {
        out.push(OutJoint {
            name: if spec.family == Family::BandaiNamco {
                "joint_Root".into()
            } else {
                "Root".into()
            },
            parent: None,
            role: Role::Root,
            offset: Vec3::ZERO,
        });
    }
    for j in Joint::ALL {
        let mut parent = j.parent().map(|p| index[p.index()]);
        if j == Joint::Pelvis && spec.root_above_hips {
            parent = Some(0);
        }
        let mut offset = match j.parent() {
            Some(p) => b[p.index()] * OFFSETS[j.index()] * u,
            None => Vec3::ZERO,
        };
        if spec.family == Family::Cmu && matches!(j, Joint::LHip | Joint::RHip) {
            out.push(OutJoint {
                name: if j == Joint::LHip {
                    "LHipJoint"
                } else {
                    "RHipJoint"
                }
                .into(),
                parent,
                role: Role::HipJoint,
                offset,
            });
            parent = Some(out.len() - 1);
            offset = Vec3::ZERO;
        }
        let arm_twist = matches!(
            j,
            Joint::LElbow | Joint::RElbow | Joint::LWrist | Joint::RWrist
        );
        if spec.twist_joints && arm_twist {
            let p = j.parent().expect("arm joints have parents");
            let name = names[p.index()].clone().unwrap_or_default();
            out.push(OutJoint {
                name: format!("{name}Twist"),
                parent,
                role: Role::Twist(p),
                offset: offset * 0.5,
            });
            parent = Some(out.len() - 1);
            offset *= 0.5;
        }
        let Some(name) = names[j.index()].clone() else {
            continue;
        };
        index[j.index()] = out.len();
        out.push(OutJoint {
            name,
            parent,
            role: Role::Smpl(j),
            offset,
        });
    }
    out
}

/// How the hierarchy's joints are written.
struct Style<'a> {
    axes: &'a str,
    hips_offset: Vec3,
    six_channels: bool,
}

/// Write joint `i` and everything below it.
fn emit(
    s: &mut String,
    joints: &[OutJoint],
    kids: &[Vec<usize>],
    i: usize,
    depth: usize,
    style: &Style<'_>,
) {
    let j = &joints[i];
    let pad = "\t".repeat(depth);
    let kind = if j.parent.is_none() { "ROOT" } else { "JOINT" };
    let hips = j.role == Role::Smpl(Joint::Pelvis);
    let offset = if hips { style.hips_offset } else { j.offset };
    let _ = writeln!(s, "{pad}{kind} {}\n{pad}{{", j.name);
    let _ = writeln!(
        s,
        "{pad}\tOFFSET {:.6} {:.6} {:.6}",
        offset.x, offset.y, offset.z
    );
    if j.parent.is_none() || style.six_channels || hips {
        let _ = writeln!(
            s,
            "{pad}\tCHANNELS 6 Xposition Yposition Zposition {}",
            style.axes
        );
    } else {
        let _ = writeln!(s, "{pad}\tCHANNELS 3 {}", style.axes);
    }
    if kids[i].is_empty() {
        let end = if j.offset.length() > 0.0 {
            j.offset * 0.5
        } else {
            Vec3::X
        };
        let _ = writeln!(
            s,
            "{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {:.6} {:.6} {:.6}\n{pad}\t}}",
            end.x, end.y, end.z
        );
    }
    for &k in &kids[i] {
        emit(s, joints, kids, k, depth + 1, style);
    }
    let _ = writeln!(s, "{pad}}}");
}

/// The motion as BVH text on the rig.
pub fn to_bvh(motion: &Motion, spec: &RigSpec) -> String {
    let motion = &as_written(motion, spec);
    let b = rest_frames(spec.rest, &spec.family.names());
    let joints = layout(spec, &b);
    let u = spec.units_per_metre;
    let world = match spec.up {
        UpAxis::Y => Y_UP_TO_Z_UP.inverse(),
        UpAxis::Z => Quat::IDENTITY,
    };
    // The hips' offset is where they stand in the first frame, as exporters write it.
    let hips_offset = motion
        .poses
        .first()
        .map_or(Vec3::ZERO, |p| world * p.root * u);
    let axes = match spec.order {
        EulerRot::XYZ => "Xrotation Yrotation Zrotation",
        EulerRot::XZY => "Xrotation Zrotation Yrotation",
        EulerRot::YXZ => "Yrotation Xrotation Zrotation",
        EulerRot::YZX => "Yrotation Zrotation Xrotation",
        EulerRot::ZXY => "Zrotation Xrotation Yrotation",
        _ => "Zrotation Yrotation Xrotation",
    };

    let mut s = String::from("HIERARCHY\n");
    let kids: Vec<Vec<usize>> = (0..joints.len())
        .map(|i| {
            (0..joints.len())
                .filter(|&k| joints[k].parent == Some(i))
                .collect()
        })
        .collect();
    let style = Style {
        axes,
        hips_offset,
        six_channels: spec.six_channels,
    };
    emit(&mut s, &joints, &kids, 0, 0, &style);
    // Values follow the hierarchy's depth-first order.
    let mut order = Vec::with_capacity(joints.len());
    let mut stack = vec![0];
    while let Some(i) = stack.pop() {
        order.push(i);
        stack.extend(kids[i].iter().rev());
    }
    let _ = writeln!(
        s,
        "MOTION\nFrames: {}\nFrame Time: {:.9}",
        motion.len(),
        1.0 / motion.fps.get()
    );

    for frame in rig_frames(motion, spec, &joints, &b, world) {
        let mut line = String::new();
        for &i in &order {
            let j = &joints[i];
            let position = match j.role {
                Role::Smpl(Joint::Pelvis) | Role::Root => Some(frame[i].1),
                _ if spec.six_channels => Some(j.offset),
                _ => None,
            };
            if let Some(p) = position {
                let _ = write!(line, "{:.6} {:.6} {:.6} ", p.x, p.y, p.z);
            }
            let (a, b2, c) = frame[i].0.to_euler(spec.order);
            let _ = write!(
                line,
                "{:.6} {:.6} {:.6} ",
                a.to_degrees(),
                b2.to_degrees(),
                c.to_degrees()
            );
        }
        s.push_str(line.trim_end());
        s.push('\n');
    }
    s
}

/// Each frame's local rotation and translation (rig units) of every rig joint, in `joints`
/// order, in a rig world `world` away from the motion's z-up world.
fn rig_frames(
    motion: &Motion,
    spec: &RigSpec,
    joints: &[OutJoint],
    b: &[Quat; JOINTS],
    world: Quat,
) -> Vec<Vec<(Quat, Vec3)>> {
    let u = spec.units_per_metre;
    motion
        .poses
        .iter()
        .enumerate()
        .map(|(f, pose)| {
            let t = f as f32 / motion.fps.get() as f32;
            let g = forward(pose);
            let rig_global = |j: Joint| world * g.rotations[j.index()] * b[j.index()].inverse();
            let mut globals = vec![Quat::IDENTITY; joints.len()];
            let mut out = Vec::with_capacity(joints.len());
            // Parents precede children in `joints`.
            for (i, j) in joints.iter().enumerate() {
                let parent_g = j.parent.map_or(Quat::IDENTITY, |p| globals[p]);
                let global = match j.role {
                    Role::Root => Quat::IDENTITY,
                    Role::Smpl(s) => rig_global(s),
                    Role::HipJoint => parent_g,
                    Role::Twist(of) => {
                        let axis = j.offset.try_normalize().unwrap_or(Vec3::X);
                        let angle = 40f32.to_radians()
                            * (std::f32::consts::TAU * t / 3.0 + of.index() as f32).sin();
                        parent_g * Quat::from_axis_angle(axis, angle)
                    }
                };
                globals[i] = global;
                let translation = match j.role {
                    Role::Smpl(Joint::Pelvis) => world * pose.root * u,
                    Role::Root => Vec3::ZERO,
                    _ => j.offset,
                };
                out.push(((parent_g.inverse() * global).normalize(), translation));
            }
            out
        })
        .collect()
}

/// The motion as a glTF 2.0 document (JSON, its buffer a base64 data URI) on the rig: the
/// joints as nodes of one skin under an `Armature` node that scales rig units to metres
/// (and, for a z-up rig, a `Z_UP` node that turns it into glTF's y-up world), one animation
/// with a linear rotation channel a joint and the hips' translation.
pub fn to_gltf(motion: &Motion, spec: &RigSpec) -> String {
    let motion = &as_written(motion, spec);
    use base64::Engine as _;
    let b = rest_frames(spec.rest, &spec.family.names());
    let joints = layout(spec, &b);
    let world = match spec.up {
        UpAxis::Y => Y_UP_TO_Z_UP.inverse(),
        UpAxis::Z => Quat::IDENTITY,
    };
    let frames = rig_frames(motion, spec, &joints, &b, world);
    let n = motion.len();
    let mut bytes: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut push = |values: &[f32], kind: &str, count: usize, bytes: &mut Vec<u8>| {
        let offset = bytes.len();
        for v in values {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        views.push(
            serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": values.len() * 4}),
        );
        let mut acc = serde_json::json!({"bufferView": views.len() - 1, "componentType": 5126, "count": count, "type": kind});
        if kind == "SCALAR" {
            let (lo, hi) = values
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            acc["min"] = serde_json::json!([lo]);
            acc["max"] = serde_json::json!([hi]);
        }
        accessors.push(acc);
        accessors.len() - 1
    };
    let times: Vec<f32> = (0..n).map(|f| f as f32 / motion.fps.get() as f32).collect();
    let time_acc = push(&times, "SCALAR", n, &mut bytes);
    let top = usize::from(spec.up == UpAxis::Z) + 1;
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for (i, j) in joints.iter().enumerate() {
        let rot: Vec<f32> = frames.iter().flat_map(|f| f[i].0.to_array()).collect();
        let acc = push(&rot, "VEC4", n, &mut bytes);
        samplers
            .push(serde_json::json!({"input": time_acc, "output": acc, "interpolation": "LINEAR"}));
        channels.push(serde_json::json!({"sampler": samplers.len() - 1, "target": {"node": top + i, "path": "rotation"}}));
        if matches!(j.role, Role::Smpl(Joint::Pelvis)) {
            let tr: Vec<f32> = frames.iter().flat_map(|f| f[i].1.to_array()).collect();
            let acc = push(&tr, "VEC3", n, &mut bytes);
            samplers.push(
                serde_json::json!({"input": time_acc, "output": acc, "interpolation": "LINEAR"}),
            );
            channels.push(serde_json::json!({"sampler": samplers.len() - 1, "target": {"node": top + i, "path": "translation"}}));
        }
    }
    let mut nodes = Vec::new();
    if spec.up == UpAxis::Z {
        let r = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2).to_array();
        nodes.push(serde_json::json!({"name": "Z_UP", "rotation": r, "children": [1]}));
    }
    let s = 1.0 / spec.units_per_metre;
    nodes.push(serde_json::json!({"name": "Armature", "scale": [s, s, s], "children": [top]}));
    for (i, j) in joints.iter().enumerate() {
        let children: Vec<usize> = (0..joints.len())
            .filter(|&k| joints[k].parent == Some(i))
            .map(|k| top + k)
            .collect();
        let t = frames.first().map_or(j.offset, |f| f[i].1);
        let mut node = serde_json::json!({"name": j.name, "translation": t.to_array()});
        if !children.is_empty() {
            node["children"] = serde_json::json!(children);
        }
        nodes.push(node);
    }
    let skin_joints: Vec<usize> = (0..joints.len()).map(|i| top + i).collect();
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bytes)
    );
    serde_json::json!({
        "asset": {"version": "2.0", "generator": "pamd rerig"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "skins": [{"joints": skin_joints}],
        "animations": [{"samplers": samplers, "channels": channels}],
        "buffers": [{"byteLength": bytes.len(), "uri": uri}],
        "bufferViews": views,
        "accessors": accessors,
    })
    .to_string()
}

/// How far a motion read back is from the original: SMPL local rotations (the joints the
/// rig carries) and joint positions from forward kinematics, over every frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Errors {
    /// Mean rotation error, degrees.
    pub rotation_mean_deg: f32,
    /// 95th percentile rotation error, degrees.
    pub rotation_p95_deg: f32,
    /// Mean joint position error, metres.
    pub position_mean_m: f32,
    /// 95th percentile joint position error, metres.
    pub position_p95_m: f32,
}

/// Compare a motion read back from a rig with the original, over `joints`.
pub fn compare(original: &Motion, read: &Motion, joints: &[Joint]) -> Errors {
    let mut rot = Vec::new();
    let mut pos = Vec::new();
    for (a, b) in original.poses.iter().zip(&read.poses) {
        let (ga, gb) = (forward(a), forward(b));
        for &j in joints {
            rot.push(
                a.rotations[j.index()]
                    .angle_between(b.rotations[j.index()])
                    .to_degrees(),
            );
            pos.push(ga.positions[j.index()].distance(gb.positions[j.index()]));
        }
    }
    let stats = |mut v: Vec<f32>| {
        v.sort_by(f32::total_cmp);
        let mean = v.iter().sum::<f32>() / v.len().max(1) as f32;
        let p95 = v
            .get((v.len() * 95 / 100).min(v.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0);
        (mean, p95)
    };
    let (rotation_mean_deg, rotation_p95_deg) = stats(rot);
    let (position_mean_m, position_p95_m) = stats(pos);
    Errors {
        rotation_mean_deg,
        rotation_p95_deg,
        position_mean_m,
        position_p95_m,
    }
}

/// The motion a rig is written with: the original, after a T-pose frame where the spec asks
/// for one (the T-pose stands where the first frame does).
pub fn as_written(motion: &Motion, spec: &RigSpec) -> Motion {
    let mut m = motion.clone();
    if spec.tpose_first_frame {
        let mut t = Pose::standing();
        if let Some(first) = motion.poses.first() {
            t.root = first.root;
        }
        m.poses.insert(0, t);
    }
    m
}

/// The SMPL joints a family's rig carries.
pub fn carried(family: Family) -> Vec<Joint> {
    let names = family.names();
    Joint::ALL
        .into_iter()
        .filter(|j| names[j.index()].is_some())
        .collect()
}

/// The rigs the known-answer tests write: every family, each rest style, units, up axes,
/// extra roots, CMU's hip joints, twist joints and six channels among them.
pub fn known_answer_rigs() -> Vec<(&'static str, RigSpec)> {
    let base = RigSpec {
        family: Family::Mixamo,
        rest: RestStyle::TPose,
        units_per_metre: 100.0,
        up: UpAxis::Y,
        root_above_hips: false,
        six_channels: false,
        twist_joints: false,
        order: EulerRot::XYZ,
        tpose_first_frame: false,
    };
    let bandai = RigSpec {
        family: Family::BandaiNamco,
        rest: RestStyle::BonesAlongX,
        root_above_hips: true,
        six_channels: true,
        order: EulerRot::ZYX,
        ..base
    };
    vec![
        ("Mixamo, T-pose, cm, y-up, XYZ", base),
        (
            "CMU, T-pose, CMU units, y-up, ZYX, hip joints",
            RigSpec {
                family: Family::Cmu,
                units_per_metre: 1.0 / 0.056_444,
                order: EulerRot::ZYX,
                ..base
            },
        ),
        (
            "HumanIK/LAFAN1, T-pose, cm, y-up, twist joints",
            RigSpec {
                family: Family::HumanIk,
                twist_joints: true,
                order: EulerRot::ZYX,
                ..base
            },
        ),
        (
            "Bandai-Namco, bones along x, cm, root above hips, 6 channels",
            bandai,
        ),
        (
            "Blender .L/.R, A-pose, metres, z-up",
            RigSpec {
                family: Family::Blender,
                rest: RestStyle::APose,
                units_per_metre: 1.0,
                up: UpAxis::Z,
                ..base
            },
        ),
        (
            "Unreal, A-pose, cm, z-up, twist joints, YZX",
            RigSpec {
                family: Family::Unreal,
                rest: RestStyle::APose,
                up: UpAxis::Z,
                twist_joints: true,
                order: EulerRot::YZX,
                ..base
            },
        ),
        (
            "Bandai-Namco, bones along x, T-pose first frame",
            RigSpec {
                tpose_first_frame: true,
                ..bandai
            },
        ),
        (
            "Mixamo, bones along x, cm, z-up, ZXY",
            RigSpec {
                rest: RestStyle::BonesAlongX,
                up: UpAxis::Z,
                order: EulerRot::ZXY,
                ..base
            },
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::io::{LoadOptions, bvh};
    use crate::motion::{Fps, Metadata};
    use std::path::Path;

    /// A made-up dance: every joint swinging on its own slow sine, the body walking.
    fn swinging(frames: usize) -> Motion {
        let poses = (0..frames)
            .map(|f| {
                let t = f as f32 / 30.0;
                let mut p = Pose::standing();
                p.root = Vec3::new(0.3 * t, 0.1 * (t * 0.7).sin(), 0.9 + 0.03 * (4.0 * t).sin());
                for j in 1..JOINTS {
                    let k = j as f32;
                    let axis =
                        Vec3::new((k * 1.3).sin(), (k * 0.7).cos(), (k * 2.1).sin()).normalize();
                    let knee = matches!(j, 4 | 5) as u8 as f32;
                    let angle = 0.5 * (t * (0.5 + 0.1 * k) + k).sin()
                        + knee * (0.8 + 0.6 * (2.0 * t).sin());
                    p.rotations[j] = if knee > 0.0 {
                        Quat::from_rotation_x(angle.abs())
                    } else {
                        Quat::from_axis_angle(axis, angle)
                    };
                }
                p.rotations[0] = Quat::from_rotation_z(0.4 * t) * Y_UP_TO_Z_UP;
                p
            })
            .collect();
        Motion {
            fps: Fps::CONTRACT,
            poses,
            contacts: None,
            meta: Metadata::default(),
        }
    }

    #[test]
    fn euler_channels_compose_in_file_order() {
        let q =
            Quat::from_rotation_z(0.3) * Quat::from_rotation_x(-0.7) * Quat::from_rotation_y(1.1);
        let (a, b, c) = q.to_euler(EulerRot::ZXY);
        assert!((a - 0.3).abs() < 1e-5 && (b + 0.7).abs() < 1e-5 && (c - 1.1).abs() < 1e-5);
    }

    #[test]
    fn every_known_answer_rig_reads_back() {
        let m = swinging(240);
        for (name, spec) in known_answer_rigs() {
            let text = to_bvh(&m, &spec);
            let read = bvh::parse(&text, Path::new("rig.bvh"), &LoadOptions::default())
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let e = compare(&as_written(&m, &spec), &read, &carried(spec.family));
            let standing = spec.rest != RestStyle::BonesAlongX || spec.tpose_first_frame;
            let doc = to_gltf(&m, &spec);
            let read = crate::motion::io::gltf::parse(
                doc.as_bytes(),
                Path::new("rig.gltf"),
                &LoadOptions::default(),
            )
            .unwrap_or_else(|e| panic!("{name} as glTF: {e}"));
            let g = compare(&as_written(&m, &spec), &read, &carried(spec.family));
            eprintln!("{name} as glTF: {g:?}");
            assert!(g.position_mean_m < 0.01, "{name} as glTF: {g:?}");
            if standing {
                assert!(g.rotation_mean_deg < 1.0, "{name} as glTF: {g:?}");
            }
            eprintln!("{name}: {e:?}");
            assert!(e.position_mean_m < 0.01, "{name}: {e:?}");
            if standing {
                assert!(e.rotation_mean_deg < 1.0, "{name}: {e:?}");
            }
        }
    }
}
