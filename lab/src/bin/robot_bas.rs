//! Whether the robot dances on the beat, not only the dance it was given: BAS of what the
//! OP3 shows (its moving body points in the pelvis frame, as `pamd eval --record` scores a
//! robot recording) beside BAS of the generated human dance (its joints in the world, as
//! BAS is defined), each above its chance level.
//!
//!     cargo run --release -p pamd-lab --bin robot_bas -- [--seconds S] [--seeds N[,N...]]
//!         [--runs RUN[,RUN...]] [--servos] [--aim-offline-beats] [--beat-sync-rate R]
//!         [--beat-sync-shift F] SONG...
//!
//! First table, per song at the first seed: the offline dance (`pamd generate`'s) unsynced,
//! synced on its own joints (the default of `pamd generate`) and synced on the robot's
//! body (`--beat-sync-robot op3`), each scored both ways. Second table, over the seeds:
//! the robot's BAS offline (synced on the robot) and in live mode's hops
//! ([`pamd::live::replay`], lookahead and delay, synced on the robot as `pamd live` is by
//! default; the servo goals the hops send, before the output loop's rate limits), with
//! live ÷ offline on the means over the seeds, and lookahead synced on the dance's joints
//! (`--beat-sync-on dance`) beside them. `--runs` picks other live runs: a mode, then
//! `:dance` to sync on the dance, then `@N` for N DDIM steps a window (`delay@10`).
//! `--servos` scores the second table on what the robot did instead of the goals: each
//! offline and live dance is played by the output loop (rate limits included) on the
//! simulated servos at simulated time, and scored from their read-back as `pamd eval
//! --record` scores a recording. `--aim-offline-beats` syncs every live hop to the offline
//! beat track instead of the beats it heard or predicted (as `live_replay`'s flag does): what
//! the robot loses with perfect beats is the hops' own cost, the rest is the live beats'.
//! `--beat-sync-rate` and `--beat-sync-shift` set beat sync's bounds for the offline and live
//! dances alike, in place of each body's own (`BeatSync::robot` on the robot's, the
//! default on the dance's).

use anyhow::Context;
use glam::Vec3;
use pamd::eval::bas::{BeatAlignment, beat_alignment};
use pamd::eval::robot_beats::robot_alignment;
use pamd::live::hop_maker::HopMaker;
use pamd::live::model_windows::ModelWindows;
use pamd::live::replay::replay;
use pamd::live::{LiveConfig, LiveMode, SyncOn};
use pamd::model::Threads;
use pamd::retarget::robot_fk::moving_points;
use pamd::retarget::{Options, Retargeter, RobotTrajectory};
use pamd::retime::{BeatSync, WHOLE_DANCE_SKATE_WEIGHT};
use pamd::robot::Robot;
use std::path::{Path, PathBuf};

use pamd_lab::offline as common;
use pamd_lab::seeds::bootstrap_ratio;

/// The live runs of the second table, after offline, unless `--runs` names others.
const LIVE_RUNS: &str = "lookahead,delay,lookahead:dance";

/// One live run of the second table: `pamd live --mode M [--beat-sync-on S] [--steps N]`.
#[derive(Debug, Clone, Copy)]
struct LiveRun {
    mode: LiveMode,
    sync_on: SyncOn,
    /// DDIM steps a window; the model's own where `None`.
    steps: Option<usize>,
    /// Sync every hop to the offline beat track instead of its own (`--aim-offline-beats`).
    aim_offline: bool,
    /// Beat sync's bounds where the flags set them.
    bounds: Bounds,
}

impl std::str::FromStr for LiveRun {
    type Err = anyhow::Error;

    fn from_str(spec: &str) -> anyhow::Result<Self> {
        let (rest, steps) = match spec.split_once('@') {
            Some((rest, n)) => (
                rest,
                Some(n.parse().with_context(|| format!("steps in {spec:?}"))?),
            ),
            None => (spec, None),
        };
        let (mode, sync_on) = rest.split_once(':').unwrap_or((rest, "robot"));
        let parse = |what: &str, s: &str| anyhow::anyhow!("{what} {s:?} in run {spec:?}");
        Ok(LiveRun {
            mode: clap::ValueEnum::from_str(mode, true).map_err(|_| parse("mode", mode))?,
            sync_on: clap::ValueEnum::from_str(sync_on, true)
                .map_err(|_| parse("sync on", sync_on))?,
            steps,
            aim_offline: false,
            bounds: Bounds::default(),
        })
    }
}

