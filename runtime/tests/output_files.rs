//! Files the commands write, through the binary: never an input, an existing file only with
//! `--force`, an unwritable place found before the run, and the old file intact when a run
//! fails. Before, `features song.wav -o song.wav`, `motion convert a.bvh a.bvh` and
//! `--record` onto the input overwrote their inputs, `sim-bus --link FILE` replaced a file
//! with a symlink and deleted it, and `--record /nonexistent/x.npz` failed after the run.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");

fn pamd(args: &[&str]) -> Output {
    Command::new(PAMD).args(args).output().expect("run pamd")
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pamd-output-files-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn assert_refused(out: &Output, says: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "accepted: {err}");
    assert!(err.contains(says), "expected '{says}' in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A short dance as pamd .npz and .bvh, made by the binary from a test file.
fn dances(d: &Path) -> (PathBuf, PathBuf) {
    let npz = d.join("dance.npz");
    let motion = pamd::motion::Motion {
        fps: pamd::motion::Fps::CONTRACT,
        poses: vec![pamd::motion::Pose::standing(); 30],
        contacts: None,
        meta: pamd::motion::Metadata::default(),
    };
    pamd::motion::io::save(&npz, &motion).expect("save npz");
    let bvh = d.join("dance.bvh");
    let out = pamd(&["motion", "convert", s(&npz), s(&bvh)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (npz, bvh)
}

#[test]
fn an_input_is_never_overwritten() {
    let d = dir("inputs");
    let song = d.join("song.wav");
    common::click_song(&song, 2.0);
    let before = std::fs::read(&song).unwrap();
    let out = pamd(&["features", s(&song), "-o", s(&song), "--force"]);
    assert_refused(&out, "is this command's input");
    assert_eq!(std::fs::read(&song).unwrap(), before);

    let (npz, bvh) = dances(&d);
    let bvh_before = std::fs::read(&bvh).unwrap();
    // Another spelling of the same file is the same file.
    let spelled = d.join(".").join("dance.bvh");
    let out = pamd(&["motion", "convert", s(&bvh), s(&spelled), "--force"]);
    assert_refused(&out, "is this command's input");
    assert_eq!(std::fs::read(&bvh).unwrap(), bvh_before);

    let npz_before = std::fs::read(&npz).unwrap();
    let out = pamd(&[
        "play",
        s(&npz),
        "--robot",
        "op3",
        "--sim",
        "--fast",
        "--record",
        s(&npz),
    ]);
    assert_refused(&out, "is this command's input");
    assert_eq!(std::fs::read(&npz).unwrap(), npz_before);
}

#[test]
fn an_existing_output_is_replaced_only_with_force() {
    let d = dir("force");
    let (npz, _) = dances(&d);
    let out_path = d.join("out.bvh");
    std::fs::write(&out_path, b"keep me").unwrap();
    let out = pamd(&["motion", "convert", s(&npz), s(&out_path)]);
    assert_refused(&out, "exists; pass --force");
    assert_eq!(std::fs::read(&out_path).unwrap(), b"keep me");
    let out = pamd(&["motion", "convert", s(&npz), s(&out_path), "--force"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        std::fs::read_to_string(&out_path)
            .unwrap()
            .starts_with("HIERARCHY")
    );
    assert!(
        !d.join("out.partial.bvh").exists(),
        "the partial file was left"
    );
}

#[test]
fn an_unwritable_output_is_found_before_the_run() {
    let d = dir("unwritable");
    let (npz, _) = dances(&d);
    let out = pamd(&[
        "play",
        s(&npz),
        "--robot",
        "op3",
        "--sim",
        "--record",
        "/nonexistent/x.npz",
    ]);
    assert_refused(&out, "the folder /nonexistent does not exist");
    // Refused before the dance: nothing was played.
    assert!(String::from_utf8_lossy(&out.stdout).is_empty());
}

#[test]
fn sim_bus_link_never_replaces_a_file() {
    let d = dir("link");
    let file = d.join("ttyDXL");
    std::fs::write(&file, b"my notes").unwrap();
    let out = pamd(&["sim-bus", "--pty", "--link", s(&file)]);
    assert_refused(&out, "is not a symlink; refusing to replace it");
    assert_eq!(std::fs::read(&file).unwrap(), b"my notes");

    // A new link is made, and removed when the server stops.
    let link = d.join("ttyNEW");
    let mut child = Command::new(PAMD)
        .args(["sim-bus", "--pty", "--ids", "1", "--link", s(&link)])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start sim-bus");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert_eq!(std::fs::read_link(&link).unwrap(), Path::new(line.trim()));
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    child.wait().unwrap();
    assert!(
        std::fs::symlink_metadata(&link).is_err(),
        "the link was left"
    );
}
