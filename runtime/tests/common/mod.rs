//! Helpers shared by the integration tests.
#![allow(dead_code)]

// Skip notes go straight to the stderr handle: libtest captures `eprintln!` of a passing
// test, and a skip must show in the run's output.
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use pamd::audio::wav::{WavFormat, write_wav};

/// A path under `../shared` (the project's test material), or `None` with a skip message.
///
/// With `CI` set a missing path is a failure: CI always has the shared data.
/// `PAMD_SHARED` overrides where the shared folder is.
pub fn shared_data(relative: &str, test: &str) -> Option<PathBuf> {
    let root = std::env::var_os("PAMD_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"));
    let path = root.join(relative);
    if path.exists() {
        return Some(path);
    }
    if std::env::var_os("CI").is_some() {
        panic!("{test}: CI is set but {} is missing", path.display());
    }
    let _ = writeln!(
        std::io::stderr(),
        "skipping {test}: needs {} (the project's shared test data; set PAMD_SHARED to point elsewhere)",
        path.display()
    );
    None
}

/// The dance-with-melody folder, if present.
pub fn dance_with_melody(test: &str) -> Option<PathBuf> {
    shared_data("data/dance-with-melody", test)
}

/// The shipped model folder (`models/small`, or `PAMD_MODEL`), or `None` with a skip
/// message when its manifest is absent.
pub fn shipped_model(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("PAMD_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(pamd::model::default_dir);
    if dir.join("manifest.toml").exists() {
        return Some(dir);
    }
    let _ = writeln!(
        std::io::stderr(),
        "skipping {test}: no model at {} (models/ exports it; PAMD_MODEL points elsewhere)",
        dir.display()
    );
    None
}

/// Clicks at 120 BPM over a low tone: music with beats, made here.
pub fn click_song(path: &Path, seconds: f64) {
    let rate = 22050u32;
    let n = (seconds * rate as f64) as usize;
    let samples: Vec<f32> = (0..n)
        .map(|i| {
            let t = i as f64 / rate as f64;
            let beat = (t * 2.0).fract();
            let click = if beat < 0.02 {
                (1.0 - beat / 0.02) * (t * 3000.0 * std::f64::consts::TAU).sin()
            } else {
                0.0
            };
            (0.2 * (t * 110.0 * std::f64::consts::TAU).sin() + 0.6 * click) as f32
        })
        .collect();
    write_wav(path, rate, 1, WavFormat::Pcm16, &samples).expect("write wav");
}

/// The General MIDI soundfont fluidsynth renders mma grooves with (timgm6mb-soundfont).
pub const SOUNDFONT: &str = "/usr/share/sounds/sf2/TimGM6mb.sf2";

/// Whether mma, fluidsynth and the soundfont are there (a failure with `CI` set).
pub fn groove_tools(test: &str) -> bool {
    let runs = |cmd: &str, arg: &str| Command::new(cmd).arg(arg).output().is_ok();
    if runs("mma", "-v") && runs("fluidsynth", "--version") && Path::new(SOUNDFONT).exists() {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "{test}: CI is set but mma, fluidsynth or {SOUNDFONT} is missing"
    );
    let _ = writeln!(
        std::io::stderr(),
        "skipping {test}: needs mma, fluidsynth and timgm6mb-soundfont"
    );
    false
}

/// Renders `bars` bars of `style` at `bpm`; returns the MIDI and WAV paths.
pub fn render_groove(dir: &Path, style: &str, bpm: u32, bars: usize) -> (PathBuf, PathBuf) {
    let chords = ["C", "Am", "F", "G"];
    // A fixed seed: mma randomises timing and velocity, and the test must be repeatable.
    let mut song = format!("RndSeed 7\nTempo {bpm}\nGroove {style}\n");
    for i in 0..bars {
        song += &format!("{} {}\n", i + 1, chords[i % 4]);
    }
    let mma = dir.join(format!("{style}.mma"));
    std::fs::write(&mma, song).expect("write mma");
    let (mid, wav) = (mma.with_extension("mid"), mma.with_extension("wav"));
    let out = Command::new("mma")
        .arg(&mma)
        .arg("-f")
        .arg(&mid)
        .output()
        .expect("mma");
    assert!(
        out.status.success() && mid.exists(),
        "mma: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = Command::new("fluidsynth")
        .args(["-ni", "-F"])
        .arg(&wav)
        .args(["-r", "44100", SOUNDFONT])
        .arg(&mid)
        .output()
        .expect("fluidsynth");
    assert!(
        out.status.success() && wav.exists(),
        "fluidsynth: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (mid, wav)
}

/// Every joint of `robot` swinging `amplitude_rad` around its rest angle at `hz`, for
/// `seconds` at 30 fps: a dance whose every joint moves, made here.
pub fn swing(
    robot: &pamd::robot::Robot,
    seconds: f64,
    amplitude_rad: f32,
    hz: f32,
) -> pamd::retarget::RobotTrajectory {
    let fps = pamd::motion::Fps::CONTRACT;
    let frames = (seconds * fps.get()) as usize + 1;
    let columns: Vec<Vec<f32>> = robot
        .joints
        .iter()
        .map(|j| {
            (0..frames)
                .map(|f| {
                    let t = f as f32 / fps.get() as f32;
                    j.rest.to_radians().0 + amplitude_rad * (std::f32::consts::TAU * hz * t).sin()
                })
                .collect()
        })
        .collect();
    let names = robot.joints.iter().map(|j| j.name.clone()).collect();
    pamd::retarget::RobotTrajectory::from_columns(fps, names, &columns)
}

/// A `pamd sim-bus --pty` server, killed when dropped; `path` is its device.
pub struct SimBusServer {
    child: std::process::Child,
    /// The pty's path, as the server printed it.
    pub path: String,
}

impl Drop for SimBusServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Start `pamd sim-bus --pty` with `args` and wait for its device path.
pub fn sim_bus(args: &[&str]) -> SimBusServer {
    use std::io::BufRead;
    let mut child = Command::new(env!("CARGO_BIN_EXE_pamd"))
        .args(["sim-bus", "--pty"])
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start pamd sim-bus");
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().expect("piped stdout"))
        .read_line(&mut line)
        .expect("device path line");
    SimBusServer {
        child,
        path: line.trim().to_string(),
    }
}