impl std::fmt::Display for LiveRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mode = match self.mode {
            LiveMode::Lookahead => "lookahead",
            LiveMode::Delay => "delay",
        };
        write!(f, "{mode}")?;
        if self.sync_on == SyncOn::Dance {
            write!(f, ", synced on the dance")?;
        }
        if let Some(n) = self.steps {
            write!(f, ", {n} steps")?;
        }
        if self.aim_offline {
            write!(f, ", aimed at the offline beats")?;
        }
        Ok(())
    }
}

/// Beat sync's bounds where `--beat-sync-rate` or `--beat-sync-shift` set them.
#[derive(Debug, Clone, Copy, Default)]
struct Bounds {
    rate: Option<f64>,
    shift: Option<usize>,
}

impl Bounds {
    /// `base` with the bounds set here.
    fn on(self, base: BeatSync) -> BeatSync {
        BeatSync {
            max_rate: self.rate.unwrap_or(base.max_rate),
            max_shift_frames: self.shift.unwrap_or(base.max_shift_frames),
            ..base
        }
    }
}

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

/// The robot's BAS of `trajectory` played by the output loop on the simulated servos at
/// simulated time, from their read-back.
fn servo_bas(
    robot: &Robot,
    trajectory: &mut RobotTrajectory,
    beats: &[usize],
) -> anyhow::Result<BeatAlignment> {
    let read = pamd_lab::servos::play_on_sim(robot, trajectory, "robot_bas")?;
    Ok(robot_alignment(&read, robot, beats, 0)?)
}

