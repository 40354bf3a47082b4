//! `pamd calibrate-latency` end to end on the simulated servos: the click track heard through
//! the live audio path, the swing played by the output loop, the read-back's turns timed.
//! An output delay injected into every servo is measured back.

use std::process::{Command, Output};

fn pamd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pamd"))
        .args(args)
        .output()
        .expect("run pamd")
}

/// The median latency the command printed, ms.
fn measured_ms(out: &Output) -> f64 {
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "pamd failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .find(|l| l.contains("turned a median"))
        .unwrap_or_else(|| panic!("no measurement in: {stdout}"));
    let ms = line
        .split("turned a median ")
        .nth(1)
        .and_then(|rest| rest.split(" ms").next())
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("unreadable: {line}"));
    assert!(
        stdout.contains(&format!("--latency-ms {ms:.0}")),
        "it says what to give pamd live: {stdout}"
    );
    ms
}

#[test]
fn an_injected_output_delay_is_measured_back() {
    let dir = std::env::temp_dir().join(format!("pamd-latency-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let clicks = dir.join("clicks.wav");
    let clicks = clicks.to_str().unwrap();
    let out = pamd(&[
        "calibrate-latency",
        "--robot",
        "op3",
        "--write-clicks",
        clicks,
    ]);
    assert!(out.status.success(), "{out:?}");
    // Without a delay: the loop's tick, the bus and the simulated motors' own lag.
    let base = measured_ms(&pamd(&["calibrate-latency", "--robot", "op3", "--sim"]));
    assert!(
        (0.0..80.0).contains(&base),
        "{base} ms with no delay injected"
    );
    // The written track heard as a file, 150 ms of output delay in every servo.
    let lagged = measured_ms(&pamd(&[
        "calibrate-latency",
        "--robot",
        "op3",
        "--sim",
        "--input",
        clicks,
        "--sim-lag-ms",
        "150",
    ]));
    let found = lagged - base;
    assert!(
        (found - 150.0).abs() <= 20.0,
        "150 ms injected, {found:.1} ms measured ({lagged} - {base})"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_joint_it_does_not_have_is_named_with_the_ones_it_has() {
    let out = pamd(&[
        "calibrate-latency",
        "--robot",
        "op3",
        "--sim",
        "--joint",
        "tail",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--joint tail") && err.contains("head_pan"),
        "{err}"
    );
    let out = pamd(&["calibrate-latency", "--robot", "op3"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--port"));
}
