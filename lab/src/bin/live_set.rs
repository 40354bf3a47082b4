//! Live mode on music as it really comes: the set `lab/scripts/live_set.py` builds (songs
//! joined by silences, hard cuts, crossfades, tempo steps and accelerandos, each clean and at
//! 10 and 0 dB SNR under crowd, servo and room noise, with every beat known from the MIDI).
//! Each file is replayed through live mode's stages ([`pamd::live::replay`], lookahead, the
//! defaults of `pamd live`), its hops blended with the idle sway as the output side blends
//! them, and played on the simulated OP3's servos.
//!
//!     .venv-analysis/bin/python lab/scripts/live_set.py --out DIR --seed N
//!     cargo run --release -p pamd-lab --bin live_set -- [--seeds 0,1] [--only COND] DIR...
//!     cargo run --release -p pamd-lab --bin live_set -- --pulse DIR...
//!
//! Tables, one row a file and seed:
//! 1. beats: F-measure (±70 ms, after the first 4 s, crossfades left out) of the online
//!    tracker and of the offline one on the same audio;
//! 2. silences: seconds from the music's end until the robot only idles, and from its
//!    return until it fully dances again;
//! 3. changes: the robot's BAS (from the servos' read-back) over the 8 bars that begin 4 beats
//!    after each change, against the same bars of the same groove played alone (its
//!    `alone_*` file, from its start), and goal steps past a joint's velocity limit within
//!    3 s of the change.
//!
//! Each DIR is one seed's set; `--seeds` are the model's noise seeds. `--pulse` prints, per
//! file, the presence gates' pulse and level over its music and over its silences instead.

use anyhow::{Context, bail};
use pamd::eval::bas::beat_alignment;
use pamd::eval::beat_f::f_measure;
use pamd::eval::robot_beats::dance_points;
use pamd::features::{BEAT, Extractor, FRAME_RATE, SAMPLE_RATE};
use pamd::live::LiveConfig;
use pamd::live::hop_maker::HopMaker;
use pamd::live::idle::{IdleCycle, blend_frames};
use pamd::live::model_windows::ModelWindows;
use pamd::live::replay::replay;
use pamd::model::Threads;
use pamd::rhythm::TrackerConfig;
use pamd::robot::Robot;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Beats before 4 s are not scored: every tracker needs a few to start.
const SKIP_S: f64 = 4.0;

/// One song's stretch of a file.
struct MusicSegment {
    start: f64,
    end: f64,
    style: String,
    /// Tempo at its end, BPM.
    bpm_end: f64,
    /// Its beats, seconds in the file.
    beats: Vec<f64>,
}

/// One file of the set, as set.json describes it.
struct SetFile {
    path: PathBuf,
    condition: String,
    beats: Vec<f64>,
    /// (start, end) of silences and of crossfades, seconds.
    silences: Vec<(f64, f64)>,
    crossfades: Vec<(f64, f64)>,
    /// Changes after which the dance must re-lock: (time, kind, tempo after).
    changes: Vec<(f64, String, f64)>,
    /// Each music segment, in order.
    music: Vec<MusicSegment>,
    duration_s: f64,
}

fn num(v: &Value, key: &str) -> anyhow::Result<f64> {
    v[key]
        .as_f64()
        .with_context(|| format!("set.json: '{key}' is not a number in {v}"))
}

