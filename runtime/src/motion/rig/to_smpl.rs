//! Retargeting a source skeleton's motion onto SMPL, whatever its rest pose.
//!
//! Each SMPL bone takes the direction of its counterpart in the source, frame by frame,
//! from the source's own forward kinematics: a joint with one bone to follow (a knee, an
//! elbow) turns the source's rotation through a fixed calibration and then swings onto the
//! source bone's direction, so its twist is the source's; the pelvis and the chest, where
//! bones branch, take their whole frame from where the branches end (hips and spine, neck
//! and collars). The root's height is scaled by leg length.
//!
//! The calibration is the rotation from the source joint's frame to SMPL's at the rest pose.
//! Where the file's rest pose (all channels zero) stands like a person (T-pose, A-pose, any
//! facing), it is read from there. Where it does not (bones laid along their joints' own
//! axes, as Maya rigs export), each bone's roll about itself is fitted to the motion: hips
//! and shoulders so that knees and elbows bend as hinges, the rest to the least rotation.

use glam::{Mat3, Quat, Vec3};
use serde::{Deserialize, Serialize};

use super::mapping::SmplMapping;
use super::skeleton::{Rig, RigGlobals, RigPose};
use crate::motion::pose::Pose;
use crate::motion::skeleton::{JOINTS, Joint, OFFSETS, Y_UP_TO_Z_UP};

/// The source world's up axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// +y up (BVH's usual world).
    Y,
    /// +z up.
    Z,
}

/// What the source's rest pose turned out to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestPose {
    /// Standing, arms out within 20° of level.
    TPose,
    /// Standing, arms lowered (an A-pose, or arms at the sides).
    APose,
    /// Not a standing pose, but the motion's first frame is a T-pose (as many exporters
    /// write one): calibrated from that frame.
    FirstFrameTPose,
    /// Not a standing pose: bone rolls were fitted to the motion.
    NotStanding,
}

impl RestPose {
    /// How `motion info` says it.
    pub fn describe(self) -> &'static str {
        match self {
            RestPose::TPose => "T-pose (calibrated from it)",
            RestPose::APose => "standing, arms lowered (A-pose; calibrated from it)",
            RestPose::FirstFrameTPose => {
                "not a standing pose (bones along their own axes?); calibrated from the first \
                 frame, a T-pose"
            }
            RestPose::NotStanding => {
                "not a standing pose (bones along their own axes?); bone rolls fitted to the \
                 motion: knees and elbows as hinges"
            }
        }
    }
}

/// How one SMPL joint's global rotation is found.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Plan {
    /// No source joint: the joint turns with its parent.
    Follow,
    /// A branching joint (pelvis, chest): its frame from where its up branch and its two
    /// side branches start (points that move with it), through a calibration; `torso` is a
    /// point further up (neck, head) that sets which way is up at the rest pose.
    Branches {
        src: usize,
        up: (usize, Vec3),
        left: (usize, Vec3),
        right: (usize, Vec3),
        torso: (usize, Vec3),
        calib: Quat,
    },
    /// One bone: the source's rotation, calibrated, swung onto the bone's direction.
    Bone {
        src: usize,
        end: Option<(usize, Vec3)>,
        calib: Quat,
    },
}

/// The SMPL child a chain continues through; branching joints (pelvis, chest) and leaves
/// have none.
pub(super) fn primary_child(j: Joint) -> Option<Joint> {
    use Joint::*;
    Some(match j {
        Spine1 => Spine2,
        Spine2 => Spine3,
        Neck => Head,
        LCollar => LShoulder,
        RCollar => RShoulder,
        LShoulder => LElbow,
        RShoulder => RElbow,
        LElbow => LWrist,
        RElbow => RWrist,
        LWrist => LHand,
        RWrist => RHand,
        LHip => LKnee,
        RHip => RKnee,
        LKnee => LAnkle,
        RKnee => RAnkle,
        LAnkle => LFoot,
        RAnkle => RFoot,
        _ => return None,
    })
}

/// From SMPL joint `from` (inclusive) down its chain (and on from the chest to the neck),
/// every joint with a source joint: the SMPL joint, its source joint, and the SMPL rest
/// vector to it from `from`'s parent, in the parent's frame (joints between without a
/// source turn with their parents, so their offsets add up).
fn chain(mapping: &SmplMapping, from: Joint) -> impl Iterator<Item = (Joint, usize, Vec3)> + '_ {
    let mut v = Vec3::ZERO;
    std::iter::successors(Some(from), |&j| {
        primary_child(j).or((j == Joint::Spine3).then_some(Joint::Neck))
    })
    .filter_map(move |j| {
        v += OFFSETS[j.index()];
        mapping.source[j.index()].map(|s| (j, s, v))
    })
}

