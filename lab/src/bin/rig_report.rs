//! Per-file report of the BVH/glTF retargeting on real captures of other rigs: how far each
//! SMPL bone's direction is from its source bone's (limbs, spine and neck apart from the
//! bones leaving the pelvis and the chest, which follow their branch's fitted frame and so
//! show where the rig's hips and shoulders sit otherwise than SMPL's), how the feet's height above the floor
//! compares with the source's (scaled by leg length), and the OP3's limb-direction error
//! against the retargeted dancer with stance legs.
//!
//!     cargo run --release -p pamd-lab --bin rig_report -- [FILE[=MAP.toml] ...]
//!
//! Without files: every fixture in tests/fixtures/motion/bvh and gltf (Cesium Man with its map).

use std::path::PathBuf;

use pamd::motion::io::{LoadOptions, bvh, gltf};
use pamd::motion::rig::{RigRetarget, SkeletonMap, SmplMapping, SourceMotion};
use pamd::motion::skeleton::Joint;
use pamd::motion::{Fps, Metadata, Motion, fk, resample};
use pamd::retarget::human::HumanFrame;
use pamd::retarget::measures::limb_error;
use pamd::retarget::robot_fk::{body_angles, elbow_axes};
use pamd::retarget::{Options, Retargeter};

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/motion");
    let mut files: Vec<(PathBuf, Option<PathBuf>)> = std::env::args()
        .skip(1)
        .map(|a| match a.split_once('=') {
            Some((f, m)) => (PathBuf::from(f), Some(PathBuf::from(m))),
            None => (PathBuf::from(a), None),
        })
        .collect();
    if files.is_empty() {
        let mut bvhs: Vec<PathBuf> = std::fs::read_dir(root.join("bvh"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
            .collect();
        bvhs.sort();
        files.extend(bvhs.into_iter().map(|p| (p, None)));
        files.push((
            root.join("gltf/cesium_man.gltf"),
            Some(root.join("gltf/cesium_man.map.toml")),
        ));
    }
    let op3 = pamd::robot::load("op3")?;
    println!(
        "| file | family | frames | limb and spine bones' direction, mean / max | branch bones' direction, mean / max | ankle height vs source, mean / max | OP3 limb error, arms / legs |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (file, map) in files {
        let options = LoadOptions {
            skeleton_map: map.as_deref().map(SkeletonMap::read).transpose()?,
            trim_non_finite: true,
            ..LoadOptions::default()
        };
        let source: SourceMotion = match file.extension().and_then(|e| e.to_str()) {
            Some("gltf" | "glb") => gltf::read_source(&file, &options)?,
            _ => bvh::parse_source(&std::fs::read_to_string(&file)?, &file, &options)?,
        };
        let mapping = SmplMapping::find(&source.rig, options.skeleton_map.as_ref())?;
        let retarget = RigRetarget::new(&source.rig, &mapping, &source.frames, options.up);
        let world = retarget.world();
        let src = |j: Joint| mapping.source[j.index()];
        let (mut dir_sum, mut dir_max, mut dir_n) = ([0.0f64; 2], [0.0f32; 2], [0usize; 2]);
        let mut heights = Vec::new();
        let mut poses = Vec::with_capacity(source.frames.len());
        for f in &source.frames {
            let g = source.rig.forward(f);
            let pose = retarget.pose(&g);
            let smpl = fk::forward(&pose).positions;
            for j in Joint::ALL {
                let (Some(p), Some(s), Some(sp)) = (j.parent(), src(j), j.parent().and_then(src))
                else {
                    continue;
                };
                // Bones that leave the pelvis or the chest take the branch's fitted frame.
                let branch = usize::from(matches!(p, Joint::Pelvis | Joint::Spine3));
                let a = smpl[j.index()] - smpl[p.index()];
                let b = world * (g.positions[s] - g.positions[sp]);
                // A source bone of no length (CMU's LowerBack, LHipJoint) has no direction.
                if b.length() < 0.02 * retarget.source_leg {
                    continue;
                }
                if let (Some(a), Some(b)) = (a.try_normalize(), b.try_normalize()) {
                    let e = a.angle_between(b).to_degrees();
                    dir_sum[branch] += f64::from(e);
                    dir_max[branch] = dir_max[branch].max(e);
                    dir_n[branch] += 1;
                }
            }
            let mut h = [0.0f32; 4];
            for (k, j) in [Joint::LAnkle, Joint::RAnkle].into_iter().enumerate() {
                if let Some(s) = src(j) {
                    h[k] = (world * g.positions[s]).z * retarget.scale;
                    h[k + 2] = smpl[j.index()].z;
                }
            }
            heights.push(h);
            poses.push(pose);
        }
        // Heights above each one's own floor: the lowest ankle over the take.
        let floor = |k: usize| {
            heights
                .iter()
                .map(|h| h[k].min(h[k + 1]))
                .fold(f32::INFINITY, f32::min)
        };
        let (src_floor, smpl_floor) = (floor(0), floor(2));
        let (mut h_sum, mut h_max) = (0.0f64, 0.0f32);
        for h in &heights {
            for k in 0..2 {
                let d = ((h[k] - src_floor) - (h[k + 2] - smpl_floor)).abs();
                h_sum += f64::from(d);
                h_max = h_max.max(d);
            }
        }
        let motion = resample::to_fps(
            &Motion {
                fps: source.fps,
                poses,
                contacts: None,
                meta: Metadata::default(),
            },
            Fps::CONTRACT,
        );
        let trajectory = Retargeter::new(&op3, Options::default()).motion(&motion);
        let axes = elbow_axes(&op3);
        let (mut arms, mut legs) = (0.0f64, 0.0f64);
        for f in 0..trajectory.frames().min(motion.len()) {
            let human = HumanFrame::from_globals(&fk::forward(&motion.poses[f]));
            let e = limb_error(&human, &body_angles(&op3, trajectory.frame(f)), axes);
            arms += f64::from(e.arms_deg);
            legs += f64::from(e.legs_deg);
        }
        let n = trajectory.frames().max(1) as f64;
        let names: Vec<String> = source.rig.joints.iter().map(|j| j.name.clone()).collect();
        println!(
            "| {} | {} | {} | {:.2}° / {:.1}° | {:.1}° / {:.1}° | {:.2} / {:.2} cm | {:.1}° / {:.1}° |",
            file.file_name()
                .map_or_else(String::new, |f| f.to_string_lossy().into_owned()),
            pamd::motion::rig::names::family(&names),
            source.frames.len(),
            dir_sum[0] / dir_n[0].max(1) as f64,
            dir_max[0],
            dir_sum[1] / dir_n[1].max(1) as f64,
            dir_max[1],
            100.0 * h_sum / (2 * heights.len()).max(1) as f64,
            100.0 * h_max,
            arms / n,
            legs / n
        );
    }
    Ok(())
}
