//! Joint names of the common humanoid rigs, read as body parts.
//!
//! Rigs name the same bones differently: Mixamo `mixamorig:LeftUpLeg`, CMU `LeftUpLeg` under
//! `LHipJoint`, HumanIK `LeftUpLeg`, LAFAN1 `LeftUpLeg`, Bandai-Namco `UpperLeg_L`, Blender
//! `thigh.L`, Unreal `thigh_l`, 3ds Max `Bip01 L Thigh`, SMPL `l_hip`. A name is split into
//! words (separators, camel case), its side word taken out, and what is left looked up.

/// Which side of the body a joint is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The body's own left.
    Left,
    /// The body's own right.
    Right,
    /// On the midline.
    Centre,
}

/// What a joint's name says it is; [`Part::Other`] for what pamd does not map (fingers,
/// twist and end bones, props, a root above the hips).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Part {
    Hips,
    Neck,
    Head,
    /// Clavicle (SMPL's collar).
    Collar,
    UpperArm,
    ForeArm,
    /// The wrist joint (where the hand starts).
    Wrist,
    /// A joint inside the hand (SMPL's `hand`, a middle finger's base).
    HandEnd,
    UpperLeg,
    LowerLeg,
    /// The ankle joint (where the foot starts).
    Ankle,
    /// The ball of the foot.
    Toe,
    Other,
}

/// A joint name read as a side and a part.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadName {
    /// The side word found, if any.
    pub side: Side,
    /// The name's words without the side and the rig's prefix, joined, lower case.
    pub core: String,
}

/// Split a name into lower-case words at separators, camel-case humps and namespaces.
fn words(name: &str) -> Vec<String> {
    // A namespace (`mixamorig:`, `Armature|`) is dropped, keeping what follows it.
    let name = name.rsplit([':', '|']).next().unwrap_or(name);
    let mut out: Vec<String> = Vec::new();
    let mut cur = String::new();
    let chars: Vec<char> = name.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        if !c.is_alphanumeric() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            continue;
        }
        let prev = i.checked_sub(1).map(|p| chars[p]);
        let next = chars.get(i + 1).copied();
        let hump = c.is_uppercase()
            && prev.is_some_and(|p| {
                p.is_lowercase() || (p.is_uppercase() && next.is_some_and(char::is_lowercase))
            });
        if hump && !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
        cur.extend(c.to_lowercase());
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Read a joint name's side and core words.
pub fn read_name(name: &str) -> ReadName {
    let mut w = words(name);
    // Rig prefixes that name the rig, not the bone.
    if w.first()
        .is_some_and(|f| f == "mixamorig" || f.starts_with("bip0") || f == "def" || f == "org")
    {
        w.remove(0);
    }
    let mut side = Side::Centre;
    let mut keep = Vec::with_capacity(w.len());
    for word in w {
        let s = match word.as_str() {
            "l" | "left" | "lft" => Some(Side::Left),
            "r" | "right" | "rt" | "rgt" => Some(Side::Right),
            _ => None,
        };
        match s {
            Some(s) if side == Side::Centre => side = s,
            _ => keep.push(word),
        }
    }
    // CMU joins the side to a word: `LHipJoint` splits as `l`, `hip`, `joint` already;
    // `lhand` (all lower case) and `leftarm` do not split, so strip a leading side word.
    let mut core = keep.concat();
    if side == Side::Centre {
        for (prefix, s) in [("left", Side::Left), ("right", Side::Right)] {
            if let Some(rest) = core.strip_prefix(prefix).filter(|r| !r.is_empty()) {
                side = s;
                core = rest.to_string();
                break;
            }
        }
    }
    ReadName { side, core }
}

/// The part a core name most plainly means, before the rest of the skeleton is seen.
/// `shoulder`, `hand`, `foot` and `hip` are ambiguous between rigs and are settled by
/// [`settle`]: `LeftShoulder` is a clavicle in Mixamo and SMPL's `l_shoulder` an upper arm.
pub fn part_of(read: &ReadName) -> Part {
    let c = read.core.as_str();
    let ends = ["end", "nub", "top", "site", "tip"];
    if ends.iter().any(|e| c.ends_with(e) && c != *e) || c.contains("twist") || c.contains("roll") {
        return Part::Other;
    }
    let sided = read.side != Side::Centre;
    match c {
        "hips" | "pelvis" | "hip" if !sided => Part::Hips,
        "head" => Part::Head,
        _ if c.starts_with("neck") => Part::Neck,
        _ if !sided => Part::Other,
        "clavicle" | "collar" | "collarbone" | "shoulder" => Part::Collar,
        "arm" | "upperarm" | "uparm" | "humerus" | "shldr" | "upperarm01" => Part::UpperArm,
        "forearm" | "lowerarm" | "elbow" | "forarm" | "loarm" | "lowerarm01" => Part::ForeArm,
        "hand" | "wrist" => Part::Wrist,
        "fingerbase" | "handmiddle1" | "middle1" | "middle01" | "fingermiddle1" => Part::HandEnd,
        "upleg" | "upperleg" | "thigh" | "femur" | "hip" | "legupper" | "upperleg01" => {
            Part::UpperLeg
        }
        "leg" | "lowerleg" | "shin" | "knee" | "calf" | "tibia" | "leglower" | "loleg"
        | "lowerleg01" => Part::LowerLeg,
        "foot" | "ankle" => Part::Ankle,
        "toe" | "toes" | "toebase" | "toe0" | "ball" | "toe01" => Part::Toe,
        _ => Part::Other,
    }
}