/// The first joint with a source joint along `from`'s chain, and the SMPL rest vector to it.
fn chain_end(mapping: &SmplMapping, from: Joint) -> Option<(usize, Vec3)> {
    chain(mapping, from).next().map(|(_, s, v)| (s, v))
}

fn arc(from: Vec3, to: Vec3) -> Quat {
    match (from.try_normalize(), to.try_normalize()) {
        (Some(a), Some(b)) => Quat::from_rotation_arc(a, b),
        _ => Quat::IDENTITY,
    }
}

/// The orthonormal frame whose first axis is `lateral` and second `up` made orthogonal to it.
fn frame(up: Vec3, lateral: Vec3) -> Quat {
    let e1 = lateral.try_normalize().unwrap_or(Vec3::X);
    let e2 = (up - up.dot(e1) * e1).try_normalize().unwrap_or(Vec3::Y);
    Quat::from_mat3(&Mat3::from_cols(e1, e2, e1.cross(e2))).normalize()
}

/// A branching joint's SMPL global rotation at the rest pose, from where its torso point
/// and side branches lie: which way is up and which way it faces.
fn torso_frame(plan: &Plan, rest: &RigGlobals) -> Option<Quat> {
    match *plan {
        Plan::Branches {
            src,
            left,
            right,
            torso,
            ..
        } => {
            let lateral = rest.positions[left.0] - rest.positions[right.0];
            let src_frame = frame(rest.positions[torso.0] - rest.positions[src], lateral);
            Some(src_frame * frame(torso.1, left.1 - right.1).inverse())
        }
        _ => None,
    }
}

/// A source skeleton calibrated against SMPL: turns its frames into SMPL poses.
#[derive(Debug, Clone)]
pub struct RigRetarget {
    plans: [Plan; JOINTS],
    /// SMPL metres per source unit, from the legs' lengths.
    pub scale: f32,
    /// The source's hip-to-ankle length, its own units.
    pub source_leg: f32,
    /// The source world's up axis.
    pub up: UpAxis,
    /// What the rest pose was.
    pub rest: RestPose,
    world: Quat,
    hinges: [Option<Hinge>; JOINTS],
}

/// Frames the roll fit looks at, at most.
const FIT_FRAMES: usize = 240;

