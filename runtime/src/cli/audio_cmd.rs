//! `pamd audio`: list input devices, describe audio files, record the live path to a file.

use super::out_file::OutFile;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use crate::audio::decode::{self, DecodeWarning};
use crate::audio::wav::{WavFormat, write_wav};
use crate::audio::{
    AudioSource, CaptureSource, FEATURE_RATE, FileSource, LiveAudio, LiveStatus, PlaybackOptions,
    SystemClock, list_input_devices,
};

/// `pamd audio` arguments.
#[derive(Debug, Args)]
pub struct AudioArgs {
    #[command(subcommand)]
    command: AudioCommand,
}

#[derive(Debug, Subcommand)]
enum AudioCommand {
    /// List audio input devices: name, default configuration, sample formats.
    Devices,
    /// Describe audio files: container, codec, rate, channels, duration, problems.
    Info {
        /// Files to describe (wav, flac, mp3, ogg/vorbis).
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Run the live input path (device or file played as live -> ring -> resampler) and
    /// write what comes out to a WAV file.
    Record {
        /// Input device: exact name or a unique part of it (default: the default input).
        #[arg(long, short, conflicts_with = "file")]
        device: Option<String>,
        /// Play this file at real-time pace instead of capturing.
        #[arg(long)]
        file: Option<PathBuf>,
        /// Seconds of output to record.
        #[arg(long, short, default_value_t = 5.0)]
        seconds: f64,
        /// Output sample rate, Hz (the feature rate by default).
        #[arg(long, default_value_t = FEATURE_RATE)]
        rate: u32,
        /// Give up when the input has not delivered this long after the expected end, s.
        #[arg(long, default_value_t = 5.0)]
        grace: f64,
        /// Output WAV file (mono, 32-bit float).
        #[arg(long, short)]
        output: PathBuf,
        /// Replace the output if it exists.
        #[arg(long)]
        force: bool,
    },
}

/// Run `pamd audio`.
pub fn run(args: AudioArgs) -> anyhow::Result<()> {
    match args.command {
        AudioCommand::Devices => devices(),
        AudioCommand::Info { files } => info(&files),
        AudioCommand::Record {
            device,
            file,
            seconds,
            rate,
            grace,
            output,
            force,
        } => {
            let inputs: Vec<&std::path::Path> = file.as_deref().into_iter().collect();
            let target = OutFile::check(&output, &inputs, force)?;
            record(device.as_deref(), file, seconds, rate, grace, target)
        }
    }
}

fn devices() -> anyhow::Result<()> {
    let list = list_input_devices()?;
    if list.is_empty() {
        println!("no input devices");
        println!("{}", crate::audio::capture::NO_INPUT_ADVICE);
        return Ok(());
    }
    println!("{:<32} {:<28} formats", "input device", "default config");
    let usable = list.iter().any(|d| d.default_config.is_ok());
    for d in list {
        let config = match &d.default_config {
            Ok(c) => format!(
                "{} Hz, {} ch, {}",
                c.sample_rate_hz, c.channels, c.sample_format
            ),
            Err(e) => format!("unusable: {e}"),
        };
        let name = if d.is_default {
            format!("{} (default)", d.name)
        } else {
            d.name
        };
        println!("{name:<32} {config:<28} {}", d.sample_formats.join(" "));
    }
    if !usable {
        println!(
            "no usable input device. {}",
            crate::audio::capture::NO_INPUT_ADVICE
        );
    }
    Ok(())
}

fn info(files: &[PathBuf]) -> anyhow::Result<()> {
    let mut failed = 0;
    for path in files {
        match decode::decode_mono(path) {
            Ok(d) => {
                let i = &d.info;
                let declared = i
                    .declared_duration()
                    .map(|t| format!(" (header: {:.3} s)", t.as_secs_f64()))
                    .unwrap_or_default();
                println!(
                    "{}: {} {}, {} Hz, {} ch, {:.3} s{declared}",
                    path.display(),
                    i.container.name(),
                    i.codec,
                    i.sample_rate_hz,
                    i.channels,
                    d.duration().as_secs_f64()
                );
                for w in &d.warnings {
                    println!("  warning: {}", describe_warning(w));
                }
            }
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
            }
        }
    }
    if failed > 0 {
        bail!("{failed} of {} file(s) could not be read", files.len());
    }
    Ok(())
}

fn describe_warning(w: &DecodeWarning) -> String {
    match w {
        DecodeWarning::Truncated {
            decoded_frames,
            expected_frames,
        } => match expected_frames {
            Some(n) => format!("truncated: {decoded_frames} of {n} declared frames"),
            None => format!("truncated: {decoded_frames} frames, the last packet cut off"),
        },
        DecodeWarning::Resynced {
            count,
            first_packet,
            first_at,
            unrecovered_frames,
        } => format!(
            "{count} corrupt packet(s) skipped, the first at {:.3} s (packet {first_packet}); \
             {unrecovered_frames} frames lost",
            first_at.as_secs_f64()
        ),
    }
}

fn record(
    device: Option<&str>,
    file: Option<PathBuf>,
    seconds: f64,
    rate: u32,
    grace: f64,
    target: OutFile,
) -> anyhow::Result<()> {
    let output = target.path().to_path_buf();
    if !(seconds.is_finite() && seconds > 0.0) {
        bail!("--seconds must be a positive number of seconds, got {seconds}");
    }
    if !(grace.is_finite() && grace >= 0.0) {
        bail!("--grace must be a non-negative number of seconds, got {grace}");
    }
    let source: Box<dyn AudioSource> = match &file {
        Some(path) => Box::new(FileSource::open(
            path,
            SystemClock::new(),
            PlaybackOptions::default(),
        )?),
        None => {
            let c = CaptureSource::open(device)?;
            let cfg = c.config();
            eprintln!(
                "capturing from '{}' at {} Hz, {} ch, {}",
                c.name(),
                cfg.sample_rate_hz,
                cfg.channels,
                cfg.sample_format
            );
            Box::new(c)
        }
    };
    let mut live = LiveAudio::with_rate(source, rate)?;
    let wanted = (seconds * f64::from(rate)).round() as usize;
    let deadline = Instant::now() + Duration::from_secs_f64(seconds + grace);
    let mut samples = Vec::with_capacity(wanted);
    let status = loop {
        let status = live.poll(&mut samples);
        if samples.len() >= wanted || status != LiveStatus::Live {
            break status;
        }
        if Instant::now() > deadline {
            bail!(
                "'{}' delivered only {} of {wanted} samples in {:.1} s",
                live.source_name(),
                samples.len(),
                seconds + grace
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    if let LiveStatus::Lost(why) = &status {
        bail!("input '{}' lost: {why}", live.source_name());
    }
    samples.truncate(wanted);
    write_wav(target.partial(), rate, 1, WavFormat::Float32, &samples)
        .with_context(|| format!("writing {}", output.display()))?;
    target.commit()?;
    eprintln!(
        "wrote {} samples ({:.3} s at {rate} Hz) to {}; {} input samples dropped",
        samples.len(),
        samples.len() as f64 / f64::from(rate),
        output.display(),
        live.dropped_samples()
    );
    Ok(())
}
