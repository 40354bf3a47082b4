//! `pamd generate` end to end: bad model folders fail at start-up with the file and field
//! named (no model needed); with the shipped model present, a short song becomes a dance
//! file that the motion reader takes back.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const PAMD: &str = env!("CARGO_BIN_EXE_pamd");

fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pamd-generate-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn generate(args: &[&str]) -> Output {
    generate_with_env(args, &[])
}

/// `pamd generate` with `env` set besides this process's environment.
fn generate_with_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    Command::new(PAMD)
        .arg("generate")
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("run pamd generate")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A manifest in the shipped layout (models/pamd/export.py), with `edit` applied to its text.
fn manifest_text(edit: impl Fn(String) -> String) -> String {
    let graph = |name: &str, ins: &str, outs: &str| {
        format!("[graphs.{name}]\nfile = \"{name}.onnx\"\ninputs = [{ins}]\noutputs = [{outs}]\n")
    };
    let text = [
        "format = 1\nfps = 30\nwindow = 150\nframe = 151\nroot_xy = \"relative_to_window_start\"\n".to_string(),
        "[features]\nwidth = 35\n".into(),
        "[normalisation]\nkind = \"minmax_pm1\"\nmin_file = \"motion_min.npy\"\nmax_file = \"motion_max.npy\"\n".into(),
        "[schedule]\nkind = \"cosine\"\nT = 1000\nprediction = \"x0\"\nalphas_cumprod_file = \"alphas_cumprod.npy\"\neta = 0.0\nx0_clamp = [-1.0, 1.0]\n".into(),
        "[defaults]\nsteps = 50\nguidance = 2.0\nstanding_pose_file = \"standing_pose.npy\"\n".into(),
        graph("music_encoder", "{ name = \"features\", shape = [1, 150, 35] }", "{ name = \"memory\", shape = [1, 150, 8] }"),
        graph(
            "denoiser_step",
            "{ name = \"x_t\", shape = [1, 150, 151] }, { name = \"t\", shape = [1] }, { name = \"memory\", shape = [1, 150, 8] }, { name = \"standing\", shape = [1, 151] }, { name = \"guidance\", shape = [1] }",
            "{ name = \"x0\", shape = [1, 150, 151] }",
        ),
        graph("refiner", "{ name = \"x0\", shape = [1, 150, 151] }", "{ name = \"refined\", shape = [1, 150, 151] }"),
        graph("pose_prior", "{ name = \"quats\", shape = [\"n\", 23, 4] }", "{ name = \"distance\", shape = [\"n\", 1] }"),
    ]
    .concat();
    edit(text)
}

/// The tables a manifest points to, as .npy files in `dir`.
fn tables(dir: &Path, alphas: usize) {
    let write = |name: &str, data: Vec<f32>| {
        let mut f = std::fs::File::create(dir.join(name)).expect("create table");
        pamd::npy::write_f32(&mut f, &[data.len()], &data).expect("write table");
    };
    write("motion_min.npy", vec![-1.0; 151]);
    write("motion_max.npy", vec![1.0; 151]);
    write("standing_pose.npy", vec![0.0; 151]);
    write(
        "alphas_cumprod.npy",
        (0..alphas)
            .map(|i| 1.0 - (i as f32 + 1.0) / (alphas as f32 + 1.0))
            .collect(),
    );
}

