//! Which source joint plays which SMPL joint: found from the names ([`super::names`]) and
//! the tree, checked for order (a knee below its hip), overridden by a skeleton map.
//!
//! The spine is found from the tree, not the names: SMPL's `spine3` is where the arms
//! branch off, `spine1` the first joint above the hips, `spine2` one between them.

use super::map_file::SkeletonMap;
use super::names::{Part, ReadName, Side, part_of, read_name, settle};
use super::skeleton::Rig;
use crate::motion::skeleton::{JOINTS, Joint};

/// A skeleton that cannot be mapped onto SMPL, with the line of the joint at fault.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct MappingError {
    /// The map file the line is in; `None` for the motion file.
    pub map_file: Option<std::path::PathBuf>,
    /// The 1-based line.
    pub line: usize,
    /// What is wrong.
    pub reason: String,
}

/// The source joint of each SMPL joint; `None` where the rig has none (the joint then
/// follows its parent).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SmplMapping {
    /// Source joint index per SMPL joint.
    pub source: [Option<usize>; JOINTS],
}

/// The SMPL joint each sided part plays, left then right.
const SIDED: [(Part, Joint, Joint); 9] = [
    (Part::UpperLeg, Joint::LHip, Joint::RHip),
    (Part::LowerLeg, Joint::LKnee, Joint::RKnee),
    (Part::Ankle, Joint::LAnkle, Joint::RAnkle),
    (Part::Toe, Joint::LFoot, Joint::RFoot),
    (Part::Collar, Joint::LCollar, Joint::RCollar),
    (Part::UpperArm, Joint::LShoulder, Joint::RShoulder),
    (Part::ForeArm, Joint::LElbow, Joint::RElbow),
    (Part::Wrist, Joint::LWrist, Joint::RWrist),
    (Part::HandEnd, Joint::LHand, Joint::RHand),
];

/// The joints a dance needs: without them there is no body to retarget.
const REQUIRED: [Joint; 15] = [
    Joint::Pelvis,
    Joint::LHip,
    Joint::RHip,
    Joint::LKnee,
    Joint::RKnee,
    Joint::LAnkle,
    Joint::RAnkle,
    Joint::LShoulder,
    Joint::RShoulder,
    Joint::LElbow,
    Joint::RElbow,
    Joint::LWrist,
    Joint::RWrist,
    Joint::Spine3,
    Joint::Head,
];

/// How a user would name each SMPL joint in common rigs, for error messages.
fn examples(j: Joint) -> &'static str {
    match j {
        Joint::Pelvis => "Hips, pelvis",
        Joint::LHip | Joint::RHip => "LeftUpLeg, UpperLeg_L, thigh.L, l_hip",
        Joint::LKnee | Joint::RKnee => "LeftLeg, LowerLeg_L, shin.L, calf_l, l_knee",
        Joint::LAnkle | Joint::RAnkle => "LeftFoot, Foot_L, foot.L, l_ankle",
        Joint::LShoulder | Joint::RShoulder => "LeftArm, UpperArm_L, upper_arm.L, l_shoulder",
        Joint::LElbow | Joint::RElbow => "LeftForeArm, LowerArm_L, forearm.L, l_elbow",
        Joint::LWrist | Joint::RWrist => "LeftHand, Hand_L, hand.L, l_wrist",
        Joint::Head => "Head, Neck",
        Joint::Spine3 => "a joint where both arms branch off above the hips",
        _ => "",
    }
}

fn describe(j: Joint) -> String {
    j.name().replace('_', " ")
}

