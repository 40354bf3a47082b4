//! Robot files: the shipped robots load and make sense; every kind of mistake in a user's
//! file is reported with the line, the joint and the field; the CLI exits non-zero on any.

use pamd::robot::{self, JointFunction, RobotError};
use pamd::units::Degrees;
use std::process::Command;

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");

/// One `[[joint]]` table with defaults, `overrides` replacing or adding keys.
fn joint(overrides: &[(&str, &str)]) -> String {
    let mut fields: Vec<(String, String)> = [
        ("name", "\"r_knee\""),
        ("id", "1"),
        ("model", "\"XM430-W350\""),
        ("function", "\"r_knee\""),
        ("direction", "-1"),
        ("zero_offset_deg", "0.0"),
        ("min_deg", "0.0"),
        ("max_deg", "130.0"),
        ("max_velocity_dps", "200.0"),
        ("max_accel_dps2", "1500.0"),
        ("rest_deg", "90.0"),
        ("safe_deg", "20.0"),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    for (k, v) in overrides {
        match fields.iter_mut().find(|(key, _)| key == k) {
            Some(f) => f.1 = v.to_string(),
            None => fields.push((k.to_string(), v.to_string())),
        }
    }
    let mut s = String::from("[[joint]]\n");
    for (k, v) in fields {
        s += &format!("{k} = {v}\n");
    }
    s
}

/// A whole file: `[robot]`, `[bus]`, `[kinematics]` and the given joints.
fn file(bus: &str, kinematics_thigh: &str, joints: &[String]) -> String {
    let mut s = format!(
        "[robot]\nname = \"test\"\ndescription = \"a test robot\"\n\n[bus]\n{bus}\n\n[kinematics]\n\
         shoulder_width_m = 0.17\nhip_width_m = 0.1\nupper_arm_m = 0.09\nforearm_m = 0.14\n\
         thigh_m = {kinematics_thigh}\nshank_m = 0.11\nankle_height_m = 0.03\ntorso_m = 0.13\nneck_m = 0.06\n\n"
    );
    for j in joints {
        s += j;
        s += "\n";
    }
    s
}

const DXL2: &str = "protocol = \"2.0\"\nbaud = 2000000";

/// Two valid joints unless overridden: right knee (id 1) and left knee (id 2).
fn two_joints(first: &[(&str, &str)]) -> String {
    file(
        DXL2,
        "0.11",
        &[
            joint(first),
            joint(&[
                ("name", "\"l_knee\""),
                ("id", "2"),
                ("function", "\"l_knee\""),
                ("direction", "1"),
            ]),
        ],
    )
}

/// The line (1-based) of the first line of `text` starting with `prefix` at or after line `from`.
fn line_of(text: &str, prefix: &str, from: usize) -> usize {
    text.lines()
        .enumerate()
        .skip(from.saturating_sub(1))
        .find(|(_, l)| l.starts_with(prefix))
        .map(|(i, _)| i + 1)
        .expect("prefix present")
}

/// The validation problems of `text`, as `(line, joint, field, message)` strings, and the
/// whole error message.
fn problems(text: &str) -> (Vec<robot::Problem>, String) {
    match robot::parse(text, "test.toml") {
        Err(e @ RobotError::Invalid { .. }) => {
            let msg = e.to_string();
            let RobotError::Invalid { problems, .. } = e else {
                unreachable!()
            };
            (problems.0, msg)
        }
        Err(e) => panic!("expected validation problems, got {e}"),
        Ok(_) => panic!("expected validation problems, the file was accepted:\n{text}"),
    }
}

/// Exactly one problem, on `field`, whose message contains `needle`.
fn one_problem(text: &str, field: &str, needle: &str) -> robot::Problem {
    let (ps, msg) = problems(text);
    assert_eq!(ps.len(), 1, "expected one problem, got:\n{msg}");
    let p = ps.into_iter().next().expect("one");
    assert_eq!(p.field, field, "{msg}");
    assert!(msg.contains(field), "message must name the field: {msg}");
    assert!(
        p.message.contains(needle),
        "'{}' should mention '{needle}'",
        p.message
    );
    p
}

#[test]
fn a_valid_file_loads() {
    let r = robot::parse(&two_joints(&[]), "test.toml").expect("valid");
    assert_eq!(r.joints.len(), 2);
    let knee = r.joint(JointFunction::RKnee).expect("right knee");
    assert_eq!(knee.direction, -1.0);
    assert_eq!(knee.max, Degrees(130.0));
    assert_eq!(knee.axis, JointFunction::RKnee.canonical_axis());
}

#[test]
fn every_shipped_robot_loads_and_is_consistent() {
    let names: Vec<_> = robot::shipped().iter().map(|(n, _)| *n).collect();
    assert_eq!(names, ["op3", "poppy_humanoid", "sts3215_humanoid"]);
    for (name, _) in robot::shipped() {
        let r = robot::load(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&r.name, name);
        assert!(!r.sources.is_empty(), "{name} cites no sources");
        for j in &r.joints {
            assert_eq!(j.model.protocol, r.protocol, "{name} {}", j.name);
            assert!(j.min < j.max && j.min <= j.rest && j.rest <= j.max);
            assert!(j.min <= j.safe && j.safe <= j.max);
            assert!((j.axis.length() - 1.0).abs() < 1e-5);
        }
        // Every joint has a twin on the other side with nearly the same limits (Poppy's
        // vendor limits differ by a few degrees; a wrong sign would differ by far more).
        for j in &r.joints {
            let twin = r
                .joint(j.function.mirror())
                .unwrap_or_else(|| panic!("{name}: {} has no mirror", j.function));
            assert!(
                (twin.min.0 - j.min.0).abs() <= 7.0 && (twin.max.0 - j.max.0).abs() <= 7.0,
                "{name} {}: [{}, {}] vs its twin's [{}, {}]",
                j.name,
                j.min,
                j.max,
                twin.min,
                twin.max
            );
        }
    }
}

#[test]
fn shipped_robots_have_the_vendor_layouts() {
    let op3 = robot::load("op3").expect("op3");
    assert_eq!(
        (op3.protocol, op3.baud),
        (bridge::Protocol::Dxl2, 2_000_000)
    );
    assert_eq!(op3.joints.len(), 20);
    let id = |r: &robot::Robot, f| r.joint(f).map(|j| j.id.0);
    assert_eq!(id(&op3, JointFunction::RShoulderPitch), Some(1));
    assert_eq!(id(&op3, JointFunction::LShoulderPitch), Some(2));
    assert_eq!(id(&op3, JointFunction::LElbow), Some(6));
    assert_eq!(id(&op3, JointFunction::RKnee), Some(13));
    assert_eq!(id(&op3, JointFunction::LAnkleRoll), Some(18));
    assert_eq!(id(&op3, JointFunction::HeadTilt), Some(20));
    assert!(op3.joints.iter().all(|j| j.model.name == "XM430-W350"));

    let poppy = robot::load("poppy_humanoid").expect("poppy");
    assert_eq!(
        (poppy.protocol, poppy.baud),
        (bridge::Protocol::Dxl1, 1_000_000)
    );
    let mut ids: Vec<u8> = poppy.joints.iter().map(|j| j.id.0).collect();
    ids.sort_unstable();
    let expected: Vec<u8> = (11..=15)
        .chain(21..=25)
        .chain(31..=37)
        .chain(41..=44)
        .chain(51..=54)
        .collect();
    assert_eq!(ids, expected);
    let count = |m: &str| poppy.joints.iter().filter(|j| j.model.name == m).count();
    assert_eq!(
        (count("MX-28"), count("MX-64"), count("AX-12A")),
        (19, 4, 2)
    );
    // The vendor's l_elbow_y: direct, angle_limit [-140, 0] -> flexion 0..140.
    let elbow = poppy.joint_named("l_elbow_y").expect("l_elbow_y");
    assert_eq!((elbow.min, elbow.max), (Degrees(0.0), Degrees(140.0)));
    // head_y: indirect, offset 20, angle_limit [-40, 8].
    let head = poppy.joint_named("head_y").expect("head_y");
    assert_eq!(head.zero_offset, Degrees(-20.0));
    assert_eq!((head.min, head.max), (Degrees(-28.0), Degrees(20.0)));

    let sts = robot::load("sts3215_humanoid").expect("sts");
    assert_eq!((sts.protocol, sts.baud), (bridge::Protocol::Sts, 1_000_000));
    assert!((17..=19).contains(&sts.joints.len()));
}

#[test]
fn unknown_robot_names_the_shipped_ones() {
    let e = robot::load("no_such_robot").expect_err("unknown");
    let msg = e.to_string();
    assert!(
        msg.contains("op3") && msg.contains("poppy_humanoid"),
        "{msg}"
    );
}

#[test]
fn unknown_model() {
    let text = two_joints(&[("model", "\"XM999\"")]);
    let p = one_problem(&text, "model", "unknown servo model 'XM999'");
    assert_eq!(p.joint.as_deref(), Some("r_knee"));
    assert_eq!(p.line, Some(line_of(&text, "model = \"XM999\"", 1)));
}

#[test]
fn model_protocol_mismatch() {
    let text = two_joints(&[("model", "\"STS3215\"")]);
    one_problem(&text, "model", "speaks sts, the bus is dxl2");
}

#[test]
fn duplicate_id() {
    let text = file(
        DXL2,
        "0.11",
        &[
            joint(&[]),
            joint(&[("name", "\"l_knee\""), ("function", "\"l_knee\"")]),
        ],
    );
    let p = one_problem(&text, "id", "already used by joint 'r_knee'");
    assert_eq!(p.joint.as_deref(), Some("l_knee"));
    let second_joint = line_of(&text, "name = \"l_knee\"", 1);
    assert_eq!(p.line, Some(line_of(&text, "id = 1", second_joint)));
}

#[test]
fn duplicate_function() {
    let text = file(
        DXL2,
        "0.11",
        &[joint(&[]), joint(&[("name", "\"x\""), ("id", "2")])],
    );
    one_problem(
        &text,
        "function",
        "r_knee is already driven by joint 'r_knee'",
    );
}

#[test]
fn unknown_function() {
    let text = two_joints(&[("function", "\"r_wrist\"")]);
    one_problem(&text, "function", "unknown joint function 'r_wrist'");
}

#[test]
fn min_not_below_max() {
    let text = two_joints(&[("min_deg", "130.0")]);
    one_problem(&text, "min_deg", "not below max_deg 130");
}

#[test]
fn rest_outside_limits() {
    let text = two_joints(&[("rest_deg", "150.0")]);
    one_problem(&text, "rest_deg", "outside the joint limits [0, 130]");
}

#[test]
fn safe_outside_limits() {
    let text = two_joints(&[("safe_deg", "-5.0")]);
    one_problem(&text, "safe_deg", "outside the joint limits");
}

#[test]
fn limit_outside_the_servo_range_after_direction_and_offset() {
    // servo = -1 * 130 - 60 = -190°, beyond the XM430's -180°.
    let text = two_joints(&[("zero_offset_deg", "-60.0"), ("rest_deg", "20.0")]);
    one_problem(&text, "max_deg", "servo at -190.0°");
    // An AX-12A turns only ±150°.
    let ax = file(
        "protocol = \"1.0\"\nbaud = 1000000",
        "0.11",
        &[joint(&[("model", "\"AX-12A\""), ("max_deg", "160.0")])],
    );
    one_problem(&ax, "max_deg", "outside the AX-12A range [-150.0, 149.7]°");
}

#[test]
fn direction_not_plus_or_minus_one() {
    let text = two_joints(&[("direction", "0.5")]);
    one_problem(&text, "direction", "0.5 is neither 1 nor -1");
}

#[test]
fn velocity_not_positive_or_above_rated() {
    one_problem(
        &two_joints(&[("max_velocity_dps", "0.0")]),
        "max_velocity_dps",
        "not a positive speed",
    );
    one_problem(
        &two_joints(&[("max_velocity_dps", "400.0")]),
        "max_velocity_dps",
        "above the XM430-W350's rated no-load speed of 276 °/s",
    );
}

/// Before: 1e300 read into an f32 was reported as "inf", a number nobody wrote.
#[test]
fn a_number_too_large_for_its_field_is_shown_as_written() {
    one_problem(
        &two_joints(&[("max_velocity_dps", "1e300")]),
        "max_velocity_dps",
        "1e300 is not a positive speed",
    );
    one_problem(
        &two_joints(&[]).replace("thigh_m = 0.11", "thigh_m = 1e300"),
        "kinematics.thigh_m",
        "1e300 is not a length in metres",
    );
}

#[test]
fn acceleration_not_positive() {
    one_problem(
        &two_joints(&[("max_accel_dps2", "-1.0")]),
        "max_accel_dps2",
        "not a positive acceleration",
    );
}

#[test]
fn unsupported_baud() {
    let text = file(
        "protocol = \"sts\"\nbaud = 2000000",
        "0.11",
        &[joint(&[("model", "\"STS3215\"")])],
    );
    one_problem(&text, "bus.baud", "STS3215 cannot run at 2000000 bps");
}

#[test]
fn unknown_protocol() {
    let text = file("protocol = \"3.0\"\nbaud = 1000000", "0.11", &[]);
    let (ps, msg) = problems(&text);
    assert!(ps.iter().any(|p| p.field == "bus.protocol"), "{msg}");
}

#[test]
fn bad_id_and_axis() {
    one_problem(&two_joints(&[("id", "300")]), "id", "300 is not a servo id");
    one_problem(
        &two_joints(&[("axis", "[0.0, 0.0, 0.0]")]),
        "axis",
        "not a non-zero 3-vector",
    );
}

#[test]
fn bad_segment_length() {
    let text = file(DXL2, "-0.1", &[joint(&[])]);
    let p = one_problem(&text, "kinematics.thigh_m", "not a length in metres");
    assert_eq!(p.line, Some(line_of(&text, "thigh_m", 1)));
}

#[test]
fn every_problem_is_reported_at_once() {
    let text = two_joints(&[
        ("direction", "2"),
        ("max_velocity_dps", "-3"),
        ("rest_deg", "999"),
    ]);
    let (ps, msg) = problems(&text);
    let fields: Vec<_> = ps.iter().map(|p| p.field.as_str()).collect();
    assert_eq!(
        fields,
        ["direction", "rest_deg", "max_velocity_dps"],
        "{msg}"
    );
    assert!(msg.contains("3 problems"), "{msg}");
}

#[test]
fn unknown_or_missing_keys_are_parse_errors_with_a_line() {
    let text = two_joints(&[("colour", "\"red\"")]);
    match robot::parse(&text, "test.toml") {
        Err(RobotError::Parse { line, message, .. }) => {
            assert!(message.contains("colour"), "{message}");
            assert!(line.is_some(), "no line for {message}");
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
    let text = two_joints(&[]).replace("max_accel_dps2 = 1500.0\n", "");
    let e = robot::parse(&text, "test.toml").expect_err("missing key");
    assert!(e.to_string().contains("max_accel_dps2"), "{e}");
}

#[test]
fn cli_lists_checks_and_shows() {
    let out = Command::new(PAMD)
        .arg("robots")
        .output()
        .expect("run pamd robots");
    assert!(out.status.success());
    let table = String::from_utf8_lossy(&out.stdout);
    for name in ["op3", "poppy_humanoid", "sts3215_humanoid"] {
        assert!(table.contains(name), "{table}");
    }
    assert!(
        table.contains("2000000") && table.contains(" 25 "),
        "{table}"
    );

    let dir = std::env::temp_dir().join(format!("pamd-robot-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let good = dir.join("good.toml");
    std::fs::write(&good, two_joints(&[])).expect("write");
    let out = Command::new(PAMD)
        .args(["robot", "check"])
        .arg(&good)
        .output()
        .expect("run pamd robot check");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("ok: test"));

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, two_joints(&[("direction", "0"), ("max_deg", "-1")])).expect("write");
    let out = Command::new(PAMD)
        .args(["robot", "check"])
        .arg(&bad)
        .output()
        .expect("run pamd robot check");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("direction") && err.contains("min_deg"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");

    let out = Command::new(PAMD)
        .args(["robot", "show", "op3"])
        .output()
        .expect("run pamd robot show");
    assert!(out.status.success());
    let shown = String::from_utf8_lossy(&out.stdout);
    robot::parse(&shown, "shown").expect("the shown file parses");
    let out = Command::new(PAMD)
        .args(["robot", "show", "nao"])
        .output()
        .expect("run pamd robot show");
    assert!(!out.status.success());
    std::fs::remove_dir_all(&dir).ok();
}
