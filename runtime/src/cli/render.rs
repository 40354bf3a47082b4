//! `pamd render`: a dance and its robot as pictures (PNG sheet, GIF, HTML) or as BVH.

use super::out_file::OutFile;
use crate::motion::io::save;
use crate::motion::{Fps, Motion, fk, resample};
use crate::render::{Format, GifOptions, JointSeries, RobotFigure, Scene, format_from_path};
use crate::retarget::robot_fk::{body_angles, points};
use crate::retarget::{LegMode, Options, Retargeter, RobotTrajectory};
use crate::robot::Robot;
use anyhow::Context;
use clap::Args;
use glam::{Quat, Vec3};
use std::path::PathBuf;

/// Options of `pamd render`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
    pamd render dance.npz -o dance.png\n  \
    pamd render DANCE_W_3.npz --robot poppy_humanoid --seconds 20 -o waltz.gif\n  \
    pamd render dance.npz --music song.flac -o dance.html\n  \
    pamd render dance.pkl -o dance.bvh")]
pub struct RenderArgs {
    /// Dance file: pamd .npz, SMPL/AMASS .npz, AIST++ or EDGE .pkl, BVH of any humanoid
    /// skeleton, glTF/GLB (FBX: export it from Blender as glTF).
    file: PathBuf,
    /// Output: .png (key frames and servo plots), .gif (animation), .html (interactive), .bvh.
    #[arg(short, long)]
    output: PathBuf,
    /// Robot shown beside the dancer: a shipped name or a robot TOML file.
    #[arg(long, default_value = "op3")]
    robot: String,
    /// Leg mode of the retargeting shown.
    #[arg(long, value_enum, default_value_t = LegMode::Stance)]
    legs: LegMode,
    /// Music of the dance: its beats are marked on the plots and flash in the animation.
    #[arg(long)]
    music: Option<PathBuf>,
    /// Render only the first this many seconds.
    #[arg(long)]
    seconds: Option<f64>,
    /// GIF frames per second.
    #[arg(long, default_value_t = 15)]
    gif_fps: u32,
    /// GIF width in pixels.
    #[arg(long, default_value_t = 640)]
    width: u32,
    #[command(flatten)]
    read: super::dance_file::DanceFileArgs,
    /// Replace the output if it exists.
    #[arg(long)]
    force: bool,
}

/// Run `pamd render`.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let format = format_from_path(&args.output)?;
    let mut inputs = vec![args.file.as_path()];
    inputs.extend(args.music.as_deref());
    let target = OutFile::check(&args.output, &inputs, args.force)?;
    let motion = super::play::load_excerpt(&args.file, &args.read, args.seconds)?;
    if format == Format::Bvh {
        save(target.partial(), &motion)
            .with_context(|| format!("writing {}", args.output.display()))?;
        target.commit()?;
        eprintln!(
            "wrote {} frames to {}",
            motion.poses.len(),
            args.output.display()
        );
        return Ok(());
    }
    let motion = resample::to_fps(&motion, Fps::CONTRACT);
    let robot = crate::robot::load(&args.robot)
        .with_context(|| format!("loading robot '{}'", args.robot))?;
    args.legs.check(&robot)?;
    let trajectory = Retargeter::new(
        &robot,
        Options {
            leg_mode: args.legs,
            ..Options::default()
        },
    )
    .motion(&motion);
    let beats_s = match &args.music {
        Some(song) => music_beats(song)?,
        None => Vec::new(),
    };
    let title = format!(
        "{} on {} ({:?} legs)",
        args.file
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        robot.name,
        args.legs
    );
    let scene = scene(title, &motion, &robot, &trajectory, beats_s);
    match format {
        Format::Png => crate::render::png(&scene, target.partial())?,
        Format::Gif => crate::render::gif(
            &scene,
            target.partial(),
            GifOptions {
                fps: args.gif_fps,
                width: args.width,
                max_seconds: None,
            },
        )?,
        Format::Html => crate::render::html(&scene, target.partial())?,
        Format::Bvh => unreachable!("handled above"),
    }
    target.commit()?;
    eprintln!("wrote {}", args.output.display());
    Ok(())
}

/// Beat times of a song, seconds, from the feature extractor's beat track.
pub fn music_beats(song: &std::path::Path) -> anyhow::Result<Vec<f64>> {
    use crate::features::{BEAT, Extractor, FRAME_RATE, SAMPLE_RATE};
    let samples = crate::audio::load_mono(song, SAMPLE_RATE)?;
    let features = Extractor::new()
        .offline(&samples)
        .with_context(|| format!("music features of {}", song.display()))?;
    Ok(features
        .events(BEAT.start)
        .into_iter()
        .map(|f| f as f64 / FRAME_RATE)
        .collect())
}

/// The dancer in its heading frame (pelvis over the origin, facing +x) and the robot beside it.
pub(crate) fn scene(
    title: String,
    motion: &Motion,
    robot: &Robot,
    trajectory: &RobotTrajectory,
    beats_s: Vec<f64>,
) -> Scene {
    let k = &robot.kinematics;
    let standing = k.thigh.0 + k.shank.0 + k.ankle_height.0;
    let human = motion
        .poses
        .iter()
        .map(|pose| {
            let g = fk::forward(pose);
            let forward = g.rotations[0] * Vec3::Z;
            let turn = Quat::from_rotation_z(-forward.y.atan2(forward.x));
            let pelvis = g.positions[0];
            let floor = g
                .positions
                .iter()
                .map(|p| p.z)
                .fold(f32::INFINITY, f32::min);
            g.positions
                .map(|p| turn * Vec3::new(p.x - pelvis.x, p.y - pelvis.y, p.z - floor))
        })
        .collect();
    let figures = (0..trajectory.frames())
        .map(|f| {
            let p = points(robot, &body_angles(robot, trajectory.frame(f)));
            let lift = Vec3::new(0.0, 0.0, standing);
            let mut segments = vec![(p.pelvis, p.neck), (p.neck, p.head)];
            for arm in p.arms {
                segments.push((p.neck, arm[0]));
                segments.extend(arm.windows(2).map(|w| (w[0], w[1])));
            }
            for leg in p.legs {
                segments.push((p.pelvis, leg[0]));
                segments.extend(leg.windows(2).map(|w| (w[0], w[1])));
            }
            RobotFigure {
                segments: segments
                    .into_iter()
                    .map(|(a, b)| (a + lift, b + lift))
                    .collect(),
                scale_note: format!(
                    "{} drawn at human height ({:.2} m legs)",
                    robot.name,
                    k.thigh.0 + k.shank.0
                ),
            }
        })
        .collect();
    let joints = robot
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| JointSeries {
            name: joint.name.clone(),
            min_deg: joint.min.0,
            max_deg: joint.max.0,
            angle_deg: trajectory
                .column(j)
                .into_iter()
                .map(f32::to_degrees)
                .collect(),
            measured_deg: None,
        })
        .collect();
    Scene {
        title,
        fps: trajectory.fps().get(),
        human,
        robot: figures,
        joints,
        beats_s,
    }
}
