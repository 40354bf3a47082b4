//! `pamd eval`: how good a dance is against its song (beat alignment beside its chance
//! level, PFC, diversity, plausibility), or how well a robot played one (limits, speed,
//! tracking), as a table or JSON.

use crate::eval::dance::{CHANCE_SEED, DanceReport, evaluate, song_beats, song_frames};
use crate::eval::plausibility::{PoseScorer, threshold_of};
use crate::eval::robot_beats::robot_alignment;
use crate::eval::tracking::{TrackingReport, check, is_recording, read_recording};
use crate::model::{Manifest, Threads, default_dir};
use crate::motion::io::{LoadOptions, load, npz};
use crate::units::Radians;
use anyhow::{Context, bail};
use clap::Args;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Options of `pamd eval`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
    pamd eval dance.npz --music song.flac             # BAS and chance, PFC, diversity, plausibility\n  \
    pamd eval live.npz --record --robot op3 --json    # a `--record` file: limits, speed, tracking")]
pub struct EvalArgs {
    /// The dance (.npz from `pamd generate`, or any motion file `pamd motion` reads), or with
    /// `--record` a robot recording from `pamd play/live --record`.
    dance: PathBuf,
    /// The song the dance is scored against (its beats come from the feature extractor);
    /// with `--record`, optional: the robot's dance phase is scored against it.
    #[arg(long, required_unless_present = "record")]
    music: Option<PathBuf>,
    /// DANCE is a robot recording: check it against the robot's limits and goals.
    #[arg(long)]
    record: bool,
    /// Robot of the recording (a shipped name or a robot file); default: the one it names.
    #[arg(long, requires = "record")]
    robot: Option<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Model folder whose pose prior scores plausibility (default: the shipped model).
    #[arg(long, env = "PAMD_MODEL")]
    model: Option<PathBuf>,
    /// Distance past which a frame counts as implausible, radians (default: the manifest's
    /// [pose_prior] threshold_rad, else the 99th percentile of real held-out poses).
    #[arg(long, value_name = "RAD")]
    plausibility_threshold: Option<f32>,
    /// Skip the pose prior.
    #[arg(long)]
    no_prior: bool,
    /// Score only the first SECONDS of the dance (as `pamd generate --length` makes them).
    #[arg(long, value_name = "SECONDS")]
    length: Option<f64>,
    /// The song's true beats, seconds, one a line (`#` comments), instead of the feature
    /// extractor's beat track: for music whose beats are known exactly (a MIDI groove).
    #[arg(long, value_name = "FILE")]
    beats: Option<PathBuf>,
}

/// Run `pamd eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    if let Some(t) = args.plausibility_threshold
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--plausibility-threshold {t}: expected a positive number of radians");
    }
    if let Some(l) = args.length
        && !(l.is_finite() && l > 0.0)
    {
        bail!("--length {l}: expected a positive number of seconds");
    }
    let recording = args.dance.extension().is_some_and(|e| e == "npz")
        && args.dance.exists()
        && is_recording(&npz::read(&args.dance)?);
    match (args.record, recording) {
        (true, true) => run_recording(&args),
        (false, false) => run_dance(&args),
        (true, false) => bail!(
            "{}: --record expects a robot recording (arrays t, goal_ticks, present_rad, ... as `pamd play --record` writes), and this is not one",
            args.dance.display()
        ),
        (false, true) => bail!(
            "{}: this is a robot recording (it has goal_ticks); pass --record to check it",
            args.dance.display()
        ),
    }
}

fn run_dance(args: &EvalArgs) -> anyhow::Result<()> {
    let Some(song) = &args.music else {
        bail!("--music SONG is needed to score a dance");
    };
    let motion = load(
        &args.dance,
        &LoadOptions {
            trim_non_finite: true,
            ..LoadOptions::default()
        },
    )?;
    let (beats, song_frames) = match &args.beats {
        Some(path) => (
            read_beats(path)?,
            song_frames(song).with_context(|| format!("reading {}", song.display()))?,
        ),
        None => {
            song_beats(song).with_context(|| format!("finding the beats of {}", song.display()))?
        }
    };
    let song_frames = args.length.map_or(song_frames, |l| {
        song_frames.min((l * crate::features::FRAME_RATE).round() as usize)
    });
    let mut prior = if args.no_prior {
        None
    } else {
        let dir = args.model.clone().unwrap_or_else(default_dir);
        let manifest = Manifest::load(&dir).with_context(|| {
            format!(
                "loading the pose prior's manifest in {} (set --model, or --no-prior)",
                dir.display()
            )
        })?;
        let threshold = args
            .plausibility_threshold
            .map_or_else(|| threshold_of(&manifest), Radians);
        let scorer = PoseScorer::load(&manifest, Threads::ONE)
            .with_context(|| format!("loading the pose prior in {}", dir.display()))?;
        Some((scorer, threshold))
    };
    let report = evaluate(
        &motion,
        &args.dance,
        &beats,
        song_frames,
        prior.as_mut().map(|(s, t)| (s, *t)),
    )?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&dance_json(args, song, &report))?
        );
    } else {
        print_dance(args, song, &report, motion.meta.trimmed.is_some());
    }
    Ok(())
}