/// The robot's BAS over a live replay of `samples` as `run` makes it: of its servo goals,
/// or with `servos` of the simulated servos' read-back ([`servo_bas`]).
fn live_bas(
    dir: &Path,
    robot: &Robot,
    samples: &[f32],
    beats: &[usize],
    seed: u64,
    run: LiveRun,
    servos: bool,
) -> anyhow::Result<BeatAlignment> {
    let config = LiveConfig {
        mode: run.mode,
        sync_on: run.sync_on,
        beat_sync: Some(run.bounds.on(run.sync_on.bounds())),
        ..LiveConfig::default()
    };
    let mut windows = ModelWindows::load(dir, Threads(1), seed)?;
    if let Some(steps) = run.steps {
        windows.set_steps(steps)?;
    }
    let mut maker = HopMaker::new(Box::new(windows), None, robot.clone(), &config);
    if run.aim_offline {
        maker.aim_at(beats.to_vec());
    }
    let live = replay(samples, &mut maker, config)?;
    if servos {
        let mut trajectory = pamd_lab::servos::trajectory(robot, &live.angles);
        return servo_bas(robot, &mut trajectory, beats);
    }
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
    let mut runs: Vec<LiveRun> = parse_list(LIVE_RUNS)?;
    let mut servos = false;
    let mut aim = false;
    let mut bounds = Bounds::default();
    let mut songs: Vec<PathBuf> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--seconds" => seconds = args.next().context("--seconds S")?.parse()?,
            "--seeds" => seeds = parse_list(&args.next().context("--seeds N[,N...]")?)?,
            "--runs" => runs = parse_list(&args.next().context("--runs RUN[,RUN...]")?)?,
            "--servos" => servos = true,
            "--aim-offline-beats" => aim = true,
            "--beat-sync-rate" => {
                bounds.rate = Some(args.next().context("--beat-sync-rate R")?.parse()?)
            }
            "--beat-sync-shift" => {
                bounds.shift = Some(args.next().context("--beat-sync-shift F")?.parse()?)
            }
            _ => songs.push(arg.into()),
        }
    }
    for run in &mut runs {
        run.aim_offline = aim;
        run.bounds = bounds;
    }
    anyhow::ensure!(
        !songs.is_empty() && !seeds.is_empty() && !runs.is_empty(),
        "usage: robot_bas [--seconds S] [--seeds N[,N...]] [--runs RUN[,RUN...]] [--servos] [--aim-offline-beats] [--beat-sync-rate R] [--beat-sync-shift F] SONG..."
    );
    let robot = pamd::robot::load("op3")?;
    let retargeter = Retargeter::new(&robot, Options::default());
    let dir = common::model_dir();
    // As `pamd generate` syncs: on the dance's joints, or with `--beat-sync-robot op3`.
    let whole = |base| BeatSync {
        skate_weight: WHOLE_DANCE_SKATE_WEIGHT,
        ..bounds.on(base)
    };
    let (dance_sync, robot_sync) = (whole(BeatSync::default()), whole(BeatSync::robot()));
    println!(
        "Model {}, seeds {seeds:?}, first {seconds} s; BAS − chance.\n",
        dir.display()
    );
    println!("Offline, seed {}:\n", seeds[0]);
    println!(
        "| song | dance, unsynced | robot, unsynced | dance, synced on it | robot, dance synced | dance, synced on the robot | robot, synced on it |"
    );
    println!("|---|---|---|---|---|---|---|");
    // Per song and seed: the robot's BAS offline, then in each live run.
    let mut live_rows: Vec<(String, Vec<Vec<BeatAlignment>>)> = Vec::new();
    let mut first_sums = [0.0f64; 6];
    for path in &songs {
        let name = path
            .file_stem()
            .map_or(String::new(), |n| n.to_string_lossy().into());
        let samples = common::load_excerpt(path, seconds)?;
        let mut per_seed = Vec::new();
        for (s, &seed) in seeds.iter().enumerate() {
            let off = common::offline_dance(&dir, samples.clone(), seed)
                .with_context(|| format!("generating for {}", path.display()))?;
            let unsynced = retargeter.motion_points(&off.motion);
            let (robot_synced, _) = robot_sync.apply_motion_on(&off.motion, &unsynced, &off.beats);
            let robot_synced_points = retargeter.motion_points(&robot_synced);
            let on_robot = if servos {
                servo_bas(&robot, &mut retargeter.motion(&robot_synced), &off.beats)?
            } else {
                bas(&robot_synced_points, &off.beats)
            };
            if s == 0 {
                let (dance_synced, _) = dance_sync.apply_motion(&off.motion, &off.beats);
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
            let mut scores = vec![on_robot];
            for &run in &runs {
                let live = live_bas(&dir, &robot, &samples, &off.beats, seed, run, servos);
                scores.push(live?);
            }
            per_seed.push(scores);
        }
        live_rows.push((name, per_seed));
    }
    let n = songs.len() as f64;
    let means: Vec<String> = first_sums
        .iter()
        .map(|s| format!("{:+.3}", s / n))
        .collect();
    println!("| mean | {} |", means.join(" | "));

    let k = seeds.len() as f64;
    let scored = if servos {
        "the simulated servos' read-back after the output loop"
    } else {
        "the servo goals"
    };
    println!(
        "\nThe robot's BAS on {scored}, means over the seeds (live ÷ offline on BAS itself, with its 90% bootstrap interval over the seeds):\n"
    );
    let header: String = runs.iter().map(|r| format!(" {r} | ratio |")).collect();
    println!("| song | offline, synced on the robot |{header}");
    println!("|---|---|{}", "---|---|".repeat(runs.len()));
    let mut met = vec![0usize; runs.len()];
    for (name, per_seed) in &live_rows {
        let means: Vec<(f64, f64)> = (0..=runs.len())
            .map(|r| {
                let sum =
                    |f: fn(&BeatAlignment) -> f64| per_seed.iter().map(|s| f(&s[r])).sum::<f64>();
                (sum(|a| a.score) / k, sum(|a| a.chance) / k)
            })
            .collect();
        let (off, rest) = (means[0], &means[1..]);
        let mut row = format!(
            "| {name} | {:.3} − {:.3} = {:+.3} |",
            off.0,
            off.1,
            off.0 - off.1
        );
        for (i, &(score, chance)) in rest.iter().enumerate() {
            let ratio = score / off.0;
            met[i] += usize::from(ratio >= 0.9);
            let pairs: Vec<[f64; 2]> = per_seed
                .iter()
                .map(|s| [s[0].score, s[1 + i].score])
                .collect();
            let (lo, hi) = bootstrap_ratio(&pairs);
            row += &format!(
                " {score:.3} − {chance:.3} = {:+.3} | {:.0}% ({:.0}–{:.0}%) |",
                score - chance,
                100.0 * ratio,
                100.0 * lo,
                100.0 * hi
            );
        }
        println!("{row}");
    }
    let met: Vec<String> = runs
        .iter()
        .zip(&met)
        .map(|(run, n)| format!("{run} {n}/{}", live_rows.len()))
        .collect();
    println!("\nSongs at 90% of offline or more: {}.", met.join("; "));
    Ok(())
}

/// The comma-separated items of `list`.
fn parse_list<T: std::str::FromStr>(list: &str) -> anyhow::Result<Vec<T>>
where
    T::Err: Into<anyhow::Error>,
{
    list.split(',')
        .map(|item| {
            item.parse()
                .map_err(Into::into)
                .with_context(|| format!("{item:?}"))
        })
        .collect()
}