#[test]
fn a_missing_model_folder_is_named() {
    let dir = temp_dir("missing");
    common::click_song(&dir.join("song.wav"), 1.0);
    let out = generate(&[
        dir.join("song.wav").to_str().unwrap(),
        "-o",
        dir.join("d.npz").to_str().unwrap(),
        "--model",
        dir.join("no-such-model").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("no-such-model/manifest.toml"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.join("d.npz").exists());
}

#[test]
fn a_manifest_off_the_contract_names_the_field() {
    let dir = temp_dir("contract");
    common::click_song(&dir.join("song.wav"), 1.0);
    for (edit, needle) in [
        (
            ("frame = 151", "frame = 150"),
            "frame: expected 151, found 150",
        ),
        (("kind = \"cosine\"", "kind = \"linear\""), "schedule.kind"),
        (
            ("window = 150", "window = 151"),
            "window: expected an even number of frames",
        ),
        (("fps = 30", "fps = 60"), "fps: expected 30"),
        (("T = 1000", "T = 10"), "defaults.steps"),
        (("format = 1", "format = 2"), "format: expected 1"),
        (
            ("eta = 0.0", "sampler = \"euler\"\neta = 0.0"),
            "sampler = \"euler\"",
        ),
    ] {
        std::fs::write(
            dir.join("manifest.toml"),
            manifest_text(|t| t.replacen(edit.0, edit.1, 1)),
        )
        .unwrap();
        let out = generate(&[
            dir.join("song.wav").to_str().unwrap(),
            "-o",
            dir.join("d.npz").to_str().unwrap(),
            "--model",
            dir.to_str().unwrap(),
        ]);
        assert!(!out.status.success());
        let err = stderr(&out);
        assert!(err.contains(needle), "{needle}: {err}");
        assert!(err.contains("manifest.toml"), "{err}");
    }
    std::fs::write(
        dir.join("manifest.toml"),
        manifest_text(|t| t.replacen("fps = 30", "fps = \"fast\"", 1)),
    )
    .unwrap();
    let out = generate(&[
        dir.join("song.wav").to_str().unwrap(),
        "-o",
        dir.join("d.npz").to_str().unwrap(),
        "--model",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("fps"), "{}", stderr(&out));
}

#[test]
fn a_corrupt_onnx_file_is_named() {
    let dir = temp_dir("corrupt");
    common::click_song(&dir.join("song.wav"), 1.0);
    std::fs::write(dir.join("manifest.toml"), manifest_text(|t| t)).unwrap();
    // A table of the wrong length is named with its field.
    tables(&dir, 999);
    let out = generate(&[
        dir.join("song.wav").to_str().unwrap(),
        "-o",
        dir.join("d.npz").to_str().unwrap(),
        "--model",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("alphas_cumprod.npy") && err.contains("expected 1000 floats"),
        "{err}"
    );
    tables(&dir, 1000);
    std::fs::write(dir.join("music_encoder.onnx"), b"not a protobuf at all").unwrap();
    // tract's cause is given as its chain, without the backtrace its errors capture where
    // RUST_BACKTRACE is set.
    let out = generate_with_env(
        &[
            dir.join("song.wav").to_str().unwrap(),
            "-o",
            dir.join("d.npz").to_str().unwrap(),
            "--model",
            dir.to_str().unwrap(),
        ],
        &[("RUST_BACKTRACE", "1")],
    );
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("music_encoder.onnx"), "{err}");
    assert!(err.contains("Protobuf"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("backtrace"), "{err}");
    assert!(err.lines().count() < 10, "{err}");
    // A file the manifest names but the folder lacks.
    std::fs::remove_file(dir.join("music_encoder.onnx")).unwrap();
    let out = generate(&[
        dir.join("song.wav").to_str().unwrap(),
        "-o",
        dir.join("d.npz").to_str().unwrap(),
        "--model",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("music_encoder.onnx"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn bad_arguments_are_refused() {
    let dir = temp_dir("args");
    common::click_song(&dir.join("song.wav"), 1.0);
    for (arg, flag) in [
        ("--length=-3", "--length"),
        ("--length=0", "--length"),
        ("--threads=0", "--threads"),
        (
            "--guidance=-1",
            "guidance weight -1: expected a finite weight",
        ),
        ("--guidance=NaN", "--guidance NaN"),
        ("--eta=1.5", "eta 1.5: expected a value from 0"),
        (
            "--beat-sync-rate=0.5",
            "--beat-sync-rate 0.5: expected a rate",
        ),
        (
            "--beat-sync-skate=-1",
            "--beat-sync-skate -1: expected a weight",
        ),
        (
            "--beat-sync-robot=no-such-robot",
            "--beat-sync-robot: loading robot 'no-such-robot'",
        ),
    ] {
        let out = generate(&[
            dir.join("song.wav").to_str().unwrap(),
            "-o",
            dir.join("d.npz").to_str().unwrap(),
            arg,
        ]);
        assert!(!out.status.success());
        assert!(stderr(&out).contains(flag), "{}", stderr(&out));
        assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
    }
    let out = generate(&[
        dir.join("song.wav").to_str().unwrap(),
        "-o",
        dir.join("d.npz").to_str().unwrap(),
        "--solver=dpm-solver-2m",
        "--eta=0.5",
    ]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("dpm-solver-2m is deterministic"), "{err}");
    assert!(!dir.join("d.npz").exists(), "{err}");
}

/// `pamd generate`'s arguments for 7 s of `song` at 4 steps, seed 3, into `out`.
fn short_dance<'a>(song: &'a str, out: &'a str, model: &'a str) -> Vec<&'a str> {
    vec![
        song, "-o", out, "--steps", "4", "--length", "7", "--seed", "3", "--model", model,
    ]
}

#[test]
fn the_shipped_model_dances_a_short_song() {
    let Some(model) = common::shipped_model("the_shipped_model_dances_a_short_song") else {
        return;
    };
    let dir = temp_dir("dance");
    common::click_song(&dir.join("song.wav"), 8.0);
    let npz = dir.join("dance.npz");
    let song = dir.join("song.wav");
    let (song, model) = (song.to_str().unwrap(), model.to_str().unwrap());
    let out = generate(&short_dance(song, npz.to_str().unwrap(), model));
    assert!(out.status.success(), "{}", stderr(&out));
    let motion = pamd::motion::io::load(&npz, &Default::default()).unwrap();
    assert_eq!(motion.len(), 210);
    assert_eq!(motion.fps, pamd::motion::Fps::CONTRACT);
    assert_eq!(motion.meta.seed, Some(3));
    assert!(motion.poses.iter().all(|p| p.is_finite()));

    // The same dance timed by what the OP3 shows of it: same noise, same length, other
    // timing.
    let for_op3 = dir.join("for_op3.npz");
    let mut args = short_dance(song, for_op3.to_str().unwrap(), model);
    args.extend(["--beat-sync-robot", "op3"]);
    let out = generate(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let timed = pamd::motion::io::load(&for_op3, &Default::default()).unwrap();
    assert_eq!(timed.len(), motion.len());
    assert_eq!(timed.poses[0], motion.poses[0]);
    assert_ne!(timed.poses, motion.poses);
}
