//! Live mode's beats against offline generation's, song by song: the beat column that the
//! streaming extractor's causal tracker writes, beside the offline beat track's, over the
//! first 60 s. Beat sync aligns a live hop to the first and the score to the second.
//!
//!     cargo run --release -p pamd --example beat_offsets -- [--octave kick] SONG...
//!
//! `--octave kick` picks the streamed tempo's octave by the kick band instead of the
//! offline tempogram (the default; see `pamd::beat::tempo::Octave`).
//! For each song: both beat counts, and for each streamed beat after 5 s the offset in frames
//! to the nearest offline beat (median, 10th and 90th percentile, share within 3 frames).

use pamd::audio::load_mono;
use pamd::beat::{Octave, TrackerConfig};
use pamd::features::{BEAT, Extractor, HOP, SAMPLE_RATE, StreamingExtractor, events};

const SECONDS: usize = 60;
/// Streamed beats before this frame are left out: the tracker is still finding the tempo.
const SETTLED_FRAME: i64 = 150;

fn beat_frames(rows: &[pamd::features::FeatureRow]) -> Vec<i64> {
    events(rows, BEAT.start)
        .into_iter()
        .map(|t| t as i64)
        .collect()
}

fn main() -> anyhow::Result<()> {
    let mut songs: Vec<String> = std::env::args().skip(1).collect();
    let mut config = TrackerConfig::default();
    if let Some(i) = songs.iter().position(|a| a == "--octave") {
        anyhow::ensure!(
            songs.get(i + 1).map(String::as_str) == Some("kick"),
            "--octave takes `kick`"
        );
        config.tempo.octave = Octave::KickBand;
        songs.drain(i..i + 2);
    }
    anyhow::ensure!(
        !songs.is_empty(),
        "usage: beat_offsets [--octave kick] SONG..."
    );
    println!(
        "| song | offline beats | streamed beats | median offset | p10 / p90 | within 3 frames |"
    );
    println!("|---|---|---|---|---|---|");
    for path in &songs {
        let audio = load_mono(std::path::Path::new(path), SAMPLE_RATE)?;
        let audio = &audio[..audio.len().min(SAMPLE_RATE as usize * SECONDS)];
        let offline = beat_frames(&Extractor::new().offline(audio)?.rows);
        let mut stream = StreamingExtractor::new(config);
        let mut rows = Vec::new();
        for chunk in audio.chunks(HOP) {
            stream.push(chunk, &mut rows)?;
        }
        stream.finish(&mut rows)?;
        let streamed = beat_frames(&rows);
        let mut offsets: Vec<i64> = streamed
            .iter()
            .filter(|&&b| b >= SETTLED_FRAME)
            .filter_map(|&b| offline.iter().map(|&o| b - o).min_by_key(|d| d.abs()))
            .collect();
        offsets.sort_unstable();
        let at = |q: usize| offsets.get(offsets.len() * q / 100).copied().unwrap_or(0);
        let within = offsets.iter().filter(|d| d.abs() <= 3).count();
        let name = std::path::Path::new(path)
            .file_name()
            .map_or(path.clone(), |n| n.to_string_lossy().into_owned());
        println!(
            "| {name} | {} | {} | {:+} | {:+} / {:+} | {:.0}% |",
            offline.len(),
            streamed.len(),
            at(50),
            at(10),
            at(90),
            100.0 * within as f64 / offsets.len().max(1) as f64
        );
    }
    Ok(())
}
