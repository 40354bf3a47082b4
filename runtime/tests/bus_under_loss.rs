//! `pamd bus` against `pamd sim-bus` faults through the binary: retries that retry, a watch
//! that shows the servos that answered, and hardware error bits shown and named.

mod common;

use common::sim_bus;
use std::process::{Command, Output};

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");

fn pamd(args: &[&str]) -> Output {
    Command::new(PAMD).args(args).output().expect("run pamd")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Before: scan forced one try whatever `--retries` said, and found 12–16 of 19 at 30 % loss.
#[test]
fn scan_retries_find_every_servo_on_a_lossy_bus() {
    let sim = sim_bus(&["--robot", "op3", "--drop-rate", "0.3", "--seed", "7"]);
    let out = pamd(&[
        "bus",
        "--port",
        &sim.path,
        "--retries",
        "10",
        "scan",
        "--ids",
        "1-22",
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let found = stdout.lines().skip(1).count();
    assert_eq!(found, 20, "{stdout}");
}

/// Before: one servo missing from a read printed no row at all.
#[test]
fn watch_shows_the_servos_that_answered_and_marks_the_rest() {
    let sim = sim_bus(&["--ids", "1-3", "--vanish", "2", "--no-pacing"]);
    let out = pamd(&[
        "bus",
        "--port",
        &sim.path,
        "--model",
        "XM430-W350",
        "watch",
        "--ids",
        "1-3",
        "--count",
        "5",
        "--rate",
        "50",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    let rows: Vec<Vec<&str>> = stdout
        .lines()
        .skip(1)
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), 5, "{stdout}");
    for row in rows {
        assert_eq!(row.len(), 3, "{stdout}");
        assert!(
            row[0].parse::<i32>().is_ok() && row[2].parse::<i32>().is_ok(),
            "{stdout}"
        );
        assert_eq!(row[1], "--", "{stdout}");
    }
}

/// Before: an overload bit was counted and never shown.
#[test]
fn hardware_error_bits_are_shown_and_named() {
    let sim = sim_bus(&["--ids", "1-3", "--overload", "2", "--no-pacing"]);
    let out = pamd(&[
        "bus", "--port", &sim.path, "watch", "--ids", "1-3", "--count", "3", "--rate", "50",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    let stderr = text(&out.stderr);
    let row = stdout.lines().nth(1).expect("a row");
    assert!(
        row.split_whitespace()
            .nth(1)
            .is_some_and(|v| v.ends_with('!')),
        "{stdout}"
    );
    assert_eq!(
        stderr
            .matches("servo 2 reports: overload error (hardware_error_status 0x20)")
            .count(),
        1,
        "named once, not every row: {stderr}"
    );
    let ping = pamd(&["bus", "--port", &sim.path, "ping", "2"]);
    assert!(
        text(&ping.stdout).contains("hardware errors: overload error"),
        "{}",
        text(&ping.stdout)
    );
    let healthy = pamd(&["bus", "--port", &sim.path, "ping", "1"]);
    assert!(text(&healthy.stdout).contains("hardware errors: none"));
}