/// Beat times from a text file, seconds, as frame indices at 30 fps.
fn read_beats(path: &Path) -> anyhow::Result<Vec<usize>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the beats in {}", path.display()))?;
    let mut seconds = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        match line.parse::<f64>() {
            Ok(s) if s.is_finite() && s >= 0.0 && seconds.last().is_none_or(|&p| s > p) => {
                seconds.push(s)
            }
            _ => bail!(
                "{} line {}: expected a beat time in seconds, after the one before, got '{line}'",
                path.display(),
                n + 1
            ),
        }
    }
    if seconds.is_empty() {
        bail!("{}: no beat times", path.display());
    }
    Ok(crate::eval::bas::seconds_to_frames(
        &seconds,
        crate::features::FRAME_RATE,
    ))
}

fn opt(v: Option<f64>, digits: usize, none: &str) -> String {
    v.map_or_else(|| none.to_string(), |x| format!("{x:.digits$}"))
}

fn print_dance(args: &EvalArgs, song: &Path, r: &DanceReport, trimmed: bool) {
    println!(
        "dance         {} ({} frames at 30 fps, {:.1} s{})",
        args.dance.display(),
        r.frames,
        r.frames as f64 / 30.0,
        if trimmed {
            "; non-finite frames trimmed"
        } else {
            ""
        }
    );
    println!(
        "song          {} ({} beats, {})",
        song.display(),
        r.beats.music_beats.len(),
        args.beats.as_ref().map_or_else(
            || "the feature extractor's beat track".to_string(),
            |b| format!("from {}", b.display())
        )
    );
    println!(
        "BAS           {:.3}   chance {:.3} (the same beats at {} random offsets of 1 s or more); {} kinematic beats",
        r.beats.score,
        r.beats.chance,
        crate::eval::bas::CHANCE_DRAWS,
        r.beats.motion_beats.len()
    );
    for (label, lock) in [
        ("phase lock    kinematic beats", &r.kinematic_lock),
        ("              pelvis lows    ", &r.pelvis_lock),
    ] {
        match lock {
            Some(l) => println!(
                "{label} {:.3}  chance {:.3} (Rayleigh p {:.2}) at {:+.0}° of the beat, {} events",
                l.strength, l.chance, l.rayleigh_p, l.phase_deg, l.events
            ),
            None => println!("{label} - (under two events between beats)"),
        }
    }
    println!(
        "PFC           {}   (EDGE's physical foot contact, x 1e4; lower is better)",
        opt(r.pfc, 3, "- (under 3 frames)")
    );
    println!(
        "  unscaled    {}   (the same before dividing by the root's peak acceleration)",
        opt(r.pfc_unscaled, 3, "- (under 3 frames)")
    );
    match &r.root_jitter {
        Some(j) => println!(
            "root accel    {:.2} m/s² rms, {:.0}% of it above {:.0} Hz (jitter)",
            j.rms_m_s2,
            100.0 * j.above_jitter_hz,
            crate::eval::root_jitter::JITTER_HZ
        ),
        None => println!("root accel    - (under 3 frames, or a still root)"),
    }
    println!(
        "pelvis flips  {}   (frames whose heading turned over {:.0}° since the frame before)",
        r.pelvis_flips.len(),
        crate::units::Degrees::from(crate::eval::pelvis_flips::FLIP).0
    );
    println!(
        "diversity     {}   (metres: mean pairwise distance of its {} whole 5 s windows)",
        opt(r.diversity, 3, "- (under two 5 s windows)"),
        r.frames / crate::eval::diversity::WINDOW_FRAMES
    );
    match &r.plausibility {
        Some(p) => println!(
            "plausibility  mean {:.4}  p95 {:.4}  max {:.4} rad; {} of {} frames past {:.4} rad",
            p.mean.0, p.p95.0, p.max.0, p.past_threshold, p.frames, p.threshold.0
        ),
        None => println!("plausibility  - (no pose prior)"),
    }
}

