//! The shipped OP3 against ROBOTIS's OP3 as MuJoCo models it (shared/data/robots/robotis_op3,
//! op3.xml): every joint maps onto an MJCF joint, its limits lie inside the model's range,
//! its axis and direction agree with the MJCF axis, and moving a joint in the anatomical +
//! direction moves the model's limbs the way the convention says (forward kinematics of the
//! MJCF body tree, joint angle = servo angle).

mod common;

use glam::{Quat, Vec3};
use pamd::robot::{self, JointFunction, Robot};
use pamd::units::Degrees;
use std::collections::HashMap;

#[derive(Debug)]
struct Body {
    parent: Option<usize>,
    pos: Vec3,
    quat: Quat,
    joint: Option<(String, Vec3)>,
    sites: Vec<(String, Vec3)>,
    /// Mass (kg) and centre of mass in the body frame.
    inertial: Option<(f32, Vec3)>,
}

#[derive(Debug)]
struct Model {
    bodies: Vec<Body>,
    /// Joint name -> allowed range of its position, radians (joint range, else ctrlrange).
    ranges: HashMap<String, (f32, f32)>,
}

fn vec3(s: &str) -> Vec3 {
    let v: Vec<f32> = s
        .split_whitespace()
        .map(|x| x.parse().expect("number"))
        .collect();
    Vec3::new(v[0], v[1], v[2])
}

fn pair(s: &str) -> (f32, f32) {
    let v: Vec<f32> = s
        .split_whitespace()
        .map(|x| x.parse().expect("number"))
        .collect();
    (v[0], v[1])
}

fn load_model(xml: &str) -> Model {
    let doc = roxmltree::Document::parse(xml).expect("op3.xml parses");
    let root = doc.root_element();
    let compiler = root
        .children()
        .find(|n| n.has_tag_name("compiler"))
        .expect("compiler");
    assert_eq!(compiler.attribute("angle"), Some("radian"));
    let default_ctrl = root
        .descendants()
        .find(|n| n.has_tag_name("default"))
        .and_then(|d| d.children().find(|n| n.has_tag_name("position")))
        .and_then(|p| p.attribute("ctrlrange"))
        .map(pair)
        .expect("default position ctrlrange");
    let world = root
        .children()
        .find(|n| n.has_tag_name("worldbody"))
        .expect("worldbody");
    let mut bodies = Vec::new();
    fn walk(node: roxmltree::Node<'_, '_>, parent: Option<usize>, out: &mut Vec<Body>) {
        for b in node.children().filter(|n| n.has_tag_name("body")) {
            assert!(b.attribute("euler").is_none() && b.attribute("axisangle").is_none());
            let quat = b
                .attribute("quat")
                .map(|q| {
                    let v: Vec<f32> = q
                        .split_whitespace()
                        .map(|x| x.parse().expect("q"))
                        .collect();
                    Quat::from_xyzw(v[1], v[2], v[3], v[0]).normalize()
                })
                .unwrap_or(Quat::IDENTITY);
            let joint = b.children().find(|n| n.has_tag_name("joint")).map(|j| {
                assert!(
                    j.attribute("pos").is_none(),
                    "joints sit at their body's origin"
                );
                (
                    j.attribute("name").expect("joint name").to_string(),
                    vec3(j.attribute("axis").unwrap_or("0 0 1")),
                )
            });
            let sites = b
                .children()
                .filter(|n| n.has_tag_name("site"))
                .map(|s| {
                    (
                        s.attribute("name").unwrap_or("").to_string(),
                        s.attribute("pos").map(vec3).unwrap_or(Vec3::ZERO),
                    )
                })
                .collect();
            let inertial = b.children().find(|n| n.has_tag_name("inertial")).map(|i| {
                (
                    i.attribute("mass")
                        .expect("inertial mass")
                        .parse()
                        .expect("mass"),
                    i.attribute("pos").map(vec3).unwrap_or(Vec3::ZERO),
                )
            });
            out.push(Body {
                parent,
                pos: b.attribute("pos").map(vec3).unwrap_or(Vec3::ZERO),
                quat,
                joint,
                sites,
                inertial,
            });
            let me = out.len() - 1;
            walk(b, Some(me), out);
        }
    }
    walk(world, None, &mut bodies);
    let mut ranges = HashMap::new();
    for j in root.descendants().filter(|n| n.has_tag_name("joint")) {
        if let Some(name) = j.attribute("name") {
            let r = j.attribute("range").map(pair).unwrap_or(default_ctrl);
            ranges.insert(name.to_string(), r);
        }
    }
    for a in root.descendants().filter(|n| n.has_tag_name("position")) {
        if let (Some(joint), Some(cr)) = (a.attribute("joint"), a.attribute("ctrlrange")) {
            let (lo, hi) = pair(cr);
            let r = ranges.get_mut(joint).expect("actuated joint");
            *r = (r.0.max(lo), r.1.min(hi));
        }
    }
    Model { bodies, ranges }
}