fn read_set(dir: &Path) -> anyhow::Result<Vec<SetFile>> {
    let path = dir.join("set.json");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let set: Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let files = set["files"]
        .as_array()
        .context("set.json: no 'files' list")?;
    files
        .iter()
        .map(|f| {
            let segments = f["segments"]
                .as_array()
                .context("a file without 'segments'")?;
            let mut silences = Vec::new();
            let mut music = Vec::new();
            for s in segments {
                let (start, end) = (num(s, "start_s")?, num(s, "end_s")?);
                match s["kind"].as_str() {
                    Some("silence") => silences.push((start, end)),
                    _ => music.push(MusicSegment {
                        start,
                        end,
                        style: s["style"].as_str().unwrap_or("").to_string(),
                        bpm_end: num(s, "bpm_end")?,
                        beats: s["beats"]
                            .as_array()
                            .context("a segment without 'beats'")?
                            .iter()
                            .filter_map(Value::as_f64)
                            .collect(),
                    }),
                }
            }
            let mut crossfades = Vec::new();
            let mut changes = Vec::new();
            let mut fade_start = None;
            for c in f["changes"]
                .as_array()
                .context("a file without 'changes'")?
            {
                let (t, kind) = (num(c, "time_s")?, c["kind"].as_str().unwrap_or(""));
                match kind {
                    "crossfade_start" => fade_start = Some(t),
                    "crossfade_end" => crossfades.push((fade_start.unwrap_or(t), t)),
                    _ => {}
                }
                if matches!(
                    kind,
                    "music_start" | "cut" | "crossfade_end" | "tempo_step" | "accel_end"
                ) {
                    changes.push((t, kind.to_string(), num(c, "to_bpm")?));
                }
            }
            Ok(SetFile {
                path: dir.join(f["path"].as_str().context("a file without 'path'")?),
                condition: f["condition"].as_str().unwrap_or("").to_string(),
                beats: f["beats"]
                    .as_array()
                    .context("a file without 'beats'")?
                    .iter()
                    .filter_map(Value::as_f64)
                    .collect(),
                silences,
                crossfades,
                changes,
                music,
                duration_s: num(f, "duration_s")?,
            })
        })
        .collect()
}

/// Beats after [`SKIP_S`] and outside the crossfades.
fn scored(beats: &[f64], file: &SetFile) -> Vec<f64> {
    beats
        .iter()
        .copied()
        .filter(|&t| t >= SKIP_S && !file.crossfades.iter().any(|&(a, b)| t >= a && t <= b))
        .collect()
}

/// What one replay of a file gave.
struct Run {
    online_f: f64,
    offline_f: f64,
    /// Per silence: (seconds to idle, seconds to dance again), `None` where the file ended.
    silences: Vec<(Option<f64>, Option<f64>)>,
    /// Robot body points from the servos' read-back, 30 fps from the music's start.
    points: Vec<[glam::Vec3; pamd::retarget::robot_fk::MOVING_POINTS]>,
    /// Goal steps past a velocity limit, per frame.
    fast_steps: Vec<usize>,
    segments: usize,
}

fn run(file: &SetFile, robot: &Robot, idle: &IdleCycle, seed: u64) -> anyhow::Result<Run> {
    let samples = pamd::audio::load_mono(&file.path, SAMPLE_RATE)
        .with_context(|| format!("reading {}", file.path.display()))?;
    let config = LiveConfig::default();
    let windows = ModelWindows::load(&pamd_lab::offline::model_dir(), Threads(1), seed)?;
    let mut maker = HopMaker::new(Box::new(windows), None, robot.clone(), &config);
    let live = replay(&samples, &mut maker, config)?;

    let truth = scored(&file.beats, file);
    let online_f = f_measure(&truth, &scored(&live.tracker_beats_s, file), 0.07);
    let lag = TrackerConfig::default().onset_lag_frames;
    let offline: Vec<f64> = Extractor::new()
        .offline(&samples)?
        .events(BEAT.start)
        .into_iter()
        .map(|f| (f as f64 - lag) / FRAME_RATE)
        .collect();
    let offline_f = f_measure(&truth, &scored(&offline, file), 0.07);

    let n = robot.joints.len();
    let (played, weights) = blend_frames(&live.angles, n, &live.changes, idle);
    let frame_s = |f: usize| f as f64 / FRAME_RATE;
    let silences = file
        .silences
        .iter()
        .map(|&(start, end)| {
            let idle_at = (0..weights.len())
                .find(|&f| frame_s(f) >= start && weights[f] == 0.0)
                .map(|f| frame_s(f) - start);
            let back_at = (0..weights.len())
                .find(|&f| frame_s(f) >= end && weights[f] == 1.0)
                .map(|f| frame_s(f) - end);
            (idle_at, back_at.filter(|_| end < file.duration_s - 1.0))
        })
        .collect();
    let limits: Vec<f32> = robot
        .joints
        .iter()
        .map(|j| j.max_velocity.to_radians_per_second().0 / FRAME_RATE as f32)
        .collect();
    let fast_steps = played
        .chunks(n)
        .zip(played.chunks(n).skip(1))
        .map(|(a, b)| {
            a.iter()
                .zip(b)
                .zip(&limits)
                .filter(|((a, b), limit)| (*b - *a).abs() > **limit * 1.001)
                .count()
        })
        .collect();
    let mut trajectory = pamd_lab::servos::trajectory(robot, &played);
    let read = pamd_lab::servos::play_on_sim(robot, &mut trajectory, "live_set")?;
    Ok(Run {
        online_f,
        offline_f,
        silences,
        points: dance_points(&read, robot)?,
        fast_steps,
        segments: live.segments,
    })
}

