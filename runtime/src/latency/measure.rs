//! The delay between each click and the probe joint's turning point in the servos'
//! read-back, and their median.

use crate::eval::tracking::RobotRecording;

/// Clicks at the start left out: the swing starts on the third and settles over two more.
const SETTLE_CLICKS: usize = 5;

/// What the procedure measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Latency {
    /// Median delay from a click to the joint's turn, seconds.
    pub median_s: f64,
    /// Half the spread between the 10th and 90th percentile delays, seconds.
    pub spread_s: f64,
    /// Each turn's delay, seconds.
    pub delays_s: Vec<f64>,
}

/// The delays of the turns of joint `joint` in `rec` (dance rows at music time
/// `music_at_dance_start_s` on) after each of `clicks` (music seconds, evenly spaced), past
/// the first few; `None` when fewer than five turns were found.
pub fn measure(
    rec: &RobotRecording,
    joint: usize,
    music_at_dance_start_s: f64,
    clicks: &[f64],
) -> Option<Latency> {
    let n = rec.joints;
    let dance: Vec<usize> = (0..rec.phase.len())
        .filter(|&i| rec.phase[i] == 1)
        .collect();
    let t0 = f64::from(rec.t_s[*dance.first()?]);
    let series: Vec<(f64, f64)> = dance
        .iter()
        .map(|&i| {
            let t = f64::from(rec.t_s[i]) - t0 + music_at_dance_start_s;
            (t, f64::from(rec.present_rad[i * n + joint]))
        })
        .filter(|(_, y)| y.is_finite())
        .collect();
    let mut delays = Vec::new();
    for k in SETTLE_CLICKS..clicks.len().saturating_sub(1) {
        let (c, period) = (clicks[k], clicks[k + 1] - clicks[k]);
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        let window: Vec<usize> = (0..series.len())
            .filter(|&i| (series[i].0 - c).abs() <= period / 2.0)
            .collect();
        let Some(&best) = window
            .iter()
            .max_by(|&&a, &&b| (sign * series[a].1).total_cmp(&(sign * series[b].1)))
        else {
            continue;
        };
        // A turn inside the window, not at its edge; refined by a parabola through three rows.
        if best == window[0] || best == *window.last()? {
            continue;
        }
        let (a, b, d) = (series[best - 1], series[best], series[best + 1]);
        let curvature = a.1 - 2.0 * b.1 + d.1;
        let dt = (d.0 - a.0) / 2.0;
        let shift = if curvature.abs() > 1e-12 {
            (0.5 * (a.1 - d.1) / curvature).clamp(-1.0, 1.0) * dt
        } else {
            0.0
        };
        delays.push(b.0 + shift - c);
    }
    if delays.len() < 5 {
        return None;
    }
    let mut sorted = delays.clone();
    sorted.sort_by(f64::total_cmp);
    let at = |q: f64| sorted[((sorted.len() - 1) as f64 * q).round() as usize];
    Some(Latency {
        median_s: at(0.5),
        spread_s: (at(0.9) - at(0.1)) / 2.0,
        delays_s: delays,
    })
}
