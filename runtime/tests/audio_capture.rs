//! The real cpal (ALSA) capture path, without a sound card: an ALSA `file` plugin PCM reads
//! a tone the test wrote from its `infile`, over the `null` PCM, and cpal captures it by
//! name. alsa-lib reads the test's configuration through ALSA_CONFIG_PATH, which is set only
//! for child processes (the `pamd` binary, or this test binary re-run on one ignored test),
//! so no test changes its own environment.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use pamd::audio::decode::decode_mono;
use pamd::audio::{AudioError, CaptureSource, LiveAudio, LiveStatus};

/// The system's alsa.conf (package libasound2-data, installed with libasound2-dev).
const SYSTEM_ALSA_CONF: &str = "/usr/share/alsa/alsa.conf";
/// The test tone: frequency and amplitude of the raw S16 samples the file plugin reads.
const TONE_HZ: f64 = 1234.0;
const TONE_AMPLITUDE: f64 = 0.4;
const TONE_RATE: u32 = 44100;
/// Set in the child runs of this binary.
const CHILD_ENV: &str = "PAMD_AUDIO_CAPTURE_CHILD";

struct AlsaSetup {
    dir: PathBuf,
    config: PathBuf,
    empty_config: PathBuf,
}

/// Write the tone and the ALSA configurations; `None` (a skip) where alsa-lib's own
/// configuration is missing and CI is unset.
fn alsa_setup(test: &str) -> Option<AlsaSetup> {
    if !Path::new(SYSTEM_ALSA_CONF).exists() {
        assert!(
            std::env::var_os("CI").is_none(),
            "{test}: CI is set but {SYSTEM_ALSA_CONF} is missing (apt package libasound2-dev)"
        );
        let _ = writeln!(
            std::io::stderr(),
            "skipping {test}: needs {SYSTEM_ALSA_CONF} (apt-get install libasound2-dev)"
        );
        return None;
    }
    let dir = std::env::temp_dir().join(format!("pamd-alsa-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let raw = dir.join("tone.raw");
    let frames = TONE_RATE as usize * 4;
    let mut bytes = Vec::with_capacity(frames * 2);
    for i in 0..frames {
        let t = i as f64 / f64::from(TONE_RATE);
        let v = (TONE_AMPLITUDE * (2.0 * std::f64::consts::PI * TONE_HZ * t).sin() * 32767.0)
            .round() as i16;
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(&raw, &bytes).expect("tone");
    // `plug` converts whatever configuration cpal opens to what the file holds.
    let config = dir.join("asound.conf");
    std::fs::write(
        &config,
        format!(
            "<{SYSTEM_ALSA_CONF}>\n\
             pcm.pamd_tone_raw {{\n\
                 type file\n\
                 slave.pcm \"null\"\n\
                 file \"/dev/null\"\n\
                 infile \"{}\"\n\
                 format \"raw\"\n\
             }}\n\
             pcm.pamd_tone {{\n\
                 type plug\n\
                 slave {{ pcm \"pamd_tone_raw\" format S16_LE rate {TONE_RATE} channels 1 }}\n\
                 hint {{ show on description \"pamd test tone\" }}\n\
             }}\n",
            raw.display()
        ),
    )
    .expect("config");
    let empty_config = dir.join("empty.conf");
    std::fs::write(&empty_config, "").expect("empty config");
    Some(AlsaSetup {
        dir,
        config,
        empty_config,
    })
}

fn pamd(config: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pamd"))
        .args(args)
        .env("ALSA_CONFIG_PATH", config)
        .output()
        .expect("run pamd")
}

/// Re-run this test binary on one ignored test, with ALSA_CONFIG_PATH set.
fn child(test: &str, config: &Path) -> Output {
    Command::new(std::env::current_exe().expect("test binary"))
        .args([
            "--ignored",
            "--exact",
            test,
            "--nocapture",
            "--test-threads=1",
        ])
        .env("ALSA_CONFIG_PATH", config)
        .env(CHILD_ENV, "1")
        .output()
        .expect("run child test")
}

fn assert_child_passed(out: &Output, test: &str) {
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{test} failed in the child:\n{text}");
    assert!(
        text.contains("1 passed"),
        "{test} did not run in the child:\n{text}"
    );
}

/// Frequency (by a fine scan of the single-bin DFT around the tone) and amplitude of `x`.
fn tone_of(x: &[f32], rate_hz: u32) -> (f64, f64) {
    let power = |f: f64| {
        let w = 2.0 * std::f64::consts::PI * f / f64::from(rate_hz);
        let (mut re, mut im) = (0.0, 0.0);
        for (i, &s) in x.iter().enumerate() {
            let (sn, cs) = (w * i as f64).sin_cos();
            re += f64::from(s) * cs;
            im += f64::from(s) * sn;
        }
        (re * re + im * im).sqrt() * 2.0 / x.len() as f64
    };
    let mut best = (0.0, 0.0);
    let mut f = 200.0;
    while f < 7000.0 {
        let a = power(f);
        if a > best.1 {
            best = (f, a);
        }
        f += 25.0;
    }
    let mut f = best.0 - 25.0;
    while f < best.0 + 25.0 {
        let a = power(f);
        if a > best.1 {
            best = (f, a);
        }
        f += 0.5;
    }
    best
}

fn check_tone(x: &[f32], rate_hz: u32) {
    let (f, a) = tone_of(x, rate_hz);
    assert!(
        (f - TONE_HZ).abs() <= 2.0,
        "captured tone at {f} Hz, wrote {TONE_HZ} Hz"
    );
    let db = 20.0 * (a / TONE_AMPLITUDE).log10();
    assert!(db.abs() < 0.5, "captured amplitude {a} ({db:.2} dB off)");
    assert!(x.iter().all(|s| s.is_finite()));
}

#[test]
fn cli_records_the_tone_through_cpal_and_alsa() {
    let Some(setup) = alsa_setup("cli") else {
        return;
    };
    let listed = pamd(&setup.config, &["audio", "devices"]);
    let listing = String::from_utf8_lossy(&listed.stdout);
    assert!(listed.status.success(), "{listing}");
    assert!(
        listing.contains("pamd_tone "),
        "device not listed:\n{listing}"
    );

    let out_wav = setup.dir.join("captured.wav");
    let out_str = out_wav.to_str().expect("utf-8 path");
    let rec = pamd(
        &setup.config,
        &[
            "audio",
            "record",
            "--device",
            "pamd_tone",
            "--seconds",
            "0.5",
            "-o",
            out_str,
        ],
    );
    assert!(
        rec.status.success(),
        "{}",
        String::from_utf8_lossy(&rec.stderr)
    );
    let d = decode_mono(&out_wav).expect("captured wav");
    assert_eq!(d.info.sample_rate_hz, 15360);
    assert_eq!(d.samples.len(), 7680);
    check_tone(&d.samples[512..], 15360);
}

#[test]
fn cli_device_choice_by_substring_must_be_unique() {
    let Some(setup) = alsa_setup("substring") else {
        return;
    };
    let out = setup.dir.join("x.wav");
    let out = out.to_str().expect("utf-8 path");
    // "tone" is in both pamd_tone and pamd_tone_raw.
    let rec = pamd(
        &setup.config,
        &["audio", "record", "-d", "tone", "-s", "0.1", "-o", out],
    );
    let err = String::from_utf8_lossy(&rec.stderr);
    assert!(!rec.status.success());
    assert!(err.contains("matches several input devices"), "{err}");
    assert!(
        err.contains("pamd_tone_raw") && err.contains("pamd_tone"),
        "{err}"
    );
    // "_raw" is in one name only.
    let rec = pamd(
        &setup.config,
        &["audio", "record", "-d", "TONE_RAW", "-s", "0.1", "-o", out],
    );
    assert!(
        rec.status.success(),
        "{}",
        String::from_utf8_lossy(&rec.stderr)
    );
    let rec = pamd(
        &setup.config,
        &[
            "audio", "record", "-d", "nothing", "-s", "0.1", "-o", out, "--force",
        ],
    );
    let err = String::from_utf8_lossy(&rec.stderr);
    assert!(!rec.status.success());
    assert!(err.contains("no input device matches 'nothing'"), "{err}");
}

#[test]
fn cli_without_a_device_says_so_and_does_not_panic() {
    let Some(setup) = alsa_setup("none") else {
        return;
    };
    let out = setup.dir.join("x.wav");
    let out = out.to_str().expect("utf-8 path");
    for args in [
        vec!["audio", "record", "-s", "0.1", "-o", out],
        vec!["audio", "record", "-d", "pamd_tone", "-s", "0.1", "-o", out],
    ] {
        let rec = pamd(&setup.empty_config, &args);
        let err = String::from_utf8_lossy(&rec.stderr);
        assert_eq!(rec.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("no audio input device"), "{args:?}: {err}");
        assert!(err.contains("pamd audio devices"), "advice missing: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn library_capture_gives_the_tone_at_the_feature_rate() {
    let Some(setup) = alsa_setup("lib") else {
        return;
    };
    assert_child_passed(
        &child("child_capture_tone", &setup.config),
        "child_capture_tone",
    );
}

#[test]
fn library_without_a_device_gives_no_input_device() {
    let Some(setup) = alsa_setup("lib-none") else {
        return;
    };
    assert_child_passed(
        &child("child_no_input_device", &setup.empty_config),
        "child_no_input_device",
    );
}

/// Run by `library_capture_gives_the_tone_at_the_feature_rate` in a child process.
#[test]
#[ignore = "runs in a child process with ALSA_CONFIG_PATH set"]
fn child_capture_tone() {
    assert!(
        std::env::var_os(CHILD_ENV).is_some(),
        "run through its parent test"
    );
    let source = CaptureSource::open(Some("pamd_tone")).expect("open the file-plugin device");
    let rate = source.config().sample_rate_hz;
    assert!(rate > 0);
    let mut live = LiveAudio::new(Box::new(source)).expect("live");
    let mut x = Vec::new();
    for _ in 0..2000 {
        match live.poll(&mut x) {
            LiveStatus::Live => {}
            other => panic!("capture stopped: {other:?}"),
        }
        if x.len() >= 8192 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(x.len() >= 8192, "only {} samples arrived", x.len());
    check_tone(&x[512..8192], 15360);
}

/// Run by `library_without_a_device_gives_no_input_device` in a child process.
#[test]
#[ignore = "runs in a child process with ALSA_CONFIG_PATH set"]
fn child_no_input_device() {
    assert!(
        std::env::var_os(CHILD_ENV).is_some(),
        "run through its parent test"
    );
    for wanted in [None, Some("default"), Some("pamd_tone")] {
        match CaptureSource::open(wanted) {
            Err(AudioError::NoInputDevice { advice, .. }) => assert!(!advice.is_empty()),
            other => panic!("{wanted:?}: expected NoInputDevice, got {other:?}"),
        }
    }
    assert!(pamd::audio::list_input_devices().is_ok());
}
