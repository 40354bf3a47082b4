//! Live mode's dance against offline generation's, song by song, without the clock: each
//! song is replayed through live mode's hops ([`pamd::live::replay`]) in lookahead and delay
//! mode and generated whole as `pamd generate` does, and all three are scored against the
//! song's offline beat track.
//!
//!     cargo run --release -p pamd --example live_replay -- [--seconds S] [--seed N]
//!         [--no-beat-sync] [--beat-sync-rate R] [--beat-sync-shift F] [--beat-sync-accent A] [--beat-sync-open-loop] [--octave kick] [--no-retrack]
//!         [--aim-offline-beats] SONG...
//!
//! Columns: BAS − chance of the generated human dance (before retargeting), offline's PFC,
//! the BAS ratio live ÷ offline, the beats beat sync met, and the live dance's BAS against
//! the streamed beat column it was synced to. The model is `PAMD_MODEL` or the shipped one.
//! `--aim-offline-beats` syncs every live hop to the offline beat track instead of the beats
//! its window heard or predicted (the model still hears its own features): what live mode's
//! beats cost, which live mode itself cannot know.
//! `--octave kick` has the streaming tracker pick its tempo's octave by the kick band
//! instead of the offline tempogram (`pamd::beat::Octave`); `--no-retrack` leaves the heard
//! beats as the streaming tracker announced them (`pamd::beat::retrack`).

use anyhow::Context;
use pamd::beat::{Octave, TrackerConfig};
use pamd::features::{BEAT, Extractor};
use pamd::live::hop_maker::HopMaker;
use pamd::live::replay::replay;
use pamd::live::{LiveConfig, LiveMode};
use pamd::model::Threads;
use pamd::motion::Pose;
use pamd::motion::beat_sync::{BeatSync, Synced};
use pamd::sampler::live::ModelWindows;
use std::path::{Path, PathBuf};

#[path = "common/offline.rs"]
mod common;

use common::{offline_dance, score};

fn offline(
    dir: &Path,
    samples: &[f32],
    seed: u64,
    sync: Option<BeatSync>,
) -> anyhow::Result<(Vec<Pose>, Synced, Option<f64>)> {
    let offline = offline_dance(dir, samples.to_vec(), seed)?;
    let beats = offline.beats;
    let (motion, synced) = match sync {
        Some(sync) => sync.apply_motion(&offline.motion, &beats),
        None => (offline.motion, Synced::default()),
    };
    let pfc =
        pamd::eval::dance::evaluate(&motion, Path::new("offline"), &beats, offline.frames, None)?
            .pfc;
    Ok((motion.poses, synced, pfc))
}

fn main() -> anyhow::Result<()> {
    let mut seconds = 60.0f64;
    let mut seed = 0u64;
    let mut sync = BeatSync::default();
    let mut no_sync = false;
    let mut retrack = true;
    let mut aim_offline = false;
    let mut tracker = TrackerConfig::default();
    let mut songs = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seconds" => seconds = args.next().context("--seconds S")?.parse()?,
            "--seed" => seed = args.next().context("--seed N")?.parse()?,
            "--beat-sync-rate" => {
                sync.max_rate = args.next().context("--beat-sync-rate R")?.parse()?
            }
            "--no-beat-sync" => no_sync = true,
            "--no-retrack" => retrack = false,
            "--aim-offline-beats" => aim_offline = true,
            "--beat-sync-open-loop" => sync.closed_loop = false,
            "--octave" => {
                anyhow::ensure!(
                    args.next().as_deref() == Some("kick"),
                    "--octave takes `kick`"
                );
                tracker.tempo.octave = Octave::KickBand;
            }
            "--beat-sync-accent" => {
                sync.accent = args.next().context("--beat-sync-accent A")?.parse()?;
            }
            "--beat-sync-shift" => {
                sync.max_shift_frames = args.next().context("--beat-sync-shift F")?.parse()?;
            }
            _ => songs.push(PathBuf::from(a)),
        }
    }
    anyhow::ensure!(
        !songs.is_empty(),
        "usage: live_replay [--seconds S] [--seed N] [--no-beat-sync] [--beat-sync-rate R] [--beat-sync-shift F] [--beat-sync-accent A] [--beat-sync-open-loop] [--octave kick] [--no-retrack] [--aim-offline-beats] SONG..."
    );
    let dir = common::model_dir();
    let robot = pamd::robot::load("op3")?;
    println!(
        "| song | offline BAS − chance | offline PFC | synced | lookahead BAS − chance | ratio | synced | on streamed beats | delay BAS − chance | ratio | synced | on streamed beats |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for path in &songs {
        let samples = common::load_excerpt(path, seconds)?;
        let beats = Extractor::new().offline(&samples)?.events(BEAT.start);
        let (off_dance, off_synced, off_pfc) =
            offline(&dir, &samples, seed, (!no_sync).then_some(sync))?;
        let off = score(&off_dance, &beats);
        let name = path
            .file_stem()
            .map_or(String::new(), |n| n.to_string_lossy().into());
        let mut row = format!(
            "| {name} | {:.3} − {:.3} = {:+.3} | {:.2} | {}/{} |",
            off.score,
            off.chance,
            off.score - off.chance,
            off_pfc.unwrap_or(f64::NAN),
            off_synced.matched,
            off_synced.beats
        );
        for mode in [LiveMode::Lookahead, LiveMode::Delay] {
            let config = LiveConfig {
                mode,
                beat_sync: (!no_sync).then_some(sync),
                tracker,
                retrack_beats: retrack,
                ..LiveConfig::default()
            };
            let windows = ModelWindows::load(&dir, Threads(1), seed)?;
            let mut maker = HopMaker::new(Box::new(windows), None, robot.clone(), &config);
            if aim_offline {
                maker.aim_at(beats.clone());
            }
            let live = replay(&samples, &mut maker, config)
                .with_context(|| format!("replaying {}", path.display()))?;
            let s = score(&live.dance, &beats);
            let own = score(&live.dance, &live.beats);
            row += &format!(
                " {:.3} − {:.3} = {:+.3} | {:.0}% | {}/{} | {:.3} − {:.3} |",
                s.score,
                s.chance,
                s.score - s.chance,
                100.0 * s.score / off.score,
                live.synced.matched,
                live.synced.beats,
                own.score,
                own.chance
            );
        }
        println!("{row}");
    }
    Ok(())
}
