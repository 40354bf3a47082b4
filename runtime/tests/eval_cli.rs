//! `pamd eval` end to end: a dance against a song (table and JSON, PFC as evaluate.py gives
//! it for the same fixture), a robot recording with known violations and tracking error,
//! and bad input named by file and field with a non-zero exit.

mod common;

use pamd::bus::{Reading, Ticks};
use pamd::motion::io::npz::{Member, write};
use pamd::playback::Recording;
use pamd::playback::player::Phase;
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::Duration;

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");

fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pamd-eval-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/eval")
        .join(name)
}

fn eval(args: &[&str]) -> Output {
    Command::new(PAMD)
        .arg("eval")
        .args(args)
        .output()
        .expect("run pamd eval")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> Value {
    assert!(o.status.success(), "pamd eval failed: {}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

#[test]
fn a_dance_is_scored_against_its_song() {
    let dir = temp_dir("dance");
    let wav = dir.join("clicks.wav");
    common::click_song(&wav, 5.0);
    let dance = fixture("dance_0.npz");
    let (d, w) = (dance.to_str().expect("path"), wav.to_str().expect("path"));
    let table = eval(&[d, "--music", w]);
    assert!(table.status.success(), "{}", stderr(&table));
    let text = String::from_utf8_lossy(&table.stdout);
    for row in [
        "BAS",
        "chance",
        "phase lock",
        "PFC",
        "diversity",
        "plausibility",
    ] {
        assert!(text.contains(row), "no {row} in\n{text}");
    }
    let j = json(&eval(&[d, "--music", w, "--json"]));
    assert_eq!(j["frames"], 150);
    assert!(j["music_beats"].as_u64().expect("beats") >= 8, "{j}");
    let (bas, chance) = (
        j["bas"].as_f64().expect("bas"),
        j["bas_chance"].as_f64().expect("chance"),
    );
    assert!(
        (0.0..=1.0).contains(&bas) && (0.0..=1.0).contains(&chance),
        "{j}"
    );
    // PFC needs no song: the same number evaluate.py wrote for this fixture.
    let expected: Value = serde_json::from_str(
        &std::fs::read_to_string(fixture("expected.json")).expect("expected.json"),
    )
    .expect("json");
    let want = expected["dances"][0]["pfc"].as_f64().expect("pfc");
    let got = j["pfc"].as_f64().expect("pfc");
    assert!((got - want).abs() <= 1e-3 * want, "{got} vs {want}");
    assert!(
        j["diversity_m"].is_null(),
        "one window has no diversity: {j}"
    );
    let p = &j["plausibility"];
    assert_eq!(p["frames"], 150);
    assert!(p["max_rad"].as_f64() >= p["p95_rad"].as_f64(), "{p}");
    // A threshold of a hair: every frame is past it.
    let strict = json(&eval(&[
        d,
        "--music",
        w,
        "--json",
        "--plausibility-threshold",
        "1e-6",
    ]));
    assert_eq!(strict["plausibility"]["past_threshold"], 150);
    // The first 2 s only.
    let short = json(&eval(&[d, "--music", w, "--json", "--length", "2"]));
    assert_eq!(short["frames"], 60);
    // Beats given exactly: every half second of the 5 s dance.
    let beats = dir.join("beats.txt");
    let lines: String = (1..10)
        .map(|k| format!("{}\n", 0.5 * f64::from(k)))
        .collect();
    std::fs::write(&beats, lines).expect("beats");
    let given = json(&eval(&[
        d,
        "--music",
        w,
        "--json",
        "--beats",
        beats.to_str().expect("path"),
    ]));
    assert_eq!(given["music_beats"], 9, "{given}");
    let lock = &j["phase_lock"]["kinematic"];
    if !lock.is_null() {
        let s = lock["strength"].as_f64().expect("strength");
        assert!((0.0..=1.0).contains(&s), "{lock}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_recording_shows_its_violations_and_tracking_error() {
    let dir = temp_dir("recording");
    let robot = pamd::robot::load("op3").expect("op3");
    let mut goals = robot.rest_goals();
    let n = goals.len();
    let mut rec = Recording::with_capacity(n, 16);
    let (_, hi) = robot.joints[0].tick_limits();
    let arm =
        |j: usize| robot.joints[j].name.contains("sho") || robot.joints[j].name.contains("el");
    for i in 0..10 {
        // Row 5: joint 0 leaps 300 ticks past its upper limit (and back at row 6).
        let rest = robot.rest_goals();
        goals[0].position = if i == 5 {
            Ticks(hi.0 + 300)
        } else {
            rest[0].position
        };
        // Arms read back 23 ticks (2.02° on a 4096-tick servo) off their goal.
        let present: Vec<Reading> = goals
            .iter()
            .enumerate()
            .map(|(j, g)| Reading::Position {
                ticks: Ticks(g.position.0 + if arm(j) { 23 } else { 0 }),
                error: None,
            })
            .collect();
        rec.push(
            Duration::from_millis(10 * i),
            Phase::Dance,
            &goals,
            &present,
        );
    }
    let path = dir.join("rec.npz");
    rec.save(&path, &robot, 100.0, "test").expect("save");
    let p = path.to_str().expect("path");
    let j = json(&eval(&[p, "--record", "--json"]));
    assert_eq!(j["robot"], robot.name.as_str());
    assert_eq!(j["ticks"], 10);
    assert_eq!(j["goals_outside_limits"], 1);
    assert_eq!(j["steps_too_fast"], 2, "into and out of the leap: {j}");
    assert_eq!(j["steps_too_fast_nominal"], 2, "{j}");
    let group = |name: &str| {
        j["tracking_deg"]
            .as_array()
            .expect("groups")
            .iter()
            .find(|g| g["group"] == name)
            .cloned()
            .unwrap_or_else(|| panic!("no {name} group in {j}"))
    };
    let arms = group("arms");
    let want = 23.0 * 360.0 / f64::from(robot.joints[0].model.position.ticks_per_rev());
    assert!(
        (arms["mean"].as_f64().expect("mean") - want).abs() < 0.01,
        "{arms}"
    );
    assert!(group("legs")["max"].as_f64().expect("max") < 1e-3);
    assert!(j["bas"].is_null(), "no song, no BAS: {j}");
    let wav = dir.join("clicks.wav");
    common::click_song(&wav, 2.0);
    let with_song = json(&eval(&[
        p,
        "--record",
        "--json",
        "--music",
        wav.to_str().expect("path"),
    ]));
    let bas = with_song["bas"]
        .as_f64()
        .expect("the robot's BAS against the song");
    assert!((0.0..=1.0).contains(&bas), "{with_song}");
    let table = eval(&[p, "--record"]);
    assert!(table.status.success(), "{}", stderr(&table));
    assert!(String::from_utf8_lossy(&table.stdout).contains("goals outside the joint limits"));

    // The same file as a dance, and a dance as a recording: each says what to do.
    let o = eval(&[p, "--music", p]);
    assert!(
        !o.status.success() && stderr(&o).contains("pass --record"),
        "{}",
        stderr(&o)
    );
    let dance = fixture("dance_0.npz");
    let o = eval(&[dance.to_str().expect("path"), "--record"]);
    assert!(
        !o.status.success() && stderr(&o).contains("robot recording"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_is_named() {
    let dir = temp_dir("bad");
    let wav = dir.join("clicks.wav");
    common::click_song(&wav, 2.0);
    let w = wav.to_str().expect("path");
    let dance = fixture("dance_0.npz");
    let d = dance.to_str().expect("path");

    let missing = dir.join("nope.npz");
    let o = eval(&[missing.to_str().expect("path"), "--music", w]);
    assert!(
        !o.status.success() && stderr(&o).contains("nope.npz"),
        "{}",
        stderr(&o)
    );

    let o = eval(&[d, "--music", dir.join("nosong.wav").to_str().expect("path")]);
    assert!(
        !o.status.success() && stderr(&o).contains("nosong.wav"),
        "{}",
        stderr(&o)
    );

    let o = eval(&[d]);
    assert!(
        !o.status.success() && stderr(&o).contains("--music"),
        "{}",
        stderr(&o)
    );

    let o = eval(&[d, "--music", w, "--plausibility-threshold=-1"]);
    assert!(!o.status.success() && stderr(&o).contains("plausibility-threshold"));
    let o = eval(&[d, "--music", w, "--length", "0"]);
    assert!(!o.status.success() && stderr(&o).contains("--length 0"));
    let beats = dir.join("beats.txt");
    std::fs::write(&beats, "# seconds\n0.5\n1.0\nsoon\n").expect("beats");
    let o = eval(&[d, "--music", w, "--beats", beats.to_str().expect("path")]);
    assert!(
        !o.status.success()
            && stderr(&o).contains("beats.txt line 4")
            && stderr(&o).contains("'soon'"),
        "{}",
        stderr(&o)
    );

    let other = dir.join("other.npz");
    write(&other, &[("x", Member::F32(&[2], &[1.0, 2.0]))]).expect("npz");
    let o = eval(&[other.to_str().expect("path"), "--music", w]);
    assert!(
        !o.status.success() && stderr(&o).contains("'motion'"),
        "{}",
        stderr(&o)
    );

    // A recording whose goals do not match its times.
    let rec = dir.join("short.npz");
    write(
        &rec,
        &[
            ("t", Member::F32(&[3], &[0.0, 0.01, 0.02])),
            ("goal_ticks", Member::F32(&[2, 1], &[0.0, 1.0])),
        ],
    )
    .expect("npz");
    let o = eval(&[rec.to_str().expect("path"), "--record", "--robot", "op3"]);
    let e = stderr(&o);
    assert!(
        !o.status.success() && e.contains("short.npz") && e.contains("goal_ticks"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
