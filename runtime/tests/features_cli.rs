//! `pamd features` and `pamd beats` end to end: npy and csv output, and clear errors that
//! name the file for missing, empty and non-audio input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use pamd::audio::wav::{WavFormat, write_wav};
use pamd::features::FEATURE_DIM;

fn pamd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pamd"))
        .args(args)
        .output()
        .expect("run pamd")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pamd-features-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

/// Two seconds of clicks at 44.1 kHz stereo: decoding, down-mixing and resampling included.
fn clicks_wav(path: &Path) {
    let rate = 44_100;
    let mut samples = vec![0.0f32; 2 * rate * 2];
    for beat in 0..4 {
        let at = (beat * rate / 2 + rate / 4) * 2;
        for k in 0..200 {
            let v = 0.8 * (k as f32 * 0.7).sin() * (-(k as f32) / 40.0).exp();
            samples[at + 2 * k] = v;
            samples[at + 2 * k + 1] = v;
        }
    }
    write_wav(path, rate as u32, 2, WavFormat::Pcm16, &samples).expect("write wav");
}

#[test]
fn features_to_npy_and_csv() {
    let wav = temp("clicks.wav");
    clicks_wav(&wav);
    let npy = temp("clicks.npy");
    let out = pamd(&[
        "features",
        wav.to_str().unwrap(),
        "-o",
        npy.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let arr = pamd::npy::read(&npy).expect("npy");
    let frames = 1 + 2 * 15360 / 512;
    assert_eq!(arr.shape, vec![frames, FEATURE_DIM]);
    assert!(arr.to_f32().iter().all(|v| v.is_finite()));
    let peaks: Vec<usize> = (0..frames)
        .filter(|&t| arr.to_f32()[t * FEATURE_DIM + 33] == 1.0)
        .collect();
    // Clicks at 0.25 + 0.5 k s, frames 7.5 + 15 k; librosa's picking at 30 fps can mark
    // the frame after a sharp onset too.
    for k in 0..4 {
        let click = 7.5 + 15.0 * k as f64;
        assert!(
            peaks.iter().any(|&p| (p as f64 - click).abs() <= 3.0),
            "click {k}: peaks {peaks:?}"
        );
    }
    assert!(
        peaks
            .iter()
            .all(|&p| (0..4).any(|k| (p as f64 - 7.5 - 15.0 * k as f64).abs() <= 3.0)),
        "{peaks:?}"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("frames") && stderr.contains("wrote"),
        "progress: {stderr}"
    );

    let csv = temp("clicks.csv");
    let out = pamd(&[
        "features",
        wav.to_str().unwrap(),
        "-o",
        csv.to_str().unwrap(),
        "--format",
        "csv",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("onset_env,mfcc_0,") && header.ends_with(",onset_peak,beat"));
    assert_eq!(header.split(',').count(), FEATURE_DIM);
    assert_eq!(lines.clone().count(), frames);
    assert!(lines.all(|l| l.split(',').count() == FEATURE_DIM));
}

#[test]
fn beats_csv_has_a_header_and_rows() {
    let wav = temp("beats.wav");
    clicks_wav(&wav);
    let out = pamd(&["beats", wav.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("time_s,frame,tempo_bpm,confidence"));
    assert!(String::from_utf8_lossy(&out.stderr).contains("first confident beat"));
}

#[test]
fn bad_input_is_a_clear_error_naming_the_file() {
    let missing = temp("missing.wav");
    let empty = temp("empty.wav");
    write_wav(&empty, 44_100, 1, WavFormat::Pcm16, &[]).expect("write empty wav");
    let junk = temp("junk.wav");
    std::fs::write(&junk, b"this is not audio at all, just text").expect("write junk");
    let out_npy = temp("out.npy");
    for (file, cmd) in [
        (&missing, "features"),
        (&empty, "features"),
        (&junk, "features"),
        (&empty, "beats"),
    ] {
        let mut args = vec![cmd, file.to_str().unwrap()];
        if cmd == "features" {
            args.extend(["-o", out_npy.to_str().unwrap()]);
        }
        let out = pamd(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success(),
            "{cmd} {}: should fail",
            file.display()
        );
        assert!(
            stderr.contains(file.to_str().unwrap()),
            "{cmd}: error should name the file: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

/// `pamd beats SONG | head -0`: a reader that closes the pipe ends the command quietly
/// (SIGPIPE), never with a panic from `println!`.
#[test]
fn a_closed_pipe_ends_the_command_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let wav = temp("pipe.wav");
    clicks_wav(&wav);
    let mut child = Command::new(env!("CARGO_BIN_EXE_pamd"))
        .args(["beats", wav.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run pamd");
    // Closed before the song is even decoded, so the first line already meets a closed pipe.
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for pamd");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?} {stderr}",
        out.status
    );
}
