//! `pamd play` end to end: a dance file made here, played in-process on simulated servos,
//! over a pty to `pamd sim-bus --robot`, stopped by Ctrl-C, and cut off by a dying bus.

#![allow(clippy::unwrap_used)] // a test: a failed step should fail loudly

use glam::Quat;
use pamd::motion::io::npz;
use pamd::motion::{Fps, Metadata, Motion, Pose};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pamd-play-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Four seconds of arms waving and knees bouncing, saved as a pamd .npz.
fn dance_file() -> PathBuf {
    let path = temp("wave.npz");
    if path.exists() {
        return path;
    }
    let poses = (0..120)
        .map(|f| {
            let t = f as f32 / 30.0;
            let s = (std::f32::consts::TAU * t).sin();
            let mut p = Pose::standing();
            p.rotations[16] = Quat::from_rotation_z(-1.2 + 0.8 * s);
            p.rotations[17] = Quat::from_rotation_z(1.2 + 0.8 * s);
            p.rotations[4] = Quat::from_rotation_x(0.3 + 0.2 * s);
            p.rotations[5] = Quat::from_rotation_x(0.3 + 0.2 * s);
            p
        })
        .collect();
    let motion = Motion {
        fps: Fps::CONTRACT,
        poses,
        contacts: None,
        meta: Metadata::default(),
    };
    pamd::motion::io::save(&path, &motion).unwrap();
    path
}

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(PAMD).args(args).output().expect("run pamd");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn recording(path: &Path) -> npz::Npz {
    npz::read(path).expect("the recording is an npz")
}

