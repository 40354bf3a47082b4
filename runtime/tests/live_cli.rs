//! `pamd live` end to end with the shipped model: a synthesised groove written to a WAV and
//! played as if live, danced on simulated OP3 servos, recorded.

#![allow(clippy::unwrap_used)] // a test: a failed step should fail loudly

use pamd::audio::groove::Groove;
use pamd::audio::wav::{WavFormat, write_wav};
use std::io::Write as _;
use std::path::Path;
use std::process::Command;

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");

/// Whether the shipped model is there (skip with a message if not; with CI set, fail).
fn shipped_model() -> bool {
    let model =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/small/manifest.toml");
    if model.exists() {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but {} is missing",
        model.display()
    );
    let _ = writeln!(
        std::io::stderr(),
        "skipping: needs the shipped model at {}",
        model.display()
    );
    false
}

/// The stderr of `pamd live --robot op3 --sim ARGS --input SONG`, which must fail.
fn refused(args: &[&str], song: &Path) -> String {
    let out = Command::new(PAMD)
        .args(["live", "--robot", "op3", "--sim"])
        .args(args)
        .arg("--input")
        .arg(song)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "pamd live {args:?} ran: {err}");
    err
}

#[test]
fn live_mode_dances_a_file_played_as_live() {
    if !shipped_model() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("pamd-live-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let song = dir.join("groove.wav");
    let groove = Groove {
        bpm: 120.0,
        bars: 4,
        rate_hz: 22_050,
    };
    write_wav(&song, groove.rate_hz, 1, WavFormat::Pcm16, &groove.render()).unwrap();
    let rec = dir.join("live.npz");
    let started = std::time::Instant::now();
    let out = Command::new(PAMD)
        .args(["live", "--robot", "op3", "--sim", "--input"])
        .arg(&song)
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    let ran_s = started.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("danced") && err.contains("tempo"), "{err}");
    // Written to a pipe, the status line is a new line every 5 s, not every half second.
    let status_lines = err.lines().filter(|l| l.contains("| jitter")).count();
    let most = (ran_s / 5.0).floor() as usize;
    assert!(
        (1..=most).contains(&status_lines),
        "{status_lines} status lines in {ran_s:.1} s:\n{err}"
    );
    let r = pamd::motion::io::npz::read(&rec).unwrap();
    let phase = r.get("phase").unwrap().to_f32();
    assert!(
        phase.contains(&1.0) && phase.last() == Some(&2.0),
        "danced, then eased to rest"
    );
    let bad = Command::new(PAMD)
        .args([
            "live",
            "--robot",
            "op3",
            "--sim",
            "--input",
            "/nonexistent.wav",
        ])
        .output()
        .unwrap();
    assert!(
        !bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("/nonexistent.wav")
    );
    // The recording says where in the music the dance began (after the first window).
    let meta = String::from_utf8(r.get("meta").unwrap().bytes().to_vec()).unwrap();
    let meta: serde_json::Value = serde_json::from_str(&meta).unwrap();
    let began = meta["music_at_dance_start_s"].as_f64().unwrap();
    assert!((2.0..8.0).contains(&began), "{meta}");
    // Delay mode cannot keep a delay shorter than a window's look-ahead and the features'.
    let err = refused(&["--mode", "delay", "--delay", "3"], &song);
    assert!(err.contains("--delay must be 4.37 to 60 s"), "{err}");
    // Nor one so long the dance has left the music behind (1e12 s was taken).
    let err = refused(&["--mode", "delay", "--delay", "1e12"], &song);
    assert!(
        err.contains("--delay must be 4.37 to 60 s") && err.contains("got 1000000000000"),
        "{err}"
    );
    // A latency past a second is refused, and so is one that leaves delay mode too short.
    let err = refused(&["--latency-ms", "5000"], &song);
    assert!(err.contains("--latency-ms must be 0 to 1000 ms"), "{err}");
    let err = refused(
        &["--mode", "delay", "--delay", "4.5", "--latency-ms", "500"],
        &song,
    );
    assert!(err.contains("raise --delay"), "{err}");
    // A step count the model's schedule does not have is refused before the music starts.
    let err = refused(&["--steps", "0"], &song);
    assert!(
        err.contains("--steps 0") && err.contains("sampling steps"),
        "{err}"
    );
    let err = refused(&["--guidance=-2"], &song);
    assert!(err.contains("guidance weight -2"), "{err}");
    let err = refused(&["--threads", "0"], &song);
    assert!(err.contains("--threads 0"), "{err}");
    let err = refused(&["--beat-sync-rate=0.5"], &song);
    assert!(
        err.contains("--beat-sync-rate 0.5: expected a rate"),
        "{err}"
    );
}

#[test]
fn demo_runs_the_whole_chain_on_built_in_defaults() {
    if !shipped_model() {
        return;
    }
    let png = std::env::temp_dir().join(format!("pamd-demo-{}.png", std::process::id()));
    let out = Command::new(PAMD)
        .args(["demo", "--bars", "4", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("0 goals outside the joint limits"), "{text}");
    assert!(
        text.contains("tempo found     1"),
        "a tempo was found: {text}"
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
}