impl RigRetarget {
    /// Calibrate a mapped rig; `frames` (its motion) is used to find the up axis where
    /// `up` is not given and to fit bone rolls where the rest pose does not stand.
    pub fn new(rig: &Rig, mapping: &SmplMapping, frames: &[RigPose], up: Option<UpAxis>) -> Self {
        let src = |j: Joint| mapping.source[j.index()];
        let leg = |hip: Joint, ankle: Joint| match (src(hip), src(ankle)) {
            (Some(h), Some(a)) => rig.path_length(a, h),
            _ => 0.0,
        };
        let smpl_leg = 0.5
            * (OFFSETS[Joint::LKnee.index()].length()
                + OFFSETS[Joint::LAnkle.index()].length()
                + OFFSETS[Joint::RKnee.index()].length()
                + OFFSETS[Joint::RAnkle.index()].length());
        let source_leg = 0.5 * (leg(Joint::LHip, Joint::LAnkle) + leg(Joint::RHip, Joint::RAnkle));
        let scale = if source_leg > 0.0 {
            smpl_leg / source_leg
        } else {
            1.0
        };

        let mut plans = [Plan::Follow; JOINTS];
        for j in Joint::ALL {
            let Some(s) = src(j) else { continue };
            plans[j.index()] = match j {
                Joint::Pelvis | Joint::Spine3 => {
                    let (up_child, l, r, top) = if j == Joint::Pelvis {
                        (Joint::Spine1, Joint::LHip, Joint::RHip, Joint::Neck)
                    } else {
                        (Joint::Neck, Joint::LCollar, Joint::RCollar, Joint::Head)
                    };
                    let up = chain_end(mapping, up_child);
                    // The torso point: `top` if the rig has it, else the chain's last joint.
                    let torso = chain(mapping, up_child)
                        .find(|(k, ..)| *k == top)
                        .or_else(|| chain(mapping, up_child).last())
                        .map(|(_, s, v)| (s, v));
                    match (up, chain_end(mapping, l), chain_end(mapping, r), torso) {
                        (Some(up), Some(left), Some(right), Some(torso)) => Plan::Branches {
                            src: s,
                            up,
                            left,
                            right,
                            torso,
                            calib: Quat::IDENTITY,
                        },
                        _ => Plan::Bone {
                            src: s,
                            end: None,
                            calib: Quat::IDENTITY,
                        },
                    }
                }
                _ => Plan::Bone {
                    src: s,
                    end: primary_child(j).and_then(|c| chain_end(mapping, c)),
                    calib: Quat::IDENTITY,
                },
            };
        }

        // Frames for the up axis and the roll fit.
        let step = frames.len().div_ceil(FIT_FRAMES).max(1);
        let sample: Vec<RigGlobals> = frames
            .iter()
            .step_by(step)
            .map(|f| rig.forward(f))
            .collect();
        let up = up.unwrap_or_else(|| Self::find_up(mapping, &sample));
        let world = match up {
            UpAxis::Y => Y_UP_TO_Z_UP,
            UpAxis::Z => Quat::IDENTITY,
        };

        let mut hinges = [None; JOINTS];
        // Knees bend backward about SMPL's x axis, elbows forward about its y axis.
        for (upper, mid, low, axis, bend) in [
            (
                Joint::LHip,
                Joint::LKnee,
                Joint::LAnkle,
                Vec3::X,
                Vec3::NEG_Z,
            ),
            (
                Joint::RHip,
                Joint::RKnee,
                Joint::RAnkle,
                Vec3::X,
                Vec3::NEG_Z,
            ),
            (
                Joint::LShoulder,
                Joint::LElbow,
                Joint::LWrist,
                Vec3::Y,
                Vec3::Z,
            ),
            (
                Joint::RShoulder,
                Joint::RElbow,
                Joint::RWrist,
                Vec3::Y,
                Vec3::Z,
            ),
        ] {
            if let (Some(c), Some(a)) = (src(mid), src(low)) {
                let lower = OFFSETS[low.index()].normalize();
                hinges[upper.index()] = Some(Hinge {
                    mid: c,
                    low: a,
                    axis,
                    on_cone: axis.dot(lower),
                    rest: lower,
                    bend,
                });
            }
        }
        let rest = rig.forward(&rig.rest());
        let mut me = Self {
            plans,
            scale,
            source_leg,
            up,
            rest: RestPose::TPose,
            world,
            hinges,
        };
        // Calibrate from the rest pose where it stands, else from a first frame that is a
        // T-pose; otherwise fit rolls to the motion.
        me.rest = me.classify(&rest);
        if me.rest == RestPose::NotStanding
            && let Some(first) = frames
                .first()
                .map(|f| rig.forward(f))
                .filter(|f| me.classify(f) == RestPose::TPose)
        {
            me.rest = RestPose::FirstFrameTPose;
            me.calibrate(&first, &[], true);
            return me;
        }
        let standing = me.rest != RestPose::NotStanding;
        me.calibrate(&rest, if standing { &[] } else { &sample }, standing);
        me
    }

    fn find_up(mapping: &SmplMapping, sample: &[RigGlobals]) -> UpAxis {
        let (Some(head), Some(la), Some(ra)) = (
            mapping.source[Joint::Head.index()],
            mapping.source[Joint::LAnkle.index()],
            mapping.source[Joint::RAnkle.index()],
        ) else {
            return UpAxis::Y;
        };
        let mut votes = 0i64;
        for g in sample {
            let d = g.positions[head] - 0.5 * (g.positions[la] + g.positions[ra]);
            votes += if d.z > d.y { 1 } else { -1 };
        }
        if votes > 0 { UpAxis::Z } else { UpAxis::Y }
    }

