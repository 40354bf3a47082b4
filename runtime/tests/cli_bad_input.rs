//! Bad input at the command line: a clear message naming what is wrong, a non-zero exit,
//! and never a panic.

mod common;

use std::process::{Command, Output};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");

/// Three simulated servos on a pty, with `extra` options.
fn sim_bus(extra: &[&str]) -> common::SimBusServer {
    let mut args = vec!["--ids", "1-3"];
    args.extend_from_slice(extra);
    common::sim_bus(&args)
}

fn pamd(args: &[&str]) -> Output {
    Command::new(PAMD).args(args).output().expect("run pamd")
}

fn assert_fails_with(out: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "expected failure, got success; stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    assert!(stderr.contains(needle), "stderr lacks '{needle}': {stderr}");
}

#[test]
fn unknown_register_name_is_named() {
    let sim = sim_bus(&["--no-pacing"]);
    let out = pamd(&["bus", "--port", &sim.path, "read", "1", "goal_postion"]);
    assert_fails_with(&out, "no register named 'goal_postion'");
}

/// `bus read 1 99999` said "no register named '99999'"; an address is named as an address.
#[test]
fn an_address_past_the_table_is_named_as_an_address() {
    let sim = sim_bus(&["--no-pacing"]);
    let out = pamd(&["bus", "--port", &sim.path, "read", "1", "99999"]);
    assert_fails_with(&out, "no register starting at address 99999");
}

/// `bus ping` took ids up to 255 where robot files stop at 252 (253 reserved, 254 broadcast).
#[test]
fn servo_ids_past_252_are_refused_by_every_bus_command() {
    for args in [
        vec!["bus", "--port", "/dev/null", "ping", "253"],
        vec!["bus", "--port", "/dev/null", "read", "255", "goal_position"],
        vec![
            "bus",
            "--port",
            "/dev/null",
            "write",
            "254",
            "goal_position",
            "0",
        ],
    ] {
        let out = pamd(&args);
        assert_fails_with(&out, "is not a servo id (0..=252)");
    }
}

/// `play --port DEV --fast` ignored `--fast` and played on the wall clock.
#[test]
fn fast_without_sim_is_refused() {
    let out = pamd(&[
        "play",
        "x.npz",
        "--robot",
        "op3",
        "--port",
        "/dev/null",
        "--fast",
    ]);
    assert_fails_with(&out, "--fast runs on simulated time and needs --sim");
}

#[test]
fn missing_port_is_named() {
    let out = pamd(&["bus", "--port", "/dev/ttyUSB-does-not-exist", "scan"]);
    assert_fails_with(&out, "cannot open serial port /dev/ttyUSB-does-not-exist");
}

#[test]
fn a_port_with_no_servos_says_so() {
    let sim = sim_bus(&["--vanish", "1-3"]);
    let out = pamd(&["bus", "--port", &sim.path, "scan", "--ids", "0-5"]);
    assert_fails_with(&out, "nothing answered");
}

#[test]
fn corrupted_replies_are_reported_as_such() {
    let sim = sim_bus(&["--corrupt-rate", "1"]);
    let out = pamd(&["bus", "--port", &sim.path, "ping", "2"]);
    assert_fails_with(&out, "corrupted reply");
}

#[test]
fn garbage_on_the_line_is_survived() {
    // A "device" that answers every request with bytes that are not a packet.
    let pty = nix::pty::openpty(None, None).expect("pty");
    let path = nix::unistd::ttyname(&pty.slave).expect("slave path");
    let mut master = std::fs::File::from(pty.master);
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let noise = std::thread::spawn(move || {
        use std::io::{Read, Write};
        let mut buf = [0u8; 256];
        let mut x: u32 = 0x1234_5678;
        while !flag.load(Ordering::Relaxed) {
            let Ok(n) = master.read(&mut buf) else { break };
            for b in &mut buf[..n.max(32)] {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                *b = if x.is_multiple_of(7) { 0xFF } else { x as u8 };
            }
            if master.write_all(&buf[..n.max(32)]).is_err() {
                break;
            }
        }
    });
    let out = pamd(&[
        "bus",
        "--port",
        &path.to_string_lossy(),
        "--timeout-ms",
        "5",
        "ping",
        "1",
    ]);
    assert_fails_with(&out, "servo 1");
    let out = pamd(&[
        "bus",
        "--port",
        &path.to_string_lossy(),
        "--protocol",
        "dxl1",
        "--timeout-ms",
        "5",
        "ping",
        "1",
    ]);
    assert_fails_with(&out, "servo 1");
    stop.store(true, Ordering::Relaxed);
    drop(pty.slave);
    let _ = noise.join();
}

#[test]
fn bad_arguments_name_the_argument() {
    assert_fails_with(
        &pamd(&["bus", "--port", "/dev/null", "--protocol", "can", "scan"]),
        "'can'",
    );
    assert_fails_with(
        &pamd(&["sim-bus", "--pty", "--model", "XM999"]),
        "unknown servo model 'XM999'",
    );
    assert_fails_with(
        &pamd(&[
            "sim-bus",
            "--pty",
            "--protocol",
            "sts",
            "--model",
            "XM430-W350",
        ]),
        "speaks dxl2",
    );
    assert_fails_with(
        &pamd(&["sim-bus", "--pty", "--ids", "300"]),
        "not a servo id",
    );
}
