//! Offline generation speed with the shipped model: seconds of dance per second of compute
//! on one thread and two at the default guidance, and on one thread at w = 2 (the guided
//! graph's batch of two); the time per stage (features, encoder, steps, refiner, retarget
//! onto the OP3), and the same ONNX graph under onnxruntime (Python, same threads, same
//! run) per denoising step.
//!
//!     cargo bench -p pamd --bench generate [-- SECONDS]
//!
//! The song is a synthesised groove (SECONDS long, default 60); PAMD_BENCH_SONG names a
//! file instead. onnxruntime runs through `PAMD_ORT_PYTHON` (default
//! `target/venv-bench/bin/python`, made with `python3 -m venv target/venv-bench &&
//! target/venv-bench/bin/pip install onnxruntime numpy`); without it that column is skipped.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use pamd::features::{Extractor, SAMPLE_RATE};
use pamd::model::{Generation, Manifest, Threads};
use pamd::motion::Metadata;
use pamd::retarget::{Options, Retargeter};
use pamd::sampler::{Generator, SeededNoise, prepare_music};

fn groove(seconds: f64) -> Vec<f32> {
    let rate = SAMPLE_RATE as f64;
    (0..(seconds * rate) as usize)
        .map(|i| {
            let t = i as f64 / rate;
            let b = (t * 2.0).fract();
            let kick = (-b * 30.0).exp() * (t * 60.0 * std::f64::consts::TAU).sin();
            let hat = if (t * 4.0).fract() < 0.01 {
                ((i * 7919) % 200) as f64 / 100.0 - 1.0
            } else {
                0.0
            };
            let chord: f64 = [220.0, 277.2, 329.6]
                .iter()
                .map(|f| (t * f * std::f64::consts::TAU).sin())
                .sum();
            (0.5 * kick + 0.2 * hat + 0.1 * chord) as f32
        })
        .collect()
}

struct Row {
    threads: usize,
    guidance: f32,
    dance_s: f64,
    features: Duration,
    encoder: Duration,
    steps: Duration,
    step_count: usize,
    windows: usize,
    refiner: Duration,
    retarget: Duration,
}

fn run(dir: &Path, samples: &[f32], threads: usize, guidance: Option<f32>) -> Row {
    let manifest = Manifest::load(dir).expect("manifest");
    let music = prepare_music(samples.to_vec(), None, manifest.window).expect("window");
    let start = Instant::now();
    let features = Extractor::new().offline(&music.samples).expect("features");
    let features_time = start.elapsed();
    let models =
        Generation::from_manifest(manifest, music.plan.count, Threads(threads)).expect("models");
    let mut generator = Generator::new(models, music.plan).expect("generator");
    let mut options = generator.default_options();
    if let Some(w) = guidance {
        options.guidance = w;
    }
    let dance = generator
        .dance(
            &features.rows,
            music.frames,
            &options,
            &mut SeededNoise::new(0),
            |_, _| {},
            Metadata::default(),
        )
        .expect("dance");
    let robot = pamd::robot::load("op3").expect("op3");
    let retargeter = Retargeter::new(&robot, Options::default());
    let start = Instant::now();
    let trajectory = retargeter.motion(&dance.motion);
    let retarget = start.elapsed();
    std::hint::black_box(&trajectory);
    Row {
        threads,
        guidance: options.guidance,
        dance_s: dance.motion.len() as f64 / dance.motion.fps.get(),
        features: features_time,
        encoder: dance.times.encoder,
        steps: dance.times.steps,
        step_count: options.ddim.steps,
        windows: music.plan.count,
        refiner: dance.times.refiner,
        retarget,
    }
}