    /// Set every calibration from the rest pose, in SMPL order; with `sample` frames, fit
    /// each bone's roll about itself to the motion.
    fn calibrate(&mut self, rest: &RigGlobals, sample: &[RigGlobals], standing: bool) {
        let mut rest_g = [Quat::IDENTITY; JOINTS];
        let mut g: Vec<[Quat; JOINTS]> = vec![[Quat::IDENTITY; JOINTS]; sample.len()];
        for j in Joint::ALL {
            let parent_ref = j.parent().map_or(Quat::IDENTITY, |p| rest_g[p.index()]);
            if let Plan::Branches {
                src,
                up,
                left,
                right,
                torso,
                ..
            } = self.plans[j.index()]
            {
                let g_ref = torso_frame(&self.plans[j.index()], rest).filter(|_| standing);
                let k = match g_ref {
                    Some(g_ref) => {
                        let at = rest.positions[src];
                        frame(
                            rest.positions[up.0] - at,
                            rest.positions[left.0] - rest.positions[right.0],
                        )
                        .inverse()
                            * g_ref
                    }
                    None => frame(up.1, left.1 - right.1).inverse(),
                };
                self.plans[j.index()] = Plan::Branches {
                    src,
                    up,
                    left,
                    right,
                    torso,
                    calib: k,
                };
            }
            if let Plan::Bone { src, end, .. } = self.plans[j.index()] {
                // The SMPL joint's rest global, and the calibration that turns the source
                // joint's rest rotation into it.
                let g_ref = match end {
                    Some((e, v)) => {
                        arc(parent_ref * v, rest.positions[e] - rest.positions[src]) * parent_ref
                    }
                    None => parent_ref,
                };
                let to_source = rest.rotations[src].inverse();
                let base = to_source * g_ref;
                let plan = with_calib(self.plans[j.index()], base);
                self.plans[j.index()] = plan;
                if let (false, Some((e, _))) = (sample.is_empty(), end) {
                    let axis = (rest.positions[e] - rest.positions[src])
                        .try_normalize()
                        .unwrap_or(Vec3::X);
                    let roll = |phi: f32| {
                        with_calib(plan, to_source * Quat::from_axis_angle(axis, phi) * g_ref)
                    };
                    let phi = self.hinges[j.index()]
                        .and_then(|h| fit_angle(&|phi| hinge_cost(&roll(phi), h, sample, &g, j)))
                        .or_else(|| fit_angle(&|phi| least_rotation(&roll(phi), sample, &g, j)));
                    if let Some(phi) = phi {
                        self.plans[j.index()] = roll(phi);
                    }
                }
            }
            rest_g[j.index()] = solve(&self.plans[j.index()], rest, &rest_g, j);
            for (f, gs) in sample.iter().zip(g.iter_mut()) {
                gs[j.index()] = solve(&self.plans[j.index()], f, gs, j);
            }
        }
    }

    /// Whether the rest pose stands like a person: each bone, seen from the pelvis, within
    /// 45° of SMPL's T-pose (legs), 65° (spine and neck) or 110° (arms, which an A-pose or
    /// arms at the sides lower).
    fn classify(&self, rest: &RigGlobals) -> RestPose {
        let Some(pelvis) = torso_frame(&self.plans[0], rest) else {
            return RestPose::NotStanding;
        };
        let off = |j: Joint| match self.plans[j.index()] {
            Plan::Bone {
                src,
                end: Some((e, v)),
                ..
            } => {
                let d = pelvis.inverse() * (rest.positions[e] - rest.positions[src]);
                d.try_normalize()
                    .map_or(180.0, |d| d.angle_between(v).to_degrees())
            }
            _ => 0.0,
        };
        use Joint::*;
        let limits: [(&[Joint], f32); 3] = [
            (&[LHip, RHip, LKnee, RKnee], 45.0),
            (&[Spine1, Spine2, Neck], 65.0),
            (&[LShoulder, RShoulder, LElbow, RElbow], 110.0),
        ];
        if limits
            .iter()
            .any(|(joints, max)| joints.iter().any(|&j| off(j) > *max))
        {
            return RestPose::NotStanding;
        }
        if off(LShoulder).max(off(RShoulder)) > 20.0 {
            RestPose::APose
        } else {
            RestPose::TPose
        }
    }

    /// Every SMPL joint's global rotation (SMPL body frame to the source world).
    fn globals(&self, f: &RigGlobals) -> [Quat; JOINTS] {
        let mut g = [Quat::IDENTITY; JOINTS];
        for j in Joint::ALL {
            g[j.index()] = solve(&self.plans[j.index()], f, &g, j);
        }
        g
    }

    /// The rotation from the source's world to the project's z-up world.
    pub fn world(&self) -> Quat {
        self.world
    }

    /// The SMPL pose of one source frame, in the z-up world.
    pub fn pose(&self, rig_globals: &RigGlobals) -> Pose {
        let g = self.globals(rig_globals);
        let mut rotations = [Quat::IDENTITY; JOINTS];
        rotations[0] = (self.world * g[0]).normalize();
        for j in &Joint::ALL[1..] {
            let p = j.parent().map_or(Quat::IDENTITY, |p| g[p.index()]);
            rotations[j.index()] = (p.inverse() * g[j.index()]).normalize();
        }
        let root = match self.plans[0] {
            Plan::Branches { src, .. } | Plan::Bone { src, .. } => rig_globals.positions[src],
            Plan::Follow => Vec3::ZERO,
        };
        Pose {
            root: self.world * (root * self.scale),
            rotations,
        }
    }
}

