//! Where the plausibility threshold comes from: the shipped pose prior's distances over every
//! frame of the held-out dance-with-melody files (`models/split.toml`), at 30 fps.
//!
//!     cargo run --release -p pamd-lab --bin plausibility_threshold [SHARED_DIR]
//!
//! SHARED_DIR defaults to `../shared` beside the repository (or `PAMD_SHARED`).

use pamd::eval::plausibility::{PoseScorer, quantile};
use pamd::model::{Manifest, Threads, default_dir};
use pamd::motion::io::{LoadOptions, load};
use pamd::motion::{Fps, resample};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let shared = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("PAMD_SHARED").map(PathBuf::from))
        .unwrap_or_else(|| repo.join("../shared"));
    let split: toml::Value =
        toml::from_str(&std::fs::read_to_string(repo.join("models/split.toml"))?)?;
    let heldout: Vec<String> = split["heldout"]
        .as_array()
        .ok_or("models/split.toml: no heldout list")?
        .iter()
        .filter_map(|v| v.as_str().map(str::to_owned))
        .collect();
    let manifest = Manifest::load(&default_dir())?;
    let mut scorer = PoseScorer::load(&manifest, Threads::ONE)?;
    let mut all = Vec::new();
    println!(
        "{:<12} {:>7} {:>7} {:>7} {:>7}",
        "file", "frames", "p50", "p99", "max"
    );
    for name in &heldout {
        let path = shared
            .join("data/dance-with-melody")
            .join(format!("{name}.npz"));
        let motion = load(
            &path,
            &LoadOptions {
                trim_non_finite: true,
                ..LoadOptions::default()
            },
        )?;
        let motion = resample::to_fps(&motion, Fps::CONTRACT);
        let mut d = Vec::new();
        scorer.score(&motion.poses, &mut d)?;
        let mut v: Vec<f32> = d.iter().map(|r| r.0).collect();
        v.sort_by(f32::total_cmp);
        println!(
            "{name:<12} {:>7} {:>7.4} {:>7.4} {:>7.4}",
            v.len(),
            quantile(&v, 0.5).unwrap_or(f32::NAN),
            quantile(&v, 0.99).unwrap_or(f32::NAN),
            v.last().copied().unwrap_or(f32::NAN)
        );
        all.extend(v);
    }
    all.sort_by(f32::total_cmp);
    println!("all {} frames:", all.len());
    for q in [0.5, 0.9, 0.95, 0.99, 0.999, 1.0] {
        println!(
            "  p{:<5} {:.4} rad",
            q * 100.0,
            quantile(&all, q).unwrap_or(f32::NAN)
        );
    }
    Ok(())
}
