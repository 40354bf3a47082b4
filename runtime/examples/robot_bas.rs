//! Whether the robot dances on the beat, not only the dance it was given: BAS of what the
//! OP3 shows (its moving body points in the pelvis frame, as `pamd eval --record` scores a
//! robot recording) beside BAS of the generated human dance (its joints in the world, as
//! BAS is defined), each above its chance level.
//!
//!     cargo run --release -p pamd --example robot_bas -- [--seconds S] [--seeds N[,N...]] SONG...
//!
//! First table, per song at the first seed: the offline dance (`pamd generate`'s) unsynced,
//! synced on its own joints (the default of `pamd generate`) and synced on the robot's
//! body (`--beat-sync-robot op3`), each scored both ways. Second table, over the seeds:
//! the robot's BAS offline (synced on the robot) and in live mode's hops
//! ([`pamd::live::replay`], lookahead and delay, synced on the robot as `pamd live` is by
//! default; the servo goals the hops send, before the output loop's rate limits), with
//! live ÷ offline on the means over the seeds, and lookahead synced on the dance's joints
//! (`--beat-sync-on dance`) beside them.

use anyhow::Context;
use glam::Vec3;
use pamd::eval::bas::{BeatAlignment, beat_alignment};
use pamd::live::hop_maker::HopMaker;
use pamd::live::replay::replay;
use pamd::live::{LiveConfig, LiveMode, SyncOn};
use pamd::model::Threads;
use pamd::motion::beat_sync::{BeatSync, WHOLE_DANCE_SKATE_WEIGHT};
use pamd::retarget::robot_fk::moving_points;
use pamd::retarget::{Options, Retargeter};
use pamd::robot::Robot;
use pamd::sampler::live::ModelWindows;
use std::path::{Path, PathBuf};

#[path = "common/offline.rs"]
mod common;

/// The live runs of the second table, after offline.
const LIVE_RUNS: [(LiveMode, SyncOn); 3] = [
    (LiveMode::Lookahead, SyncOn::Robot),
    (LiveMode::Delay, SyncOn::Robot),
    (LiveMode::Lookahead, SyncOn::Dance),
];

/// "score − chance" as a cell.
fn cell(a: &BeatAlignment) -> String {
    format!(
        "{:.3} − {:.3} = {:+.3}",
        a.score,
        a.chance,
        a.score - a.chance
    )
}

/// BAS of `points` (one slice a frame) against the `beats` inside them.
fn bas<P: AsRef<[Vec3]>>(points: &[P], beats: &[usize]) -> BeatAlignment {
    let beats: Vec<usize> = beats
        .iter()
        .copied()
        .filter(|&b| b < points.len())
        .collect();
    beat_alignment(points, &beats, 0)
}

/// The robot's BAS over a live replay of `samples` in `mode`, syncing on `sync_on`.
fn live_bas(
    dir: &Path,
    robot: &Robot,
    samples: &[f32],
    beats: &[usize],
    seed: u64,
    mode: LiveMode,
    sync_on: SyncOn,
) -> anyhow::Result<BeatAlignment> {
    let config = LiveConfig {
        mode,
        sync_on,
        ..LiveConfig::default()
    };
    let windows = ModelWindows::load(dir, Threads(1), seed)?;
    let mut maker = HopMaker::new(Box::new(windows), None, robot.clone(), &config);
    let live = replay(samples, &mut maker, config)?;
    let points: Vec<_> = live
        .angles
        .chunks(robot.joints.len())
        .map(|frame| moving_points(robot, frame))
        .collect();
    Ok(bas(&points, beats))
}

