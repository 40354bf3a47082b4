//! Physical foot contact (PFC) as EDGE defines it (Tseng et al. 2023, `calc_physical_score`):
//! the mean over frames of (the slower left foot joint's horizontal speed) × (the slower
//! right one's) × (the root's acceleration, its upward part clamped at zero, scaled by its
//! maximum), × 10⁴. Low is good: a body that accelerates has a foot planted.

use crate::motion::skeleton::JOINTS;
use glam::Vec3;

/// SMPL joints EDGE takes as the feet: left ankle, left toe, right ankle, right toe.
const FEET: [usize; 4] = [7, 10, 8, 11];

/// PFC of joint positions (z-up world, metres, 30 fps); `None` under three frames.
pub fn pfc(positions: &[[Vec3; JOINTS]]) -> Option<f64> {
    if positions.len() < 3 {
        return None;
    }
    let dt = 1.0 / 30.0;
    let root_v: Vec<Vec3> = positions
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]) / dt)
        .collect();
    let root_a: Vec<f64> = root_v
        .windows(2)
        .map(|w| {
            let mut a = (w[1] - w[0]) / dt;
            a.z = a.z.max(0.0);
            f64::from(a.length())
        })
        .collect();
    let peak = root_a.iter().copied().fold(0.0, f64::max);
    let scale = if peak > 0.0 { peak } else { 1.0 };
    let total: f64 = positions
        .windows(3)
        .zip(&root_a)
        .map(|(w, a)| {
            let v = |k: usize| {
                let d = w[2][FEET[k]] - w[1][FEET[k]];
                f64::from(d.truncate().length())
            };
            v(0).min(v(1)) * v(2).min(v(3)) * a / scale
        })
        .sum();
    Some(total / root_a.len() as f64 * 1e4)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still() -> [Vec3; JOINTS] {
        [Vec3::ZERO; JOINTS]
    }

    #[test]
    fn sliding_feet_while_accelerating_score_and_planted_feet_do_not() {
        // The body speeds up along x; in `sliding` every joint moves with it.
        let n = 30;
        let sliding: Vec<[Vec3; JOINTS]> = (0..n)
            .map(|i| {
                let x = 0.001 * (i * i) as f32;
                [Vec3::new(x, 0.0, 0.0); JOINTS]
            })
            .collect();
        let mut planted = sliding.clone();
        // The left toe and the right ankle stay put: both feet planted.
        for f in &mut planted {
            f[10] = Vec3::ZERO;
            f[8] = Vec3::ZERO;
        }
        let slide = pfc(&sliding).expect("30 frames");
        assert!(slide > 1.0, "{slide}");
        assert!(pfc(&planted).expect("30 frames").abs() < 1e-9);
        assert_eq!(pfc(&vec![still(); 20]), Some(0.0));
        assert_eq!(pfc(&vec![still(); 2]), None);
    }

    #[test]
    fn upward_acceleration_counts_and_downward_does_not() {
        // Feet slide sideways at constant speed; the root accelerates up or down.
        let frames = |up: f32| -> Vec<[Vec3; JOINTS]> {
            (0..10)
                .map(|i| {
                    let mut f = [Vec3::new(0.01 * i as f32, 0.0, 0.0); JOINTS];
                    f[0] = Vec3::new(0.0, 0.0, up * (i * i) as f32);
                    f
                })
                .collect()
        };
        assert!(pfc(&frames(0.001)).expect("frames") > 0.0);
        assert_eq!(pfc(&frames(-0.001)), Some(0.0));
    }
}