impl SmplMapping {
    /// Map a rig by its names and tree, `map` overriding.
    pub fn find(rig: &Rig, map: Option<&SkeletonMap>) -> Result<Self, MappingError> {
        let n = rig.joints.len();
        if n == 0 {
            return Err(MappingError {
                map_file: None,
                line: 0,
                reason: "the skeleton has no joints".into(),
            });
        }
        let reads: Vec<ReadName> = rig.joints.iter().map(|j| read_name(&j.name)).collect();
        let mut parts: Vec<Part> = reads.iter().map(part_of).collect();
        settle(&reads, &mut parts);
        let mut source = [None; JOINTS];
        let mut fixed = [false; JOINTS];
        if let Some(map) = map {
            for e in &map.entries {
                let i = rig
                    .joints
                    .iter()
                    .position(|j| j.name == e.source)
                    .ok_or_else(|| MappingError {
                        map_file: Some(map.path.clone()),
                        line: e.line,
                        reason: format!(
                            "'{}' (for {}) is not a joint of the skeleton",
                            e.source,
                            e.smpl.name()
                        ),
                    })?;
                source[e.smpl.index()] = Some(i);
                fixed[e.smpl.index()] = true;
            }
        }
        let shallowest = |want: &dyn Fn(usize) -> bool| {
            (0..n).filter(|&i| want(i)).min_by_key(|&i| rig.depth(i))
        };
        let taken = |source: &[Option<usize>; JOINTS], i: usize| source.contains(&Some(i));
        if !fixed[Joint::Pelvis.index()] {
            // The pelvis is where the legs and the upper body meet: the joint named like
            // hips where it is above both thighs and both arms (MHX rigs hang the legs from
            // `Hips` and the spine beside it from `Root`); otherwise their lowest common
            // ancestor.
            let named = shallowest(&|i| parts[i] == Part::Hips);
            let find = |part, side| shallowest(&|i| parts[i] == part && reads[i].side == side);
            let limbs: Vec<usize> = [
                find(Part::UpperLeg, Side::Left),
                find(Part::UpperLeg, Side::Right),
                find(Part::UpperArm, Side::Left),
                find(Part::UpperArm, Side::Right),
            ]
            .into_iter()
            .flatten()
            .collect();
            let above_all = |a: usize| limbs.iter().all(|&l| rig.is_at_or_above(a, l));
            source[Joint::Pelvis.index()] = match named {
                Some(h) if above_all(h) => Some(h),
                _ if limbs.len() == 4 => (0..n)
                    .filter(|&a| above_all(a) && !limbs.contains(&a))
                    .max_by_key(|&a| rig.depth(a)),
                _ => named,
            };
        }
        let Some(hips) = source[Joint::Pelvis.index()] else {
            return Err(MappingError {
                map_file: None,
                line: rig.joints[0].line,
                reason: format!(
                    "the skeleton has no hips: no joint is named like {} (its root is '{}'); \
                     name one in a --skeleton-map file",
                    examples(Joint::Pelvis),
                    rig.joints[0].name
                ),
            });
        };
        for (part, left, right) in SIDED {
            for (side, smpl) in [(Side::Left, left), (Side::Right, right)] {
                if fixed[smpl.index()] {
                    continue;
                }
                let s = &source;
                source[smpl.index()] = shallowest(&|i| {
                    parts[i] == part
                        && reads[i].side == side
                        && rig.is_at_or_above(hips, i)
                        && !taken(s, i)
                });
            }
        }
        for (part, smpl) in [(Part::Neck, Joint::Neck), (Part::Head, Joint::Head)] {
            if !fixed[smpl.index()] {
                let s = &source;
                source[smpl.index()] = shallowest(&|i| {
                    parts[i] == part && rig.is_at_or_above(hips, i) && !taken(s, i)
                });
            }
        }
        // The spine, from the tree: the path from the hips up to the neck (or head).
        let top = source[Joint::Neck.index()].or(source[Joint::Head.index()]);
        if let (Some(top), Some(la), Some(ra)) = (
            top,
            source[Joint::LShoulder.index()],
            source[Joint::RShoulder.index()],
        ) {
            let path: Vec<usize> = rig.chain_up(top, hips).into_iter().skip(1).rev().collect();
            // Where both arms branch off: the deepest path joint above both.
            let branch = path
                .iter()
                .rposition(|&p| rig.is_at_or_above(p, la) && rig.is_at_or_above(p, ra));
            if let Some(b) = branch {
                if !fixed[Joint::Spine3.index()] {
                    source[Joint::Spine3.index()] = Some(path[b]);
                }
                if b >= 1 && !fixed[Joint::Spine1.index()] {
                    source[Joint::Spine1.index()] = Some(path[0]);
                }
                if b >= 2 && !fixed[Joint::Spine2.index()] {
                    source[Joint::Spine2.index()] = Some(path[b / 2]);
                }
            }
        }
        let mapping = Self { source };
        mapping.check(rig, &parts)?;
        Ok(mapping)
    }

    /// Every required joint found, and each below its SMPL parent's source.
    fn check(&self, rig: &Rig, parts: &[Part]) -> Result<(), MappingError> {
        for j in REQUIRED {
            if self.source[j.index()].is_none() {
                let hint = match j {
                    Joint::Spine3 => String::new(),
                    _ => {
                        let named: Vec<&str> = rig
                            .joints
                            .iter()
                            .zip(parts)
                            .filter(|(_, p)| **p != Part::Other)
                            .map(|(r, _)| r.name.as_str())
                            .collect();
                        format!(" (joints it did recognise: {})", named.join(", "))
                    }
                };
                return Err(MappingError {
                    map_file: None,
                    line: rig.joints[0].line,
                    reason: format!(
                        "the skeleton has no {}: no joint is named like {}{hint}; name it in a \
                         --skeleton-map file",
                        describe(j),
                        examples(j)
                    ),
                });
            }
        }
        for j in Joint::ALL {
            let Some(me) = self.source[j.index()] else {
                continue;
            };
            // The nearest SMPL ancestor that has a source joint must be above this one.
            let mut up = j.parent();
            while let Some(p) = up {
                if let Some(ps) = self.source[p.index()] {
                    if ps == me || !rig.is_at_or_above(ps, me) {
                        let (a, b) = (&rig.joints[me], &rig.joints[ps]);
                        return Err(MappingError {
                            map_file: None,
                            line: a.line,
                            reason: format!(
                                "joint '{}', taken as the {}, is not below '{}' (line {}), the {}",
                                a.name,
                                describe(j),
                                b.name,
                                b.line,
                                describe(p)
                            ),
                        });
                    }
                    break;
                }
                up = p.parent();
            }
        }
        Ok(())
    }

    /// Source joints that play no SMPL joint.
    pub fn unmapped<'a>(&self, rig: &'a Rig) -> Vec<&'a str> {
        rig.joints
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.source.contains(&Some(*i)))
            .map(|(_, j)| j.name.as_str())
            .collect()
    }
}