fn main() -> anyhow::Result<()> {
    let mut seconds = 60.0f64;
    let mut seeds = vec![0u64];
    let mut songs: Vec<PathBuf> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--seconds" => seconds = args.next().context("--seconds S")?.parse()?,
            "--seeds" => {
                seeds = args
                    .next()
                    .context("--seeds N[,N...]")?
                    .split(',')
                    .map(str::parse)
                    .collect::<Result<_, _>>()?
            }
            _ => songs.push(arg.into()),
        }
    }
    anyhow::ensure!(
        !songs.is_empty() && !seeds.is_empty(),
        "usage: robot_bas [--seconds S] [--seeds N[,N...]] SONG..."
    );
    let robot = pamd::robot::load("op3")?;
    let retargeter = Retargeter::new(&robot, Options::default());
    let dir = common::model_dir();
    let sync = BeatSync {
        skate_weight: WHOLE_DANCE_SKATE_WEIGHT,
        ..BeatSync::default()
    };
    println!(
        "Model {}, seeds {seeds:?}, first {seconds} s; BAS − chance.\n",
        dir.display()
    );
    println!("Offline, seed {}:\n", seeds[0]);
    println!(
        "| song | dance, unsynced | robot, unsynced | dance, synced on it | robot, dance synced | dance, synced on the robot | robot, synced on it |"
    );
    println!("|---|---|---|---|---|---|---|");
    // Per song: the robot's BAS offline, lookahead, delay, lookahead synced on the dance;
    // each the sum over seeds of score and of chance.
    let mut live_rows: Vec<(String, [[f64; 2]; 4])> = Vec::new();
    let mut first_sums = [0.0f64; 6];
    for path in &songs {
        let name = path
            .file_stem()
            .map_or(String::new(), |n| n.to_string_lossy().into());
        let samples = common::load_excerpt(path, seconds)?;
        let mut sums = [[0.0f64; 2]; 4];
        for (s, &seed) in seeds.iter().enumerate() {
            let off = common::offline_dance(&dir, samples.clone(), seed)
                .with_context(|| format!("generating for {}", path.display()))?;
            let unsynced = retargeter.motion_points(&off.motion);
            let (robot_synced, _) = sync.apply_motion_on(&off.motion, &unsynced, &off.beats);
            let robot_synced_points = retargeter.motion_points(&robot_synced);
            let on_robot = bas(&robot_synced_points, &off.beats);
            if s == 0 {
                let (dance_synced, _) = sync.apply_motion(&off.motion, &off.beats);
                let dance_synced_points = retargeter.motion_points(&dance_synced);
                let mut row = format!("| {name} |");
                for (i, (motion, points)) in [
                    (&off.motion, &unsynced),
                    (&dance_synced, &dance_synced_points),
                    (&robot_synced, &robot_synced_points),
                ]
                .into_iter()
                .enumerate()
                {
                    let dance = common::score(&motion.poses, &off.beats);
                    let shown = bas(points, &off.beats);
                    first_sums[2 * i] += dance.score - dance.chance;
                    first_sums[2 * i + 1] += shown.score - shown.chance;
                    row += &format!(" {} | {} |", cell(&dance), cell(&shown));
                }
                println!("{row}");
            }
            let mut runs = vec![on_robot];
            for (mode, sync_on) in LIVE_RUNS {
                let live = live_bas(&dir, &robot, &samples, &off.beats, seed, mode, sync_on);
                runs.push(live?);
            }
            for (sum, run) in sums.iter_mut().zip(&runs) {
                sum[0] += run.score;
                sum[1] += run.chance;
            }
        }
        live_rows.push((name, sums));
    }
    let n = songs.len() as f64;
    let means: Vec<String> = first_sums
        .iter()
        .map(|s| format!("{:+.3}", s / n))
        .collect();
    println!("| mean | {} |", means.join(" | "));

    let k = seeds.len() as f64;
    println!("\nThe robot's BAS, means over the seeds (live ÷ offline on BAS itself):\n");
    println!(
        "| song | offline, synced on the robot | lookahead | ratio | delay | ratio | lookahead, synced on the dance | ratio |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut met = [0usize; 3];
    for (name, sums) in &live_rows {
        let [off, rest @ ..] = sums.map(|[score, chance]| (score / k, chance / k));
        let mut row = format!(
            "| {name} | {:.3} − {:.3} = {:+.3} |",
            off.0,
            off.1,
            off.0 - off.1
        );
        for (i, (score, chance)) in rest.into_iter().enumerate() {
            let ratio = score / off.0;
            met[i] += usize::from(ratio >= 0.9);
            row += &format!(
                " {score:.3} − {chance:.3} = {:+.3} | {:.0}% |",
                score - chance,
                100.0 * ratio
            );
        }
        println!("{row}");
    }
    println!(
        "\nSongs at 90% of offline or more: lookahead {}/{}, delay {}/{}, lookahead synced on the dance {}/{}.",
        met[0],
        live_rows.len(),
        met[1],
        live_rows.len(),
        met[2],
        live_rows.len()
    );
    Ok(())
}
