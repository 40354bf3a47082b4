//! Physics in the loop: what `pamd play --record` sends to the OP3's servos, replayed on the
//! ROBOTIS OP3 MuJoCo model by `tools/physics/op3_check.py`, must keep the robot on its feet.
//!
//! Each dance case plays the first 20 s of a dance-with-melody file on simulated servos with
//! the shipped OP3 configuration (stance legs), records the goals, and requires the check to
//! report no fall. The control case writes a recording that tips the robot over (both
//! ankles snap to 40 degrees of plantar flexion) and requires the check to report the fall,
//! so the dance cases cannot pass with a check that never sees one. The generated case renders
//! a short mma groove with fluidsynth, dances it with the shipped model (`pamd generate`), and
//! plays and checks that dance the same way, so the generated path is covered too.
//!
//! The interpreter is `$PAMD_PHYSICS_PYTHON`, else `.venv-physics/bin/python` at the workspace
//! root (`python3 -m venv .venv-physics && .venv-physics/bin/pip install -r
//! tests/python/physics-requirements.txt`). Without it the tests skip with a note, unless `CI`
//! is set, where they fail.

#![allow(clippy::unwrap_used)] // a test: a failed step should fail loudly

mod common;

use bridge::Ticks;
use pamd::motion::io::npz::{self, Member};
use pamd::units::Radians;
use std::ffi::OsStr;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");
/// Seconds of each dance played and checked.
const SECONDS: &str = "20";

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pamd-physics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The physics interpreter, or `None` with a skip note (a failure with `CI` set).
fn python(test: &str) -> Option<PathBuf> {
    let python = std::env::var_os("PAMD_PHYSICS_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join(".venv-physics/bin/python"));
    let has_mujoco = python.exists()
        && Command::new(&python)
            .args(["-c", "import mujoco"])
            .status()
            .is_ok_and(|s| s.success());
    if has_mujoco {
        return Some(python);
    }
    let hint = "python3 -m venv .venv-physics && .venv-physics/bin/pip install -r tests/python/physics-requirements.txt";
    if std::env::var_os("CI").is_some() {
        panic!(
            "{test}: CI is set but {} has no mujoco; {hint}",
            python.display()
        );
    }
    let _ = writeln!(
        std::io::stderr(),
        "skipping {test}: {} has no mujoco; {hint}",
        python.display()
    );
    None
}

/// Run the check on one recording; the parsed JSON result and the exit code.
fn check(python: &Path, model: &Path, recording: &Path) -> (serde_json::Value, i32) {
    let out = Command::new(python)
        .arg(workspace_root().join("tools/physics/op3_check.py"))
        .arg("--model")
        .arg(model)
        .arg("--json")
        .args(["--bar-s", "2"])
        .arg("check")
        .arg(recording)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let code = out.status.code().unwrap_or(-1);
    assert!(
        code == 0 || code == 1,
        "op3_check.py failed ({code}): {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout.lines().last().unwrap_or_default();
    (serde_json::from_str(line).unwrap(), code)
}

/// Play a dance file on the simulated OP3 (`extra` arguments added to `pamd play`), record
/// the goals and run the physics check on them; the check's report.
fn play_and_check(
    python: &Path,
    model: &Path,
    file: &Path,
    name: &str,
    extra: &[&OsStr],
) -> serde_json::Value {
    let recording = temp(&format!("{name}.rec.npz"));
    let mut play = Command::new(PAMD);
    play.arg("play")
        .arg(file)
        .args([
            "--robot",
            "op3",
            "--sim",
            "--fast",
            "--trim-non-finite",
            "--record",
        ])
        .arg(&recording)
        .args(extra);
    let played = play.output().unwrap();
    assert!(
        played.status.success(),
        "pamd play {name}: {}",
        String::from_utf8_lossy(&played.stderr)
    );
    let (result, code) = check(python, model, &recording);
    eprintln!("{name}: {result}");
    assert_eq!(result["fell"], false, "{name} fell: {result}");
    assert_eq!(code, 0);
    assert!(result["peak_effort_nm"].as_f64().unwrap() <= 5.0 + 1e-6);
    result
}

fn dance_stays_up(name: &str) {
    let test = format!("physics_op3 {name}");
    let (Some(python), Some(dances), Some(model)) = (
        python(&test),
        common::dance_with_melody(&test),
        common::shared_data("data/robots/robotis_op3/scene.xml", &test),
    ) else {
        return;
    };
    let result = play_and_check(
        &python,
        &model,
        &dances.join(format!("{name}.npz")),
        name,
        &["--seconds".as_ref(), SECONDS.as_ref()],
    );
    // Soft start, 20 s of dance and the ease to rest were all simulated.
    assert!(result["seconds"].as_f64().unwrap() > 22.0, "{result}");
}

/// Real BVH captures of other rigs (CMU, MakeHuman MHX, Poser, Motion Analysis names; see
/// tests/fixtures/motion/bvh/SOURCES.md) and a glTF character, retargeted and played: the
/// OP3 stays up.
#[test]
fn bvh_captures_of_other_rigs_stay_up() {
    let test = "physics_op3 bvh_captures_of_other_rigs_stay_up";
    let (Some(python), Some(model)) = (
        python(test),
        common::shared_data("data/robots/robotis_op3/scene.xml", test),
    ) else {
        return;
    };
    let dir = workspace_root().join("tests/fixtures/motion/bvh");
    for name in [
        "cmu_12_03_walk",
        "makehuman_mhx_zombie_walk",
        "poser_cmu_02_02_walk",
        "bvh_anim_mocapbank",
    ] {
        let result = play_and_check(&python, &model, &dir.join(format!("{name}.bvh")), name, &[]);
        assert!(result["seconds"].as_f64().unwrap() > 1.0, "{result}");
    }
    // And a glTF character through its skeleton map.
    let gltf = workspace_root().join("tests/fixtures/motion/gltf");
    let map = gltf.join("cesium_man.map.toml");
    play_and_check(
        &python,
        &model,
        &gltf.join("cesium_man.gltf"),
        "cesium_man",
        &["--skeleton-map".as_ref(), map.as_os_str()],
    );
}

/// Balanced legs move the weight from sole to sole and keep the OP3 up: on the first 20 s of
/// a cha-cha, one sole carries at least 70% of the load in more 2 s spans than stance's sway
/// makes it, and a foot that carries weight slips less than a centimetre.
#[test]
fn balanced_legs_shift_the_weight_and_stay_up() {
    let test = "physics_op3 balanced_legs_shift_the_weight_and_stay_up";
    let (Some(python), Some(dances), Some(model)) = (
        python(test),
        common::dance_with_melody(test),
        common::shared_data("data/robots/robotis_op3/scene.xml", test),
    ) else {
        return;
    };
    let dance = dances.join("DANCE_C_2.npz");
    let shifts = |legs: &str| {
        let r = play_and_check(
            &python,
            &model,
            &dance,
            &format!("C_2_{legs}"),
            &[
                "--seconds".as_ref(),
                SECONDS.as_ref(),
                "--legs".as_ref(),
                legs.as_ref(),
            ],
        );
        assert!(r["max_slip_cm"].as_f64().unwrap() < 1.0, "{legs}: {r}");
        r["weight_shift_bars_pct"].as_f64().unwrap()
    };
    let (stance, balance) = (shifts("stance"), shifts("balance"));
    assert!(
        balance >= 50.0 && balance > stance,
        "stance {stance}%, balance {balance}%"
    );
}

// With the OP3's former acceleration limit of 1500 deg/s^2 these cases fail: the first 20 s of
// C_2 fall at 14.9 s and of T_2 at 11.1 s (whole W_9 fell at 5.9 s, its 20 s excerpt stays up).

#[test]
fn dance_c_2_stays_up() {
    dance_stays_up("DANCE_C_2");
}

#[test]
fn dance_t_2_stays_up() {
    dance_stays_up("DANCE_T_2");
}

#[test]
fn dance_w_9_stays_up() {
    dance_stays_up("DANCE_W_9");
}

/// A 5 s Trance groove at 138 BPM (the seed fixes mma's humanising), danced by the shipped
/// model on the shipped OP3: it must stay up, within the torque limit, arms off the body.
#[test]
fn generated_groove_stays_up() {
    let test = "physics_op3 generated_groove_stays_up";
    if !common::groove_tools(test) {
        return;
    }
    let (Some(python), Some(model)) = (
        python(test),
        common::shared_data("data/robots/robotis_op3/scene.xml", test),
    ) else {
        return;
    };
    let dir = temp("");
    let (_, wav) = common::render_groove(&dir, "Trance", 138, 4);
    let run = |cmd: &mut Command| {
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{cmd:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let dance = temp("trance.dance.npz");
    run(Command::new(PAMD)
        .arg("generate")
        .arg(&wav)
        .arg("-o")
        .arg(&dance)
        .args(["--length", "5"]));
    let recording = temp("trance.rec.npz");
    run(Command::new(PAMD)
        .arg("play")
        .arg(&dance)
        .args(["--robot", "op3", "--sim", "--fast", "--record"])
        .arg(&recording));
    let (result, code) = check(&python, &model, &recording);
    eprintln!("generated trance: {result}");
    assert_eq!(result["fell"], false, "the generated groove fell: {result}");
    assert_eq!(code, 0);
    assert!(result["seconds"].as_f64().unwrap() > 5.0, "{result}");
    assert!(result["peak_effort_nm"].as_f64().unwrap() <= 5.0 + 1e-6);
    assert_eq!(
        result["self_collision_s"], 0.0,
        "arms on the body: {result}"
    );
}

/// Standing straight for 0.5 s, then both ankles at 40 degrees plantar flexion: the robot
/// rocks onto its heels and falls backwards.
#[test]
fn toppling_recording_is_reported_as_a_fall() {
    let test = "physics_op3 toppling_recording_is_reported_as_a_fall";
    let (Some(python), Some(model)) = (
        python(test),
        common::shared_data("data/robots/robotis_op3/scene.xml", test),
    ) else {
        return;
    };
    let robot = pamd::robot::load("op3").unwrap();
    let rate = 100.0f32;
    let n = 300;
    let j = robot.joints.len();
    let (mut goal_ticks, mut goal_rad) = (Vec::new(), Vec::new());
    for k in 0..n {
        for joint in &robot.joints {
            let ankle = joint.name.ends_with("ank_pitch") && k >= 50;
            // Plantar flexion is negative dorsiflexion in the anatomical frame.
            let angle = if ankle {
                Radians(-40f32.to_radians())
            } else {
                joint.from_ticks(Ticks(2048))
            };
            let ticks = joint.to_ticks(angle);
            goal_ticks.push(ticks.0 as f32);
            goal_rad.push(joint.from_ticks(ticks).0);
        }
    }
    let t: Vec<f32> = (0..n).map(|k| k as f32 / rate).collect();
    let phase = vec![1.0f32; n];
    let ids: Vec<f32> = robot.joints.iter().map(|jt| f32::from(jt.id.0)).collect();
    let names: Vec<String> = robot
        .joints
        .iter()
        .map(|jt| format!("{:?}", jt.name))
        .collect();
    let meta = format!(
        "{{\"robot\":\"op3\",\"joints\":[{}],\"rate_hz\":{rate}}}",
        names.join(",")
    );
    let path = temp("topple.rec.npz");
    npz::write(
        &path,
        &[
            ("t", Member::F32(&[n], &t)),
            ("phase", Member::F32(&[n], &phase)),
            ("goal_ticks", Member::F32(&[n, j], &goal_ticks)),
            ("present_ticks", Member::F32(&[n, j], &goal_ticks)),
            ("goal_rad", Member::F32(&[n, j], &goal_rad)),
            ("present_rad", Member::F32(&[n, j], &goal_rad)),
            ("ids", Member::F32(&[j], &ids)),
            ("meta", Member::U8(meta.as_bytes())),
        ],
    )
    .unwrap();
    let (result, code) = check(&python, &model, &path);
    assert_eq!(result["fell"], true, "{result}");
    assert_eq!(code, 1);
    let at = result["fall_time_s"].as_f64().unwrap();
    assert!((0.5..3.0).contains(&at), "fell at {at} s: {result}");
}
