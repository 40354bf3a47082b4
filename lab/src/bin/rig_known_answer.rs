//! Known-answer table of the BVH reader: dance-with-melody dances written onto the synthetic
//! rigs of `pamd::motion::rig::rerig` (six naming families; T-pose, A-pose and bones along
//! their own axes; units, up axes, extra roots, hip and twist joints) as BVH and as glTF,
//! and read back.
//!
//!     cargo run --release -p pamd-lab --bin rig_known_answer -- [DATA_DIR] [--seconds S] [--joints]
//!
//! Per rig, over every file: SMPL local rotation error (the joints the rig carries) and
//! joint position error, mean and 95th percentile; `--joints` adds each joint's mean.

use std::path::{Path, PathBuf};

use pamd::motion::io::{LoadOptions, bvh, gltf, load};
use pamd::motion::resample::to_fps;
use pamd::motion::rig::rerig::{as_written, carried, compare, known_answer_rigs, to_bvh, to_gltf};
use pamd::motion::{Fps, Motion};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let per_joint = args.iter().any(|a| a == "--joints");
    let seconds: f64 = args
        .iter()
        .position(|a| a == "--seconds")
        .and_then(|i| args.get(i + 1))
        .map_or(Ok(60.0), |s| s.parse())?;
    let dir = args
        .iter()
        .find(|a| !a.starts_with("--") && a.parse::<f64>().is_err())
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/dance-with-melody")
        });
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "npz"))
        .collect();
    files.sort();
    let options = LoadOptions {
        trim_non_finite: true,
        ..LoadOptions::default()
    };
    let dances: Vec<Motion> = files
        .iter()
        .map(|f| {
            let mut m = to_fps(&load(f, &options)?, Fps::CONTRACT);
            m.poses.truncate((seconds * 30.0) as usize);
            Ok(m)
        })
        .collect::<anyhow::Result<_>>()?;
    println!(
        "{} files, first {seconds} s each, from {}\n",
        dances.len(),
        dir.display()
    );
    println!("| rig | rotation mean | rotation p95 | position mean | position p95 |");
    println!("|---|---|---|---|---|");
    for ((name, spec), as_gltf) in known_answer_rigs()
        .into_iter()
        .flat_map(|r| [(r, false), (r, true)])
    {
        let joints = carried(spec.family);
        let (mut both, mut reads) = (Vec::new(), Vec::new());
        for m in &dances {
            let options = LoadOptions::default();
            let read = if as_gltf {
                gltf::parse(
                    to_gltf(m, &spec).as_bytes(),
                    Path::new("rig.gltf"),
                    &options,
                )?
            } else {
                bvh::parse(&to_bvh(m, &spec), Path::new("rig.bvh"), &options)?
            };
            both.push(as_written(m, &spec));
            reads.push(read);
        }
        let name = format!("{name}, {}", if as_gltf { "glTF" } else { "BVH" });
        let cat = |ms: &[Motion]| Motion {
            poses: ms.iter().flat_map(|m| m.poses.iter().copied()).collect(),
            ..ms[0].clone()
        };
        let (a, b) = (cat(&both), cat(&reads));
        let e = compare(&a, &b, &joints);
        println!(
            "| {name} | {:.2}° | {:.2}° | {:.2} mm | {:.2} mm |",
            e.rotation_mean_deg,
            e.rotation_p95_deg,
            e.position_mean_m * 1000.0,
            e.position_p95_m * 1000.0
        );
        if per_joint {
            for j in &joints {
                let e = compare(&a, &b, &[*j]);
                println!(
                    "|   {} | {:.2}° | {:.2}° | | |",
                    j.name(),
                    e.rotation_mean_deg,
                    e.rotation_p95_deg
                );
            }
        }
    }
    Ok(())
}