/// Raw BAS of `points` over `from_s..to_s` against the `beats` there.
fn window_bas(
    points: &[[glam::Vec3; pamd::retarget::robot_fk::MOVING_POINTS]],
    beats: &[f64],
    from_s: f64,
    to_s: f64,
) -> Option<f64> {
    let (a, b) = (
        (from_s * FRAME_RATE) as usize,
        ((to_s * FRAME_RATE) as usize).min(points.len()),
    );
    if b <= a + 60 {
        return None;
    }
    let inside: Vec<usize> = beats
        .iter()
        .filter(|&&t| t >= from_s && t < to_s)
        .map(|&t| (t * FRAME_RATE).round() as usize - a)
        .filter(|&f| f < b - a)
        .collect();
    Some(beat_alignment(&points[a..b], &inside, 0).score)
}

/// `--pulse`: the presence gates' pulse and level over each file's music and its silences
/// (percentiles), and how much of each the gates called music.
fn pulse_table(files: &[SetFile], dir: &Path) -> anyhow::Result<()> {
    use pamd::live::stages::FeatureStage;
    println!(
        "| set | file | music: pulse p05 / p50, level p50 dBFS, called music | silences: pulse p50 / p95, level p50 dBFS, called music |"
    );
    println!("|---|---|---|---|");
    for f in files.iter().filter(|f| f.condition != "alone") {
        let samples = pamd::audio::load_mono(&f.path, SAMPLE_RATE)?;
        let mut stage = FeatureStage::new(TrackerConfig::default());
        let mut frames = Vec::new();
        for chunk in samples.chunks(pamd::features::HOP) {
            let update = stage.push(chunk)?;
            frames.push((
                update.level.pulse,
                update.level.rms_db,
                update.presence.is_music(),
            ));
        }
        let pick = |inside: &dyn Fn(f64) -> bool| {
            let mut sel: Vec<(f32, f32, bool)> = frames
                .iter()
                .enumerate()
                .filter(|(i, _)| inside(*i as f64 / FRAME_RATE))
                .map(|(_, v)| *v)
                .collect();
            let music = sel.iter().filter(|v| v.2).count() as f64 / sel.len().max(1) as f64;
            sel.sort_by(|a, b| a.0.total_cmp(&b.0));
            let q = |p: f64| {
                sel.get(((sel.len() as f64 - 1.0) * p) as usize)
                    .map_or(f32::NAN, |v| v.0)
            };
            let mut levels: Vec<f32> = sel.iter().map(|v| v.1).collect();
            levels.sort_by(f32::total_cmp);
            let level = levels.get(levels.len() / 2).copied().unwrap_or(f32::NAN);
            (q(0.05), q(0.5), q(0.95), level, music)
        };
        // Past the first 4 s of each stretch: the pulse's window is filling then.
        let m = pick(&|t| f.music.iter().any(|s| t >= s.start + 4.0 && t < s.end));
        let s = pick(&|t| f.silences.iter().any(|s| t >= s.0 + 4.0 && t < s.1));
        println!(
            "| {} | {} | {:.2} / {:.2}, {:.0}, {:.0}% | {:.2} / {:.2}, {:.0}, {:.0}% |",
            dir.display(),
            f.path
                .file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned()),
            m.0,
            m.1,
            m.3,
            100.0 * m.4,
            s.1,
            s.2,
            s.3,
            100.0 * s.4
        );
    }
    Ok(())
}

fn parse_list(list: &str) -> anyhow::Result<Vec<u64>> {
    list.split(',')
        .map(|s| {
            s.trim()
                .parse()
                .with_context(|| format!("'{s}' is not a seed"))
        })
        .collect()
}

