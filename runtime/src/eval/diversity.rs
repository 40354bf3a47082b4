//! Pose diversity: the mean pairwise distance between dances (or windows of one dance) in
//! root-relative joint positions, as `models/pamd/evaluate.py` measures it: for two equal-
//! length sequences, the mean over frames of the Euclidean distance of their 24 × 3
//! root-relative positions, divided by √24 (so it reads as metres per joint).
//!
//! Bailando's and EDGE's Div_k and Div_g take the same mean pairwise distance over
//! hand-made kinetic and geometric features; positions are what this project's trainer reports.

use crate::motion::skeleton::JOINTS;
use glam::Vec3;

/// Frames of one window: 5 s at 30 fps, the model's window.
pub const WINDOW_FRAMES: usize = 150;

fn distance(a: &[[Vec3; JOINTS]], b: &[[Vec3; JOINTS]]) -> f64 {
    let n = a.len().min(b.len());
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(fa, fb)| {
            let sq: f32 = fa
                .iter()
                .zip(fb)
                .map(|(pa, pb)| ((*pa - fa[0]) - (*pb - fb[0])).length_squared())
                .sum();
            f64::from(sq).sqrt()
        })
        .sum();
    sum / n.max(1) as f64 / (JOINTS as f64).sqrt()
}

/// Mean pairwise distance between sequences (each cut to the shorter of a pair), metres;
/// `None` under two sequences.
pub fn diversity(sequences: &[&[[Vec3; JOINTS]]]) -> Option<f64> {
    let n = sequences.len();
    if n < 2 {
        return None;
    }
    let mut total = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            total += distance(sequences[i], sequences[j]);
        }
    }
    Some(total / (n * (n - 1) / 2) as f64)
}

/// Diversity of one dance over its non-overlapping windows of [`WINDOW_FRAMES`] (a trailing
/// partial window is left out); `None` under two whole windows.
pub fn window_diversity(positions: &[[Vec3; JOINTS]]) -> Option<f64> {
    let windows: Vec<&[[Vec3; JOINTS]]> = positions.chunks_exact(WINDOW_FRAMES).collect();
    diversity(&windows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_is_root_relative_and_per_joint() {
        let a = vec![[Vec3::ZERO; JOINTS]; 4];
        // Everything translated: no pose difference.
        let moved = vec![[Vec3::new(3.0, 1.0, 0.0); JOINTS]; 4];
        assert_eq!(diversity(&[&a, &moved]), Some(0.0));
        // Every joint but the root 0.1 m higher: √(23 × 0.01) / √24 per frame.
        let mut raised = a.clone();
        for f in &mut raised {
            for p in &mut f[1..] {
                p.z = 0.1;
            }
        }
        let want = (23.0f64 * 0.01).sqrt() / 24f64.sqrt();
        let got = diversity(&[&a, &raised]).expect("two");
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        // Three sequences: the mean of the three pairs.
        let three = diversity(&[&a, &raised, &moved]).expect("three");
        assert!((three - 2.0 * want / 3.0).abs() < 1e-6, "{three}");
        assert_eq!(diversity(&[&a]), None);
        assert_eq!(window_diversity(&a), None);
    }
}
