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
    pfc_and_unscaled(positions).map(|(pfc, _)| pfc)
}

/// PFC, and PFC without the scaling by the root's peak acceleration: the mean of
/// [`ContactTerm::skate`] × 10⁴, in (m/frame)² · m/s². One jolt of the root lowers PFC over the
/// whole dance; it does not move the unscaled form. `None` under three frames.
pub fn pfc_and_unscaled(positions: &[[Vec3; JOINTS]]) -> Option<(f64, f64)> {
    let terms = contact_terms(positions);
    if terms.is_empty() {
        return None;
    }
    let peak = terms.iter().map(|t| t.root_accel).fold(0.0, f64::max);
    let scale = if peak > 0.0 { peak } else { 1.0 };
    let unscaled = terms.iter().map(ContactTerm::skate).sum::<f64>() / terms.len() as f64 * 1e4;
    Some((unscaled / scale, unscaled))
}

/// PFC's integrand at one frame, before the root's acceleration is scaled by its peak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactTerm {
    /// The slower left foot joint's horizontal speed times the slower right one's, (m/frame)².
    pub feet: f64,
    /// The root's acceleration, its upward part clamped at zero, m/s².
    pub root_accel: f64,
}

impl ContactTerm {
    /// Feet that slide while the body accelerates: the product PFC averages.
    pub fn skate(&self) -> f64 {
        self.feet * self.root_accel
    }
}

/// PFC's integrand at frames 1..n−1 (the root's acceleration is centred there, the feet's
/// speed taken to the next frame, as EDGE does); empty under three frames.
pub fn contact_terms(positions: &[[Vec3; JOINTS]]) -> Vec<ContactTerm> {
    let dt = 1.0 / 30.0;
    positions
        .windows(3)
        .map(|w| {
            let mut a = (w[2][0] - 2.0 * w[1][0] + w[0][0]) / (dt * dt);
            a.z = a.z.max(0.0);
            let v = |k: usize| f64::from((w[2][FEET[k]] - w[1][FEET[k]]).truncate().length());
            ContactTerm {
                feet: v(0).min(v(1)) * v(2).min(v(3)),
                root_accel: f64::from(a.length()),
            }
        })
        .collect()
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

    #[test]
    fn a_jolt_of_the_root_over_planted_feet_lowers_pfc_and_not_its_unscaled_form() {
        // The body speeds up along x; the feet stay at the origin for the first ten frames,
        // then slide with it.
        let plain: Vec<[Vec3; JOINTS]> = (0..30)
            .map(|i| {
                let x = 0.001 * (i * i) as f32;
                let mut f = [Vec3::new(x, 0.0, 0.0); JOINTS];
                if i < 10 {
                    for k in FEET {
                        f[k] = Vec3::ZERO;
                    }
                }
                f
            })
            .collect();
        let mut jolted = plain.clone();
        jolted[4][0].x += 0.05;
        let (pfc_jolted, unscaled_jolted) = pfc_and_unscaled(&jolted).expect("frames");
        let (pfc_plain, unscaled_plain) = pfc_and_unscaled(&plain).expect("frames");
        assert!(pfc_jolted < 0.5 * pfc_plain);
        assert_eq!(unscaled_jolted, unscaled_plain);
        assert!(unscaled_plain > 0.0);
    }
}
