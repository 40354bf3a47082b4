//! `pamd features` (EDGE's 35 features of a song to .npy or .csv) and `pamd beats`
//! (the online beat tracker run over a song as if live).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::out_file::OutFile;
use anyhow::{Context, bail};
use clap::{Args, ValueEnum};

use crate::audio::{FEATURE_RATE, load_mono};
use crate::features::{self, Extractor, FeatureRow, StreamingExtractor};
use crate::rhythm::TrackerConfig;

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// NumPy `.npy`, float32, frames x 35.
    Npy,
    /// Comma-separated values with a header naming the columns.
    Csv,
}

/// `pamd features` arguments.
#[derive(Debug, Args)]
pub struct FeaturesArgs {
    /// The song (wav, flac, mp3, ogg/vorbis).
    song: PathBuf,
    /// Where to write the features.
    #[arg(short, long)]
    output: PathBuf,
    /// Output format (default: from the output's extension, else npy).
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// Replace the output if it exists.
    #[arg(long)]
    force: bool,
}

/// `pamd beats` arguments.
#[derive(Debug, Args)]
pub struct BeatsArgs {
    /// The song (wav, flac, mp3, ogg/vorbis).
    song: PathBuf,
    /// What to print: one beat per line (`csv`: time_s,frame,tempo_bpm,confidence).
    #[arg(long, value_enum, default_value_t = BeatFormat::Csv)]
    format: BeatFormat,
}

/// `pamd beats` output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BeatFormat {
    /// `time_s,frame,tempo_bpm,confidence` with a header.
    Csv,
    /// Beat times in seconds, one per line.
    Times,
}

fn load(song: &Path) -> anyhow::Result<Vec<f32>> {
    eprintln!("decoding {} ...", song.display());
    let samples =
        load_mono(song, FEATURE_RATE).with_context(|| format!("reading {}", song.display()))?;
    eprintln!(
        "  {:.1} s at {FEATURE_RATE} Hz ({} frames at 30 fps)",
        samples.len() as f64 / FEATURE_RATE as f64,
        1 + samples.len() / features::HOP
    );
    Ok(samples)
}

/// Runs `pamd features`.
pub fn run_features(args: FeaturesArgs) -> anyhow::Result<()> {
    let format = args
        .format
        .unwrap_or(match args.output.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("csv") => Format::Csv,
            _ => Format::Npy,
        });
    let target = OutFile::check(&args.output, &[&args.song], args.force)?;
    let samples = load(&args.song)?;
    eprintln!("extracting features ...");
    let start = std::time::Instant::now();
    let feats = Extractor::new()
        .offline(&samples)
        .with_context(|| format!("features of {}", args.song.display()))?;
    eprintln!(
        "  {} frames in {:.2} s: {} onset peaks, {} beats",
        feats.frames(),
        start.elapsed().as_secs_f64(),
        feats.events(features::PEAK.start).len(),
        feats.events(features::BEAT.start).len()
    );
    let file = File::create(target.partial())
        .with_context(|| format!("creating {}", target.partial().display()))?;
    let mut out = BufWriter::new(file);
    match format {
        Format::Npy => crate::npy::write_f32(
            &mut out,
            &[feats.frames(), features::FEATURE_DIM],
            feats.flat(),
        ),
        Format::Csv => write_csv(&mut out, &feats.rows),
    }
    .and_then(|()| out.flush())
    .with_context(|| format!("writing {}", args.output.display()))?;
    drop(out);
    target.commit()?;
    eprintln!("wrote {}", args.output.display());
    Ok(())
}

fn write_csv(out: &mut impl Write, rows: &[FeatureRow]) -> std::io::Result<()> {
    writeln!(out, "{}", features::column_names().join(","))?;
    for row in rows {
        let line: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        writeln!(out, "{}", line.join(","))?;
    }
    Ok(())
}

/// Runs `pamd beats`: the song through the streaming extractor in 512-sample chunks, as
/// live input would arrive, printing the tracker's beats.
pub fn run_beats(args: BeatsArgs) -> anyhow::Result<()> {
    let samples = load(&args.song)?;
    if samples.is_empty() {
        bail!("{}: no audio samples", args.song.display());
    }
    let mut stream = StreamingExtractor::new(TrackerConfig::default());
    let mut rows = Vec::new();
    for chunk in samples.chunks(features::HOP) {
        stream
            .push(chunk, &mut rows)
            .with_context(|| format!("features of {}", args.song.display()))?;
        rows.clear();
    }
    stream.finish(&mut rows)?;
    let tracker = stream.tracker();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if args.format == BeatFormat::Csv {
        writeln!(out, "time_s,frame,tempo_bpm,confidence")?;
    }
    for b in tracker.beats() {
        match args.format {
            BeatFormat::Csv => writeln!(
                out,
                "{:.4},{:.2},{:.2},{:.3}",
                b.time.0, b.frame, b.tempo.0, b.confidence
            )?,
            BeatFormat::Times => writeln!(out, "{:.4}", b.time.0)?,
        }
    }
    eprintln!(
        "{} beats; tempo {}; music from {}; first confident beat {} after it",
        tracker.beats().len(),
        tracker
            .tempo()
            .map_or("none".into(), |t| format!("{:.1} BPM", t.0)),
        tracker
            .music_start()
            .map_or("never".into(), |s| format!("{:.2} s", s.0)),
        tracker
            .time_to_confident_beat()
            .map_or("never".into(), |s| format!("{:.2} s", s.0)),
    );
    Ok(())
}