fn src_of(plan: &Plan) -> usize {
    match plan {
        Plan::Branches { src, .. } | Plan::Bone { src, .. } => *src,
        Plan::Follow => 0,
    }
}

fn with_calib(plan: Plan, calib: Quat) -> Plan {
    match plan {
        Plan::Bone { src, end, .. } => Plan::Bone { src, end, calib },
        other => other,
    }
}

/// A hip's or a shoulder's hinge, in the upper joint's SMPL frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Hinge {
    /// Source joint of the knee (elbow).
    mid: usize,
    /// Source joint of the ankle (wrist).
    low: usize,
    /// The axis the knee (elbow) turns about.
    axis: Vec3,
    /// What that axis makes with the lower bone's direction, whatever the bend.
    on_cone: f32,
    /// The lower bone's direction unbent.
    rest: Vec3,
    /// Which way bending moves it: back for a knee, forward for an elbow.
    bend: Vec3,
}

/// How far the lower bone strays from the cone a hinge about SMPL's axis keeps it on, or
/// bends the wrong way, as this plan puts it in the upper joint's frame, over the frames
/// where the limb bends over 15°.
fn hinge_cost(plan: &Plan, h: Hinge, sample: &[RigGlobals], g: &[[Quat; JOINTS]], j: Joint) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (f, gs) in sample.iter().zip(g) {
        let upper = f.positions[h.mid] - f.positions[src_of(plan)];
        let lower = f.positions[h.low] - f.positions[h.mid];
        let (Some(u), Some(l)) = (upper.try_normalize(), lower.try_normalize()) else {
            continue;
        };
        if u.angle_between(l) < 15f32.to_radians() {
            continue;
        }
        let local = solve(plan, f, gs, j).inverse() * l;
        // Off the hinge's cone, or bent the wrong way (a roll half a turn off keeps the cone).
        let wrong_way = (-(local - h.rest).dot(h.bend)).max(0.0);
        sum += f64::from(h.axis.dot(local) - h.on_cone).powi(2) + f64::from(wrong_way).powi(2);
        n += 1;
    }
    if n < 5 { f64::INFINITY } else { sum / n as f64 }
}

/// Mean squared angle of the joint's SMPL local rotation over the frames.
fn least_rotation(plan: &Plan, sample: &[RigGlobals], g: &[[Quat; JOINTS]], j: Joint) -> f64 {
    let mut sum = 0.0;
    for (f, gs) in sample.iter().zip(g) {
        let parent = j.parent().map_or(Quat::IDENTITY, |p| gs[p.index()]);
        let local = parent.inverse() * solve(plan, f, gs, j);
        sum += f64::from(local.angle_between(Quat::IDENTITY)).powi(2);
    }
    sum / sample.len().max(1) as f64
}

/// One joint's global rotation in one frame, its parents' already in `g`.
fn solve(plan: &Plan, f: &RigGlobals, g: &[Quat; JOINTS], j: Joint) -> Quat {
    let parent = j.parent().map_or(Quat::IDENTITY, |p| g[p.index()]);
    match *plan {
        Plan::Follow => parent,
        Plan::Branches {
            src,
            up,
            left,
            right,
            calib,
            ..
        } => {
            let at = f.positions[src];
            frame(
                f.positions[up.0] - at,
                f.positions[left.0] - f.positions[right.0],
            ) * calib
        }
        Plan::Bone { src, end, calib } => {
            let turned = f.rotations[src] * calib;
            match end {
                Some((e, v)) => arc(turned * v, f.positions[e] - f.positions[src]) * turned,
                None => turned,
            }
        }
    }
}

/// The angle in [-π, π) that minimises `cost`: a grid of 5° steps, then golden section.
fn fit_angle(cost: &dyn Fn(f32) -> f64) -> Option<f32> {
    use std::f32::consts::PI;
    let step = 5f32.to_radians();
    let (mut best, mut best_c) = (0.0, f64::INFINITY);
    for i in 0..72 {
        let a = -PI + i as f32 * step;
        let c = cost(a);
        if c < best_c {
            (best, best_c) = (a, c);
        }
    }
    if !best_c.is_finite() {
        return None;
    }
    let (mut lo, mut hi) = (best - step, best + step);
    let r = 0.618_034f32;
    for _ in 0..24 {
        let (a, b) = (hi - r * (hi - lo), lo + r * (hi - lo));
        if cost(a) < cost(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    Some(0.5 * (lo + hi))
}