#[test]
fn plays_in_process_and_records_what_was_sent() {
    let dance = dance_file();
    let rec = temp("sim.npz");
    let (ok, out, err) = run(&[
        "play",
        dance.to_str().unwrap(),
        "--robot",
        "op3",
        "--sim",
        "--fast",
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("loop jitter") && out.contains("tracking"),
        "{out}"
    );
    let r = recording(&rec);
    let t = r.get("t").unwrap();
    let goals = r.get("goal_ticks").unwrap();
    assert_eq!(goals.shape, vec![t.shape[0], 20]);
    let phase = r.get("phase").unwrap().to_f32();
    // Soft start, dance, then the ease to rest, in that order.
    assert_eq!(phase.first(), Some(&0.0));
    assert!(phase.windows(2).all(|w| w[1] >= w[0]));
    assert_eq!(phase.last(), Some(&2.0));
    let dance_ticks = phase.iter().filter(|&&p| p == 1.0).count();
    // 120 frames at 30 fps last 119/30 s: ticks 0 ..= floor(396.7) at 100 Hz.
    assert_eq!(dance_ticks, 397);
    let present = r.get("present_rad").unwrap().to_f32();
    assert!(present.iter().all(|v| v.is_finite()));
    assert!(
        !temp("sim.partial.npz").exists(),
        "the partial file was left"
    );
}

struct Served(Child, String);

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn sim_bus(robot: &str) -> Served {
    sim_bus_with(robot, &[])
}

/// `pamd sim-bus` for `robot` with fault options.
fn sim_bus_with(robot: &str, faults: &[&str]) -> Served {
    let mut child = Command::new(PAMD)
        .args(["sim-bus", "--pty", "--robot", robot])
        .args(faults)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start pamd sim-bus");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    Served(child, line.trim().to_string())
}

#[test]
fn plays_over_a_pty_on_each_protocol() {
    let dance = dance_file();
    for robot in ["op3", "poppy_humanoid", "sts3215_humanoid"] {
        let served = sim_bus(robot);
        let (ok, out, err) = run(&[
            "play",
            dance.to_str().unwrap(),
            "--robot",
            robot,
            "--port",
            &served.1,
            "--seconds",
            "1.5",
        ]);
        assert!(ok, "{robot}: {err}");
        assert!(out.contains("bus failures  0 writes"), "{robot}: {out}");
    }
}

/// Balanced legs need link masses: a robot file without them is refused by name, before
/// anything moves.
#[test]
fn balance_legs_without_masses_are_refused() {
    let dance = dance_file();
    let (ok, _, err) = run(&[
        "play",
        dance.to_str().unwrap(),
        "--robot",
        "sts3215_humanoid",
        "--sim",
        "--fast",
        "--legs",
        "balance",
    ]);
    assert!(!ok);
    assert!(
        err.contains("sts3215_humanoid") && err.contains("[mass]"),
        "{err}"
    );
}

#[test]
fn ctrl_c_eases_to_rest_and_turns_torque_off() {
    let dance = dance_file();
    let rec = temp("stopped.npz");
    let child = Command::new(PAMD)
        .args([
            "play",
            dance.to_str().unwrap(),
            "--robot",
            "op3",
            "--sim",
            "--record",
            rec.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("stopped by signal"), "{err}");
    let r = recording(&rec);
    let phase = r.get("phase").unwrap().to_f32();
    assert_eq!(phase.last(), Some(&2.0), "ended easing to rest");
    // The last goals are the rest pose.
    let robot = pamd::robot::load("op3").unwrap();
    let goals = r.get("goal_rad").unwrap().to_f32();
    let last = &goals[goals.len() - 20..];
    for (g, j) in last.iter().zip(&robot.joints) {
        assert!((g - j.rest.to_radians().0).abs() < 0.01, "{}: {g}", j.name);
    }
}

/// `--record` streams to NAME.partial.npz: a run killed outright (no signal handler runs)
/// still leaves what it recorded up to the last second, readable as a recording.
#[test]
fn a_killed_run_leaves_what_it_recorded() {
    let dance = dance_file();
    let rec = temp("killed.npz");
    let partial = temp("killed.partial.npz");
    let mut child = Command::new(PAMD)
        .args([
            "play",
            dance.to_str().unwrap(),
            "--robot",
            "op3",
            "--sim",
            "--record",
            rec.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(3500));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        !rec.exists(),
        "a killed run cannot have finished its recording"
    );
    let got = pamd::eval::tracking::read_recording(&partial).expect("the partial file reads");
    // 3.5 s at 100 Hz, less up to a second not yet written.
    assert!(got.t_s.len() >= 200, "{} rows", got.t_s.len());
    assert!(got.t_s.windows(2).all(|w| w[1] > w[0]));
    assert_eq!(got.joints, 20);
    assert_eq!(got.robot.as_deref(), Some("op3"));
    assert!(got.goal_rad.iter().all(|g| g.is_finite()));
    let (ok, out, err) = run(&["eval", partial.to_str().unwrap(), "--record"]);
    assert!(ok, "{err}");
    assert!(!out.is_empty());
}

#[test]
fn a_bus_that_dies_is_a_fault_not_a_hang() {
    let dance = dance_file();
    let mut served = sim_bus("op3");
    let port = served.1.clone();
    let player = std::thread::spawn(move || {
        run(&[
            "play",
            dance.to_str().unwrap(),
            "--robot",
            "op3",
            "--port",
            &port,
        ])
    });
    std::thread::sleep(Duration::from_millis(2500));
    let _ = served.0.kill();
    let (ok, _, err) = player.join().unwrap();
    assert!(!ok);
    // Writes into a pty nobody reads may still succeed; the silence is found either way.
    assert!(
        err.contains("the bus took no goals") || err.contains("the bus lost"),
        "{err}"
    );
    assert!(err.contains("turned torque off"), "{err}");
}

#[test]
fn a_lossy_bus_keeps_the_dance_on_time() {
    // Before: 5 % lost replies made a 4 s dance take over four times as long, exit 0.
    let dance = dance_file();
    let served = sim_bus_with("op3", &["--drop-rate", "0.05"]);
    let rec = temp("lossy.npz");
    let (ok, out, err) = run(&[
        "play",
        dance.to_str().unwrap(),
        "--robot",
        "op3",
        "--port",
        &served.1,
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("replies lost"), "{out}");
    let r = recording(&rec);
    let t = r.get("t").unwrap().to_f32();
    let phase = r.get("phase").unwrap().to_f32();
    let first = phase.iter().position(|&p| p == 1.0).unwrap();
    let last = phase.iter().rposition(|&p| p == 1.0).unwrap();
    let span = t[last] - t[first];
    // The file is 119 frames at 30 fps.
    assert!(
        (span - 119.0 / 30.0).abs() < 0.5,
        "the dance took {span:.2} s"
    );
}

#[test]
fn an_overloaded_servo_stops_the_dance_and_is_named() {
    // Before: the servo sat at torque off, its goals climbed away, exit 0.
    let dance = dance_file();
    let served = sim_bus_with("op3", &["--overload", "5"]);
    let (ok, out, err) = run(&[
        "play",
        dance.to_str().unwrap(),
        "--robot",
        "op3",
        "--port",
        &served.1,
    ]);
    assert!(!ok, "{out}");
    assert!(
        err.contains("servo 5 (r_el) reported a hardware error: overload error"),
        "{err}"
    );
    assert!(err.contains("turned torque off"), "{err}");
}

/// Before: a missing --music file was warned about as an audio device problem, and the dance
/// went on without it.
#[test]
fn a_missing_music_file_is_named_not_blamed_on_the_sound_card() {
    let dance = dance_file();
    let (ok, out, err) = run(&[
        "play",
        dance.to_str().unwrap(),
        "--robot",
        "op3",
        "--sim",
        "--music",
        "/nonexistent/song.flac",
    ]);
    assert!(!ok, "{out}");
    assert!(err.contains("--music /nonexistent/song.flac"), "{err}");
    assert!(!err.contains("audio output"), "{err}");
    assert!(out.is_empty(), "played: {out}");
}

#[test]
fn bad_input_names_what_is_wrong() {
    let missing = run(&["play", "/nonexistent/dance.npz", "--robot", "op3", "--sim"]);
    assert!(
        !missing.0 && missing.2.contains("/nonexistent/dance.npz"),
        "{}",
        missing.2
    );
    let robot = run(&[
        "play",
        dance_file().to_str().unwrap(),
        "--robot",
        "r2d2",
        "--sim",
    ]);
    assert!(!robot.0 && robot.2.contains("r2d2"), "{}", robot.2);
    let neither = run(&["play", dance_file().to_str().unwrap(), "--robot", "op3"]);
    assert!(!neither.0 && neither.2.contains("--port"), "{}", neither.2);
    let rate = run(&[
        "play",
        dance_file().to_str().unwrap(),
        "--robot",
        "op3",
        "--sim",
        "--rate",
        "0",
    ]);
    assert!(!rate.0 && rate.2.contains("rate"), "{}", rate.2);
    assert!(!missing.2.contains("panicked") && !robot.2.contains("panicked"));
}