fn dance_json(args: &EvalArgs, song: &Path, r: &DanceReport) -> serde_json::Value {
    json!({
        "dance": args.dance.display().to_string(),
        "song": song.display().to_string(),
        "frames": r.frames,
        "fps": 30,
        "bas": r.beats.score,
        "bas_chance": r.beats.chance,
        "music_beats": r.beats.music_beats.len(),
        "kinematic_beats": r.beats.motion_beats.len(),
        "phase_lock": {
            "kinematic": r.kinematic_lock.map(lock_json),
            "pelvis": r.pelvis_lock.map(lock_json),
        },
        "pfc": r.pfc,
        "pfc_unscaled": r.pfc_unscaled,
        "root_accel_rms_m_s2": r.root_jitter.map(|j| j.rms_m_s2),
        "root_accel_above_10hz": r.root_jitter.map(|j| j.above_jitter_hz),
        "pelvis_flips": r.pelvis_flips,
        "diversity_m": r.diversity,
        "plausibility": r.plausibility.map(|p| json!({
            "frames": p.frames,
            "mean_rad": p.mean.0,
            "p95_rad": p.p95.0,
            "max_rad": p.max.0,
            "threshold_rad": p.threshold.0,
            "past_threshold": p.past_threshold,
        })),
    })
}

fn lock_json(l: crate::eval::phase_lock::PhaseLocking) -> serde_json::Value {
    json!({
        "strength": l.strength,
        "chance": l.chance,
        "rayleigh_p": l.rayleigh_p,
        "phase_deg": l.phase_deg,
        "events": l.events,
    })
}

fn run_recording(args: &EvalArgs) -> anyhow::Result<()> {
    let rec = read_recording(&args.dance)?;
    let name = match (&args.robot, &rec.robot) {
        (Some(n), _) => n.clone(),
        (None, Some(n)) => n.clone(),
        (None, None) => bail!(
            "{}: the recording's meta names no robot; pass --robot",
            args.dance.display()
        ),
    };
    let robot = crate::robot::load(&name).with_context(|| format!("loading robot '{name}'"))?;
    let report = check(&rec, &robot)?;
    let beats = match &args.music {
        Some(song) => {
            let (beats, _) = song_beats(song)
                .with_context(|| format!("finding the beats of {}", song.display()))?;
            Some(robot_alignment(&rec, &robot, &beats, CHANCE_SEED)?)
        }
        None => None,
    };
    if args.json {
        let mut j = recording_json(args, &robot.name, &report);
        if let Some(b) = &beats {
            j["bas"] = json!(b.score);
            j["bas_chance"] = json!(b.chance);
        }
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        print_recording(args, &robot.name, &report);
        if let Some(b) = &beats {
            println!(
                "BAS (robot)   {:.3}   chance {:.3}; the robot's own kinematics in the dance phase, tick k at song time k / rate",
                b.score, b.chance
            );
        }
    }
    Ok(())
}

fn print_recording(args: &EvalArgs, robot: &str, r: &TrackingReport) {
    println!(
        "recording     {} ({} ticks, robot {robot})",
        args.dance.display(),
        r.ticks
    );
    println!(
        "limits        {} goals outside the joint limits",
        r.goals_outside_limits
    );
    println!(
        "velocity      {} goal steps faster than the joint's velocity limit over the time between sends{}",
        r.steps_too_fast,
        r.fastest_joint
            .as_ref()
            .map_or(String::new(), |(j, n)| format!(" (most: {j}, {n})"))
    );
    if let Some(n) = r.steps_too_fast_nominal {
        println!(
            "              {n} over the loop's nominal period (the trajectory itself, apart from loop jitter)"
        );
    }
    println!("tracking      present vs goal, degrees:");
    println!(
        "  {:<6} {:>8} {:>7} {:>7} {:>7}",
        "group", "samples", "mean", "p95", "max"
    );
    for g in &r.groups {
        println!(
            "  {:<6} {:>8} {:>7.2} {:>7.2} {:>7.2}",
            g.group.name(),
            g.samples,
            g.mean.0,
            g.p95.0,
            g.max.0
        );
    }
}

fn recording_json(args: &EvalArgs, robot: &str, r: &TrackingReport) -> serde_json::Value {
    json!({
        "recording": args.dance.display().to_string(),
        "robot": robot,
        "ticks": r.ticks,
        "goals_outside_limits": r.goals_outside_limits,
        "steps_too_fast": r.steps_too_fast,
        "steps_too_fast_nominal": r.steps_too_fast_nominal,
        "tracking_deg": r.groups.iter().map(|g| json!({
            "group": g.group.name(),
            "samples": g.samples,
            "mean": g.mean.0,
            "p95": g.p95.0,
            "max": g.max.0,
        })).collect::<Vec<_>>(),
    })
}