fn main() -> anyhow::Result<()> {
    let mut seeds = vec![0u64];
    let mut only: Option<String> = None;
    let mut pulse = false;
    let mut dirs = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seeds" => seeds = parse_list(&args.next().context("--seeds needs a list")?)?,
            "--only" => only = Some(args.next().context("--only needs a condition")?),
            "--pulse" => pulse = true,
            "-h" | "--help" => {
                println!("live_set [--seeds 0,1] [--only COND] DIR... (see the program's header)");
                return Ok(());
            }
            _ if a.starts_with('-') => bail!("unknown option '{a}'"),
            _ => dirs.push(PathBuf::from(a)),
        }
    }
    if dirs.is_empty() {
        bail!("give the set's folder(s), made by lab/scripts/live_set.py");
    }
    if pulse {
        for dir in &dirs {
            pulse_table(&read_set(dir)?, dir)?;
        }
        return Ok(());
    }
    let robot = pamd::robot::load("op3")?;
    let idle = IdleCycle::new(&robot, LiveConfig::default().legs);
    println!(
        "| set | file | seed | online F | offline F | segments | silences: idle after, dancing after (s) | changes: BAS after / alone | fast goal steps near changes |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for dir in &dirs {
        let files = read_set(dir)?;
        for &seed in &seeds {
            // The grooves alone, to score the same bars of each as after a change.
            let mut alone = Vec::new();
            for f in files.iter().filter(|f| f.condition == "alone") {
                let r = run(f, &robot, &idle, seed)?;
                if let Some(m) = f.music.first() {
                    alone.push((m.style.clone(), m.bpm_end, m.beats.clone(), r.points));
                }
            }
            for f in files.iter().filter(|f| f.condition != "alone") {
                if only
                    .as_ref()
                    .is_some_and(|o| !f.condition.starts_with(o.as_str()))
                {
                    continue;
                }
                let r = run(f, &robot, &idle, seed)?;
                let silences: Vec<String> = r
                    .silences
                    .iter()
                    .map(|(i, b)| {
                        let s = |v: &Option<f64>| v.map_or("-".into(), |v| format!("{v:.1}"));
                        format!("{}, {}", s(i), s(b))
                    })
                    .collect();
                let changes: Vec<String> = f
                    .changes
                    .iter()
                    .map(|(t, kind, bpm)| {
                        // The song playing after the change, and its beat the change falls on:
                        // beats k + 4 to k + 36 of it here and in the same groove alone.
                        let song = f.music.iter().rfind(|m| m.start <= t + 0.5);
                        let k =
                            song.map_or(0, |m| m.beats.iter().filter(|&&b| b < t - 1e-6).count());
                        let span = |beats: &[f64]| {
                            let from = *beats.get(k + 4)?;
                            let to = beats.get(k + 36).copied().unwrap_or(*beats.last()?);
                            Some((from, to))
                        };
                        let bas = song
                            .and_then(|m| span(&m.beats))
                            .and_then(|(a, b)| window_bas(&r.points, &f.beats, a, b));
                        let reference = song.and_then(|m| {
                            let (_, _, beats, points) = alone
                                .iter()
                                .find(|(s, b, _, _)| *s == m.style && (b - bpm).abs() < 0.5)?;
                            let (a, b) = span(beats)?;
                            window_bas(points, beats, a, b)
                        });
                        let near = |frame: usize| (frame as f64 / FRAME_RATE - t).abs() <= 3.0;
                        let fast: usize = r
                            .fast_steps
                            .iter()
                            .enumerate()
                            .filter(|(i, _)| near(*i))
                            .map(|(_, n)| n)
                            .sum();
                        let cell = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.3}"));
                        format!("{kind} {}/{} ({fast})", cell(bas), cell(reference))
                    })
                    .collect();
                let fast_total: usize = r.fast_steps.iter().sum();
                println!(
                    "| {} | {} | {seed} | {:.3} | {:.3} | {} | {} | {} | {fast_total} |",
                    dir.display(),
                    f.path
                        .file_name()
                        .map_or(String::new(), |n| n.to_string_lossy().into_owned()),
                    r.online_f,
                    r.offline_f,
                    r.segments,
                    silences.join("; "),
                    changes.join("; "),
                );
            }
        }
    }
    Ok(())
}