/// Settle the names that mean different bones in different rigs, given every joint's
/// first reading: a side with both `shoulder` and an upper arm has its shoulder as the
/// clavicle, otherwise (SMPL) the shoulder is the upper arm; a side with both `wrist` and
/// `hand` has the hand inside it; both `ankle` and `foot`, the foot is the toe; both `hip`
/// and a thigh, the hip is an extra joint.
pub fn settle(reads: &[ReadName], parts: &mut [Part]) {
    for side in [Side::Left, Side::Right] {
        let has = |core: &[&str]| {
            reads
                .iter()
                .any(|r| r.side == side && core.contains(&r.core.as_str()))
        };
        let arm = has(&["arm", "upperarm", "uparm", "humerus", "shldr", "upperarm01"]);
        let wrist_and_hand = has(&["wrist"]) && has(&["hand"]);
        let ankle_and_foot = has(&["ankle"]) && has(&["foot"]);
        let thigh = has(&[
            "upleg",
            "upperleg",
            "thigh",
            "femur",
            "legupper",
            "upperleg01",
        ]);
        for (r, p) in reads.iter().zip(parts.iter_mut()) {
            if r.side != side {
                continue;
            }
            *p = match r.core.as_str() {
                "shoulder" if !arm => Part::UpperArm,
                "hand" if wrist_and_hand => Part::HandEnd,
                "foot" if ankle_and_foot => Part::Toe,
                "hip" if thigh => Part::Other,
                _ => *p,
            };
        }
    }
}

/// The naming family a skeleton's names look like, for `pamd motion info`.
pub fn family(names: &[String]) -> &'static str {
    let any = |f: &dyn Fn(&str) -> bool| names.iter().any(|n| f(n));
    if any(&|n| n.to_ascii_lowercase().starts_with("mixamorig")) {
        "Mixamo"
    } else if any(&|n| n.to_ascii_lowercase().starts_with("bip0")) {
        "3ds Max Biped"
    } else if any(&|n| n.eq_ignore_ascii_case("l_collar") || n.eq_ignore_ascii_case("l_knee")) {
        "SMPL"
    } else if any(&|n| n == "LHipJoint" || n == "LowerBack") {
        "CMU"
    } else if any(&|n| n == "UpLeg_L" || n == "LoLeg_L") {
        "MakeHuman MHX"
    } else if any(&|n| n.starts_with("upperleg01")) {
        "MakeHuman"
    } else if any(&|n| n.ends_with(".L") || n.ends_with(".l")) {
        "Blender (.L/.R)"
    } else if any(&|n| n.contains("UpperLeg_L") || n.contains("UpperArm_L")) {
        "Bandai-Namco (_L/_R)"
    } else if any(&|n| n.ends_with("_l") || n.ends_with("_L")) {
        "Unreal/_L-_R suffixes"
    } else if any(&|n| n == "LeftHip" || n == "LeftKnee") {
        "LeftHip/LeftKnee (3ds Max, MocapBank)"
    } else if any(&|n| n == "lThigh" || n == "lShldr") {
        "Poser/DAZ"
    } else if any(&|n| n == "LeftUpLeg") {
        if any(&|n| n == "LeftToe") {
            "LAFAN1"
        } else {
            "HumanIK/MotionBuilder"
        }
    } else {
        "unrecognised"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(name: &str) -> (Side, Part) {
        let r = read_name(name);
        (r.side, part_of(&r))
    }

    #[test]
    fn families_read_as_the_same_parts() {
        use Part::*;
        use Side::*;
        for (name, want) in [
            ("mixamorig:LeftUpLeg", (Left, UpperLeg)),
            ("mixamorig_RightForeArm", (Right, ForeArm)),
            ("LeftUpLeg", (Left, UpperLeg)),
            ("LeftLeg", (Left, LowerLeg)),
            ("RightToeBase", (Right, Toe)),
            ("LHipJoint", (Left, Other)),
            ("UpperLeg_L", (Left, UpperLeg)),
            ("LowerArm_R", (Right, ForeArm)),
            ("thigh.L", (Left, UpperLeg)),
            ("shin.R", (Right, LowerLeg)),
            ("upper_arm.L", (Left, UpperArm)),
            ("calf_l", (Left, LowerLeg)),
            ("Bip01 L Thigh", (Left, UpperLeg)),
            ("Bip01 R Clavicle", (Right, Collar)),
            ("l_knee", (Left, LowerLeg)),
            ("Hips", (Centre, Hips)),
            ("Neck1", (Centre, Neck)),
            ("LeftToe_End", (Left, Other)),
            ("upperarm_twist_01_l", (Left, Other)),
            ("RightHandIndex1", (Right, Other)),
            ("leftforearm", (Left, ForeArm)),
        ] {
            assert_eq!(part(name), want, "{name}");
        }
    }

    #[test]
    fn ambiguous_names_settle_by_the_rest_of_the_rig() {
        let smpl = [
            "l_collar",
            "l_shoulder",
            "l_wrist",
            "l_hand",
            "l_ankle",
            "l_foot",
        ];
        let reads: Vec<_> = smpl.iter().map(|n| read_name(n)).collect();
        let mut parts: Vec<_> = reads.iter().map(part_of).collect();
        settle(&reads, &mut parts);
        use Part::*;
        assert_eq!(parts, [Collar, UpperArm, Wrist, HandEnd, Ankle, Toe]);
        let mixamo = ["LeftShoulder", "LeftArm", "LeftHand", "LeftFoot"];
        let reads: Vec<_> = mixamo.iter().map(|n| read_name(n)).collect();
        let mut parts: Vec<_> = reads.iter().map(part_of).collect();
        settle(&reads, &mut parts);
        assert_eq!(parts, [Collar, UpperArm, Wrist, Ankle]);
    }
}
