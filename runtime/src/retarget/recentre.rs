//! Re-centring: a joint that the dance's pose holds past a limit (the ballroom hold raises
//! the leading arm past what an OP3's shoulder allows) would sit flat against it; its slow
//! part is moved back inside instead, so the motion around that pose shows.

/// Seconds over which a joint's slow centre and its motion around it are measured.
pub const WINDOW_S: f64 = 2.0;

/// The share of the range the motion around the centre may claim on each side.
const MAX_SWING_SHARE: f32 = 0.4;

/// Moving mean of `values` over `half` frames each side (fewer at the ends).
fn moving_mean(values: &[f32], half: usize) -> Vec<f32> {
    let mut prefix = Vec::with_capacity(values.len() + 1);
    prefix.push(0.0f64);
    for &v in values {
        let last = prefix[prefix.len() - 1];
        prefix.push(last + f64::from(v));
    }
    (0..values.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(values.len()));
            ((prefix[b] - prefix[a]) / (b - a) as f64) as f32
        })
        .collect()
}

/// Move `col` (one joint's angles, radians, frame by frame at `fps`) so that its slow centre
/// stays far enough inside `[min, max]` less `margin` for the motion around it (twice its
/// local RMS) to fit. A column that already fits is left as it was.
pub fn recentre(col: &mut [f32], min: f32, max: f32, margin: f32, fps: f64) {
    if col.is_empty() || min >= max || col.iter().any(|v| !v.is_finite()) {
        return;
    }
    let half = (WINDOW_S * fps * 0.5).round().max(1.0) as usize;
    let centre = moving_mean(col, half);
    let deviation: Vec<f32> = col
        .iter()
        .zip(&centre)
        .map(|(v, c)| (v - c) * (v - c))
        .collect();
    let spread = moving_mean(&deviation, half);
    let (lo, hi) = (min + margin, max - margin);
    let most = MAX_SWING_SHARE * (hi - lo).max(0.0);
    for ((v, &c), &s) in col.iter_mut().zip(&centre).zip(&spread) {
        let swing = (2.0 * s.max(0.0).sqrt()).min(most);
        let (low, high) = (lo + swing, hi - swing);
        let kept = if low <= high {
            c.clamp(low, high)
        } else {
            0.5 * (lo + hi)
        };
        *v += kept - c;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(centre: f32, amp: f32, n: usize) -> Vec<f32> {
        (0..n)
            .map(|i| centre + amp * (i as f32 * 0.3).sin())
            .collect()
    }

    #[test]
    fn a_pose_past_the_limit_comes_back_with_its_motion() {
        let mut col = sine(2.2, 0.2, 600);
        recentre(&mut col, -1.9, 1.9, 0.1, 30.0);
        let (lo, hi) = col
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(hi <= 1.8 + 1e-3, "still past the limit: {hi}");
        assert!(
            hi - lo > 0.38,
            "the motion around the pose is kept: {}",
            hi - lo
        );
    }

    #[test]
    fn motion_inside_the_range_is_left_alone() {
        let original = sine(0.3, 0.4, 600);
        let mut col = original.clone();
        recentre(&mut col, -1.9, 1.9, 0.1, 30.0);
        assert_eq!(col, original);
    }
}