/// onnxruntime's time per denoising step for one window at `guidance`, ms, from the Python
/// script (the graph the runtime runs at that weight).
fn onnxruntime_step_ms(dir: &Path, threads: usize, guidance: f32) -> Option<f64> {
    let python = std::env::var_os("PAMD_ORT_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/venv-bench/bin/python")
        });
    if !python.exists() {
        eprintln!(
            "onnxruntime: no Python at {} (see the header of this file)",
            python.display()
        );
        return None;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/generate_ort.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg(dir)
        .arg(threads.to_string())
        .arg(guidance.to_string())
        .output()
        .ok()?;
    if !out.status.success() {
        eprintln!("onnxruntime: {}", String::from_utf8_lossy(&out.stderr));
        return None;
    }
    String::from_utf8_lossy(&out.stdout).lines().find_map(|l| {
        l.strip_prefix("denoiser_step_ms ")
            .and_then(|v| v.trim().parse().ok())
    })
}

/// tract's denoising step per window when `batch` windows go in one call, ms (one thread,
/// at `guidance`): whether batching the song's windows pays.
fn step_ms_at_batch(dir: &Path, batch: usize, guidance: f32) -> f64 {
    let manifest = Manifest::load(dir).expect("manifest");
    let width = pamd::model::MusicEncoder::load(&manifest, 1, Threads(1))
        .expect("encoder")
        .width();
    let standing = [0.0f32; pamd::motion::frame::FRAME_LEN];
    let mut denoiser =
        pamd::model::Denoiser::load(&manifest, batch, &standing, width, Threads(1)).expect("step");
    let frames = manifest.window;
    let x = pamd::model::WindowBatch::zeros(batch, frames, pamd::motion::frame::FRAME_LEN);
    let music = pamd::model::WindowBatch::zeros(batch, frames, width);
    let mut x0 = x.clone();
    let t = pamd::sampler::Timestep(500);
    denoiser
        .predict(&x, t, &music, guidance, &mut x0)
        .expect("step");
    let reps = (96 / batch).max(3);
    let start = Instant::now();
    for _ in 0..reps {
        denoiser
            .predict(&x, t, &music, guidance, &mut x0)
            .expect("step");
    }
    ms(start.elapsed()) / (reps * batch) as f64
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

fn main() {
    let dir = std::env::var_os("PAMD_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(pamd::model::default_dir);
    if !dir.join("manifest.toml").exists() {
        eprintln!("no model at {}; nothing to measure", dir.display());
        return;
    }
    let seconds: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(60.0);
    let samples = match std::env::var_os("PAMD_BENCH_SONG") {
        Some(p) => pamd::audio::load_mono(Path::new(&p), SAMPLE_RATE).expect("song"),
        None => groove(seconds),
    };
    println!(
        "| threads | guidance | dance s | windows | features s | encoder s | steps s | tract ms/step/window | onnxruntime ms/step/window | refiner s | retarget s | x real time |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (threads, guidance) in [(1, None), (2, None), (1, Some(2.0))] {
        let r = run(&dir, &samples, threads, guidance);
        let compute = r.features + r.encoder + r.steps + r.refiner;
        let per_step = ms(r.steps) / (r.step_count * r.windows) as f64;
        let ort = onnxruntime_step_ms(&dir, threads, r.guidance)
            .map_or("-".to_string(), |v| format!("{v:.2}"));
        println!(
            "| {} | {} | {:.1} | {} | {:.3} | {:.3} | {:.3} ({} steps) | {:.2} | {} | {:.3} | {:.3} | {:.1} |",
            r.threads,
            r.guidance,
            r.dance_s,
            r.windows,
            r.features.as_secs_f64(),
            r.encoder.as_secs_f64(),
            r.steps.as_secs_f64(),
            r.step_count,
            per_step,
            ort,
            r.refiner.as_secs_f64(),
            r.retarget.as_secs_f64(),
            r.dance_s / compute.as_secs_f64()
        );
    }
    println!();
    println!("tract ms per window-step by windows per call (one thread):");
    println!();
    println!("| windows per call | guidance 1 | guidance 2 |");
    println!("|---|---|---|");
    for batch in [1, 4, 12, 24] {
        println!(
            "| {batch} | {:.2} | {:.2} |",
            step_ms_at_batch(&dir, batch, 1.0),
            step_ms_at_batch(&dir, batch, 2.0)
        );
    }
}