/// World pose of every body for MJCF joint positions `q` (radians; missing = 0).
fn forward(model: &Model, q: &HashMap<String, f32>) -> Vec<(Vec3, Quat)> {
    let mut poses: Vec<(Vec3, Quat)> = Vec::with_capacity(model.bodies.len());
    for b in &model.bodies {
        let (pp, pr) = b
            .parent
            .map(|i| poses[i])
            .unwrap_or((Vec3::ZERO, Quat::IDENTITY));
        let mut r = pr * b.quat;
        if let Some((name, axis)) = &b.joint {
            let angle = q.get(name).copied().unwrap_or(0.0);
            r *= Quat::from_axis_angle(axis.normalize(), angle);
        }
        poses.push((pp + pr * b.pos, r));
    }
    poses
}

struct Op3 {
    model: Model,
    robot: Robot,
}

impl Op3 {
    fn load() -> Option<Op3> {
        let path = common::shared_data("data/robots/robotis_op3/op3.xml", "robot_op3_mjcf")?;
        let xml = std::fs::read_to_string(path).expect("read op3.xml");
        Some(Op3 {
            model: load_model(&xml),
            robot: robot::load("op3").expect("shipped op3"),
        })
    }

    /// MJCF positions for joint angles `pose` (degrees, joint frame; others at 0).
    fn mjcf(&self, pose: &[(JointFunction, f32)]) -> HashMap<String, f32> {
        self.robot
            .joints
            .iter()
            .map(|j| {
                let deg = pose
                    .iter()
                    .find(|(f, _)| *f == j.function)
                    .map(|p| p.1)
                    .unwrap_or(0.0);
                (
                    j.name.clone(),
                    j.joint_to_servo(Degrees(deg)).to_radians().0,
                )
            })
            .collect()
    }

    fn site(&self, pose: &[(JointFunction, f32)], site: &str) -> Vec3 {
        let poses = forward(&self.model, &self.mjcf(pose));
        for (b, (p, r)) in self.model.bodies.iter().zip(&poses) {
            if let Some((_, local)) = b.sites.iter().find(|(n, _)| n == site) {
                return *p + *r * *local;
            }
        }
        panic!("no site {site}");
    }

    /// World position of `local` in the body driven by MJCF joint `joint`, and its rotation.
    fn frame(&self, pose: &[(JointFunction, f32)], joint: &str) -> (Vec3, Quat) {
        let poses = forward(&self.model, &self.mjcf(pose));
        let i = self
            .model
            .bodies
            .iter()
            .position(|b| b.joint.as_ref().is_some_and(|(n, _)| n == joint))
            .expect("joint body");
        poses[i]
    }
}

use JointFunction as F;

/// The MJCF model's centre of mass for `pose`, in pamd's pelvis frame (the midpoint of the
/// hip pitch axes, axes of the torso), and its total mass.
fn mjcf_centre_of_mass(op3: &Op3, pose: &[(JointFunction, f32)]) -> (Vec3, f32) {
    let poses = forward(&op3.model, &op3.mjcf(pose));
    let (mut sum, mut mass) = (Vec3::ZERO, 0.0);
    for (b, (p, r)) in op3.model.bodies.iter().zip(&poses) {
        if let Some((m, at)) = b.inertial {
            sum += m * (*p + *r * at);
            mass += m;
        }
    }
    let hips = 0.5 * (op3.frame(pose, "l_hip_pitch").0 + op3.frame(pose, "r_hip_pitch").0);
    (sum / mass - hips, mass)
}

