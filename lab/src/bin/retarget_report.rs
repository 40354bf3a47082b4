//! Retargeting measures on dance-with-melody: limb-direction error between dancer and robot
//! per joint group, and beat alignment (BAS) of the dancer's and the robot's motion against
//! the same music, for every aligned file and shipped robot.
//!
//!     cargo run --release -p pamd-lab --bin retarget_report -- [DATA_DIR] [--legs full]
//!
//! DATA_DIR defaults to ../shared/data/dance-with-melody. Kinematic beats are local minima of
//! the mean joint speed (all 24 SMPL joints for the dancer, every body point for the robot,
//! both relative to the pelvis); music beats come from the feature extractor's beat track.

use glam::Vec3;
use pamd::eval::bas::{beat_align_score, kinematic_beats};
use pamd::features::{BEAT, Extractor, SAMPLE_RATE};
use pamd::motion::io::{LoadOptions, load};
use pamd::motion::{Fps, fk, resample};
use pamd::retarget::human::HumanFrame;
use pamd::retarget::measures::limb_error;
use pamd::retarget::robot_fk::{body_angles, elbow_axes, points};
use pamd::retarget::{LegMode, Options, Retargeter};
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let legs = if args.iter().any(|a| a == "full") {
        LegMode::Full
    } else {
        LegMode::Stance
    };
    let dir = args
        .iter()
        .find(|a| !a.starts_with("--") && *a != "full")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/dance-with-melody")
        });
    let robots: Vec<_> = pamd::robot::shipped()
        .iter()
        .map(|(name, _)| pamd::robot::load(name))
        .collect::<Result<_, _>>()?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "flac"))
        .collect();
    files.sort();

    println!(
        "legs: {legs:?}; limb-direction error in degrees (arms: upper arm + forearm, chest frame; legs: thigh + shank, pelvis frame)"
    );
    print!("{:<12} {:>6} {:>7}", "file", "beats", "BAS hum");
    for r in &robots {
        print!(
            " | {:>16} {:>6} {:>6} {:>7}",
            r.name, "arms°", "legs°", "BAS rob"
        );
    }
    println!();
    let mut totals = vec![[0.0f64; 4]; robots.len()];
    let mut human_bas_total = 0.0;
    for song in &files {
        let motion_path = song.with_extension("npz");
        let motion = load(
            &motion_path,
            &LoadOptions {
                trim_non_finite: true,
                ..LoadOptions::default()
            },
        )?;
        let motion = resample::to_fps(&motion, Fps::CONTRACT);
        let samples = pamd::audio::load_mono(song, SAMPLE_RATE)?;
        let features = Extractor::new().offline(&samples)?;
        let music: Vec<usize> = features.events(BEAT.start);
        let humans: Vec<HumanFrame> = motion
            .poses
            .iter()
            .map(|p| HumanFrame::from_globals(&fk::forward(p)))
            .collect();
        let human_points: Vec<Vec<Vec3>> = motion
            .poses
            .iter()
            .map(|p| {
                let g = fk::forward(p);
                g.positions.iter().map(|q| *q - g.positions[0]).collect()
            })
            .collect();
        let human_bas = beat_align_score(&music, &kinematic_beats(&human_points));
        human_bas_total += human_bas;
        print!(
            "{:<12} {:>6} {:>7.3}",
            song.file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
            music.len(),
            human_bas
        );
        for (r, robot) in robots.iter().enumerate() {
            let trajectory = Retargeter::new(
                robot,
                Options {
                    leg_mode: legs,
                    ..Options::default()
                },
            )
            .motion(&motion);
            let axes = elbow_axes(robot);
            let (mut arms, mut legs_err) = (0.0f64, 0.0f64);
            let mut robot_points = Vec::with_capacity(trajectory.frames());
            for (f, human) in humans.iter().enumerate().take(trajectory.frames()) {
                let angles = body_angles(robot, trajectory.frame(f));
                let e = limb_error(human, &angles, axes);
                arms += f64::from(e.arms_deg);
                legs_err += f64::from(e.legs_deg);
                robot_points.push(points(robot, &angles).moving());
            }
            let n = trajectory.frames().max(1) as f64;
            let robot_bas = beat_align_score(&music, &kinematic_beats(&robot_points));
            print!(
                " | {:>16} {:>6.1} {:>6.1} {:>7.3}",
                "",
                arms / n,
                legs_err / n,
                robot_bas
            );
            totals[r][0] += arms / n;
            totals[r][1] += legs_err / n;
            totals[r][2] += robot_bas;
            totals[r][3] += 1.0;
        }
        println!();
    }
    let files_n = files.len().max(1) as f64;
    print!(
        "{:<12} {:>6} {:>7.3}",
        "mean",
        "",
        human_bas_total / files_n
    );
    for t in &totals {
        let n = t[3].max(1.0);
        print!(
            " | {:>16} {:>6.1} {:>6.1} {:>7.3}",
            "",
            t[0] / n,
            t[1] / n,
            t[2] / n
        );
    }
    println!();
    Ok(())
}
