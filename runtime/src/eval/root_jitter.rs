//! How hard, and how fast, the root (pelvis) accelerates: its rms acceleration and the share
//! of that acceleration's energy above [`JITTER_HZ`]. A dancer's root accelerates with the
//! steps and the bounce, mostly below it; frame-to-frame jitter sits above it, up to 15 Hz at
//! 30 fps. Read beside PFC, which divides by the root's peak acceleration: jitter raises that
//! peak and so lowers PFC without planting a foot.

use crate::motion::Fps;
use crate::motion::skeleton::JOINTS;
use glam::Vec3;
use realfft::RealFftPlanner;

/// Where jitter begins: the top third of a 30 fps spectrum.
pub const JITTER_HZ: f64 = 10.0;
const FPS: f64 = Fps::CONTRACT.get();

/// The root's acceleration over a dance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootJitter {
    /// Root-mean-square acceleration of the root, m/s².
    pub rms_m_s2: f64,
    /// Share of the acceleration's energy (x, y and z summed) at or above [`JITTER_HZ`].
    pub above_jitter_hz: f64,
}

/// The root's acceleration of joint positions (30 fps, metres); `None` under three frames or
/// for a root that never accelerates.
pub fn root_jitter(positions: &[[Vec3; JOINTS]]) -> Option<RootJitter> {
    let accel: Vec<Vec3> = positions
        .windows(3)
        .map(|w| (w[2][0] - 2.0 * w[1][0] + w[0][0]) * (FPS * FPS) as f32)
        .collect();
    if accel.is_empty() {
        return None;
    }
    let rms = (accel
        .iter()
        .map(|a| f64::from(a.length_squared()))
        .sum::<f64>()
        / accel.len() as f64)
        .sqrt();
    let n = accel.len();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut spectrum = fft.make_output_vec();
    let (mut total, mut high) = (0.0, 0.0);
    for axis in 0..3 {
        let mut signal: Vec<f64> = accel.iter().map(|a| f64::from(a[axis])).collect();
        fft.process(&mut signal, &mut spectrum).ok()?;
        for (k, c) in spectrum.iter().enumerate() {
            // The one-sided spectrum: every bin but 0 and n/2 stands for two.
            let both_sides = if k == 0 || 2 * k == n { 1.0 } else { 2.0 };
            let energy = both_sides * c.norm_sqr();
            total += energy;
            if k as f64 * FPS / n as f64 >= JITTER_HZ {
                high += energy;
            }
        }
    }
    (total > 0.0).then(|| RootJitter {
        rms_m_s2: rms,
        above_jitter_hz: high / total,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The root moving as `x(t)` along x, every other joint at the origin.
    fn dance(x: impl Fn(f64) -> f64) -> Vec<[Vec3; JOINTS]> {
        (0..300)
            .map(|i| {
                let mut p = [Vec3::ZERO; JOINTS];
                p[0].x = x(i as f64 / FPS) as f32;
                p
            })
            .collect()
    }

    #[test]
    fn a_slow_sway_is_not_jitter_and_a_frame_to_frame_shake_is() {
        let sway = root_jitter(&dance(|t| 0.05 * (2.0 * std::f64::consts::PI * t).sin())).unwrap();
        let shake = root_jitter(&dance(|t| {
            0.002
                * if (t * FPS).round() as i64 % 2 == 0 {
                    1.0
                } else {
                    -1.0
                }
        }))
        .unwrap();
        assert!(sway.above_jitter_hz < 0.01, "{sway:?}");
        assert!(shake.above_jitter_hz > 0.99, "{shake:?}");
        // A 5 cm, 1 Hz sway accelerates at 0.05 (2π)² / √2 m/s² rms.
        let expected = 0.05 * (2.0 * std::f64::consts::PI).powi(2) / 2f64.sqrt();
        assert!(
            (sway.rms_m_s2 - expected).abs() < 0.02 * expected,
            "{sway:?}"
        );
        // ±2 mm every frame: the second difference is ±8 mm a frame², 7.2 m/s².
        assert!((shake.rms_m_s2 - 7.2).abs() < 0.05, "{shake:?}");
    }

    #[test]
    fn a_still_or_short_root_has_no_figure() {
        assert_eq!(root_jitter(&dance(|_| 0.3)), None);
        assert_eq!(root_jitter(&dance(|t| t)[..2]), None);
    }
}