/// The robot file's `[mass]` table carries op3.xml's masses: the same total, and the same
/// centre of mass (within 5 mm) standing, with the arms raised and with a leg bent and
/// swung out, as pamd's own kinematics place the segments.
#[test]
fn the_mass_table_agrees_with_the_mjcf() {
    let Some(op3) = Op3::load() else { return };
    let masses = op3.robot.masses.expect("op3.toml has [mass]");
    let poses: [&[(JointFunction, f32)]; 4] = [
        &[],
        &[
            (F::LShoulderPitch, 90.0),
            (F::RShoulderRoll, 80.0),
            (F::RElbow, 60.0),
        ],
        &[
            (F::LHipPitch, 40.0),
            (F::LKnee, 70.0),
            (F::LAnklePitch, 30.0),
        ],
        &[
            (F::LHipRoll, 15.0),
            (F::RHipRoll, -10.0),
            (F::RHipYaw, 20.0),
        ],
    ];
    for pose in poses {
        let (want, total) = mjcf_centre_of_mass(&op3, pose);
        assert!(
            (masses.total_kg() - total).abs() < 2e-3,
            "{} vs {total} kg",
            masses.total_kg()
        );
        let mut angles = pamd::retarget::angles::BodyAngles::default();
        for (f, deg) in pose {
            angles.set(*f, deg.to_radians());
        }
        let got = pamd::retarget::balance::centre_of_mass(&op3.robot, &masses, &angles);
        assert!(
            (got - want).length() < 0.005,
            "{pose:?}: pamd {got}, MJCF {want}"
        );
    }
}

#[test]
fn every_joint_is_an_mjcf_joint_within_its_range() {
    let Some(op3) = Op3::load() else { return };
    assert_eq!(op3.model.ranges.len(), 20);
    for j in &op3.robot.joints {
        let (lo, hi) = *op3
            .model
            .ranges
            .get(&j.name)
            .unwrap_or_else(|| panic!("{} is not an MJCF joint", j.name));
        for limit in [j.min, j.max, j.rest, j.safe] {
            let servo = j.joint_to_servo(limit).to_radians().0;
            assert!(
                (lo..=hi).contains(&servo),
                "{}: {limit} is {servo} rad in the MJCF, outside [{lo}, {hi}]",
                j.name
            );
        }
    }
}

#[test]
fn axes_and_directions_agree_with_the_mjcf() {
    let Some(op3) = Op3::load() else { return };
    let zero = forward(&op3.model, &op3.mjcf(&[]));
    for j in &op3.robot.joints {
        let (i, body) = op3
            .model
            .bodies
            .iter()
            .enumerate()
            .find(|(_, b)| b.joint.as_ref().is_some_and(|(n, _)| *n == j.name))
            .expect("joint body");
        let (_, axis) = body.joint.as_ref().expect("joint");
        // The joint turns about its axis in its own (rotated) body frame.
        let world_axis = zero[i].1 * axis.normalize();
        let expected = world_axis * j.direction;
        assert!(
            (j.axis - expected).length() < 1e-4,
            "{}: file axis {:?}, MJCF gives {:?} at the zero pose",
            j.name,
            j.axis,
            expected
        );
    }
}

#[test]
fn zero_pose_hangs_the_arms_down() {
    let Some(op3) = Op3::load() else { return };
    for side in ["L", "R"] {
        let shoulder = op3
            .frame(&[], &format!("{}_sho_roll", side.to_lowercase()))
            .0;
        let elbow = op3.site(&[], &format!("BODY_25:{side}Elbow"));
        let wrist = op3.site(&[], &format!("BODY_25:{side}Wrist"));
        assert!(
            shoulder.z > elbow.z + 0.08 && elbow.z > wrist.z + 0.12,
            "{side}"
        );
        assert!(
            (wrist.y - shoulder.y).abs() < 1e-3,
            "{side} arm not vertical"
        );
        assert!(
            (wrist.x - elbow.x).abs() < 1e-3,
            "{side} forearm not vertical"
        );
    }
}

#[test]
fn positive_angles_move_the_model_anatomically() {
    let Some(op3) = Op3::load() else { return };
    let zero = |site: &str| op3.site(&[], site);
    for (side, sign) in [("L", 1.0f32), ("R", -1.0f32)] {
        let s = |f: &str| format!("BODY_25:{side}{f}");
        let pick = |l: F, r: F| if side == "L" { l } else { r };

        let knee_bent = op3.site(&[(pick(F::LKnee, F::RKnee), 30.0)], &s("Ankle"));
        assert!(
            knee_bent.x < zero(&s("Ankle")).x - 0.03,
            "{side} knee flexion moves the ankle back"
        );

        let hip_flexed = op3.site(&[(pick(F::LHipPitch, F::RHipPitch), 30.0)], &s("Knee"));
        assert!(
            hip_flexed.x > zero(&s("Knee")).x + 0.03,
            "{side} hip flexion moves the knee forward"
        );

        let abducted = op3.site(&[(pick(F::LHipRoll, F::RHipRoll), 20.0)], &s("Ankle"));
        assert!(
            (abducted.y - zero(&s("Ankle")).y) * sign > 0.03,
            "{side} hip abduction"
        );

        let arm_forward = op3.site(
            &[(pick(F::LShoulderPitch, F::RShoulderPitch), 30.0)],
            &s("Wrist"),
        );
        assert!(
            arm_forward.x > zero(&s("Wrist")).x + 0.05,
            "{side} shoulder flexion"
        );

        let arm_out = op3.site(
            &[(pick(F::LShoulderRoll, F::RShoulderRoll), 30.0)],
            &s("Wrist"),
        );
        assert!(
            (arm_out.y - zero(&s("Wrist")).y) * sign > 0.05,
            "{side} shoulder abduction"
        );

        let elbow_bent = op3.site(&[(pick(F::LElbow, F::RElbow), 30.0)], &s("Wrist"));
        assert!(
            elbow_bent.y.abs() < zero(&s("Wrist")).y.abs() - 0.03,
            "{side} OP3 elbow flexion bends the forearm towards the midline"
        );

        let foot = |pose: &[(F, f32)]| {
            let joint = format!("{}_ank_roll", side.to_lowercase());
            op3.frame(pose, &joint)
        };
        let toe = Vec3::new(0.08, 0.0, 0.0);
        let (p0, r0) = foot(&[]);
        let (p, r) = foot(&[(pick(F::LHipYaw, F::RHipYaw), 20.0)]);
        assert!(
            ((p + r * toe).y - (p0 + r0 * toe).y) * sign > 0.01,
            "{side} hip yaw turns the toes out"
        );
        let (p, r) = foot(&[(pick(F::LAnklePitch, F::RAnklePitch), 20.0)]);
        assert!(
            (p + r * toe).z > (p0 + r0 * toe).z + 0.01,
            "{side} dorsiflexion raises the toes"
        );
        let (_, r) = foot(&[(pick(F::LAnkleRoll, F::RAnkleRoll), 15.0)]);
        assert!(
            (r * Vec3::NEG_Z).y * sign > 0.2,
            "{side} ankle roll tilts the sole outward"
        );
    }

    let eye = op3.site(&[(F::HeadPan, 20.0)], "BODY_25:LEye");
    assert!(
        eye.y > zero("BODY_25:LEye").y + 0.005,
        "head pan + looks left"
    );
    let (_, pan) = op3.frame(&[(F::HeadPan, 20.0)], "head_pan");
    assert!((pan * Vec3::X).y > 0.3, "head pan + looks left");
    let (_, tilt) = op3.frame(&[(F::HeadTilt, 20.0)], "head_tilt");
    assert!((tilt * Vec3::X).z < -0.3, "head tilt + looks down");
}

#[test]
fn rest_pose_is_the_vendor_crouch_with_feet_level() {
    let Some(op3) = Op3::load() else { return };
    let rest: Vec<(F, f32)> = op3
        .robot
        .joints
        .iter()
        .map(|j| (j.function, j.rest.0))
        .collect();
    for side in ["l", "r"] {
        let (_, r) = op3.frame(&rest, &format!("{side}_ank_roll"));
        // Hip 70°, knee 140°, ankle 70°: the sole stays parallel to the torso's base.
        assert!(
            (r * Vec3::Z).z > 0.999,
            "{side} foot not level in the rest pose"
        );
    }
    let safe: Vec<(F, f32)> = op3
        .robot
        .joints
        .iter()
        .map(|j| (j.function, j.safe.0))
        .collect();
    for side in ["l", "r"] {
        let (_, r) = op3.frame(&safe, &format!("{side}_ank_roll"));
        assert!(
            (r * Vec3::Z).z > 0.999,
            "{side} foot not level in the safe pose"
        );
    }
}
