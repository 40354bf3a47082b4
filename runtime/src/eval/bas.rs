//! Beat alignment (BAS) as Bailando and PAMD compute it, with its chance level.
//!
//! Kinematic beats are local minima of the mean joint speed after Gaussian smoothing
//! (σ = 5 frames, as Bailando's `gaussian_filter1d(·, 5)` and `models/pamd/evaluate.py`);
//! each music beat scores exp(−d² / 2σ²), d the distance in frames to the nearest kinematic
//! beat, σ = 3 frames, averaged over the music beats. All frames are at the contract's 30 fps.
//!
//! A score means little alone: [`shifted_chance`] scores the same motion against the same
//! song's beats moved by seeded random offsets (circularly, at least a second), which keeps
//! the tempo and the beat count and destroys only the timing between music and motion.

use glam::Vec3;

/// σ of the score's Gaussian, frames (Bailando, EDGE).
pub const SCORE_SIGMA_FRAMES: f64 = 3.0;
/// σ of the speed smoothing before the minima are taken, frames (Bailando).
pub const SMOOTH_SIGMA_FRAMES: f64 = 5.0;
/// Random offsets the chance level averages over.
pub const CHANCE_DRAWS: usize = 32;
/// Offsets of the chance level are at least this many frames (1 s) from the true timing.
pub const CHANCE_MIN_SHIFT_FRAMES: usize = 30;

/// A beat-alignment score beside its chance level.
#[derive(Debug, Clone, PartialEq)]
pub struct BeatAlignment {
    /// BAS against the music's own beats, 0..1.
    pub score: f64,
    /// Mean BAS against the same beats at [`CHANCE_DRAWS`] random offsets.
    pub chance: f64,
    /// Music beats, frame indices.
    pub music_beats: Vec<usize>,
    /// Kinematic beats of the motion, frame indices.
    pub motion_beats: Vec<usize>,
}

/// Mean joint speed between consecutive frames, metres a frame; one shorter than `points`.
pub fn mean_speed<P: AsRef<[Vec3]>>(points: &[P]) -> Vec<f64> {
    points
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0].as_ref(), w[1].as_ref());
            let n = a.len().max(1) as f64;
            a.iter()
                .zip(b)
                .map(|(p, q)| f64::from((*q - *p).length()))
                .sum::<f64>()
                / n
        })
        .collect()
}

/// Gaussian smoothing with a kernel of radius 4σ, the ends padded with the edge values
/// (`evaluate.py`'s `gaussian_smooth`).
pub fn gaussian_smooth(x: &[f64], sigma: f64) -> Vec<f64> {
    if x.is_empty() {
        return Vec::new();
    }
    let r = (4.0 * sigma) as isize;
    let kernel: Vec<f64> = (-r..=r)
        .map(|k| (-0.5 * (k as f64 / sigma).powi(2)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    let last = x.len() as isize - 1;
    (0..x.len() as isize)
        .map(|i| {
            (-r..=r)
                .zip(&kernel)
                .map(|(k, w)| x[(i + k).clamp(0, last) as usize] * w)
                .sum::<f64>()
                / total
        })
        .collect()
}

/// Kinematic beats of `points` (one slice of joint positions a frame, metres): the frames
/// where the smoothed mean speed has a local minimum.
pub fn kinematic_beats<P: AsRef<[Vec3]>>(points: &[P]) -> Vec<usize> {
    local_minima(&gaussian_smooth(&mean_speed(points), SMOOTH_SIGMA_FRAMES))
}

/// Indices of a series' local minima: below the value before, not above the one after.
pub fn local_minima(s: &[f64]) -> Vec<usize> {
    (1..s.len().saturating_sub(1))
        .filter(|&i| s[i] < s[i - 1] && s[i] <= s[i + 1])
        .collect()
}

/// BAS of motion beats against music beats (frame indices); 0 where either is empty.
pub fn beat_align_score(music_beats: &[usize], motion_beats: &[usize]) -> f64 {
    if music_beats.is_empty() || motion_beats.is_empty() {
        return 0.0;
    }
    let two_sigma2 = 2.0 * SCORE_SIGMA_FRAMES * SCORE_SIGMA_FRAMES;
    music_beats
        .iter()
        .map(|&b| {
            let d = motion_beats
                .iter()
                .map(|&m| m.abs_diff(b) as f64)
                .fold(f64::INFINITY, f64::min);
            (-d * d / two_sigma2).exp()
        })
        .sum::<f64>()
        / music_beats.len() as f64
}

/// Chance level: the mean BAS of `motion_beats` against `music_beats` shifted circularly
/// over `frames` by [`CHANCE_DRAWS`] offsets drawn uniformly from
/// [`CHANCE_MIN_SHIFT_FRAMES`, `frames` − [`CHANCE_MIN_SHIFT_FRAMES`]) with `seed`.
/// `None` when the motion is too short for such a shift.
pub fn shifted_chance(
    music_beats: &[usize],
    motion_beats: &[usize],
    frames: usize,
    seed: u64,
) -> Option<f64> {
    let span = frames.checked_sub(2 * CHANCE_MIN_SHIFT_FRAMES)?;
    if span == 0 {
        return None;
    }
    let mut state = seed;
    let mut total = 0.0;
    let mut shifted = Vec::with_capacity(music_beats.len());
    for _ in 0..CHANCE_DRAWS {
        let offset = CHANCE_MIN_SHIFT_FRAMES + (splitmix64(&mut state) % span as u64) as usize;
        shifted.clear();
        shifted.extend(music_beats.iter().map(|&b| (b + offset) % frames));
        total += beat_align_score(&shifted, motion_beats);
    }
    Some(total / CHANCE_DRAWS as f64)
}

/// BAS and its chance level of a motion (`points`, 30 fps) against `music_beats`.
pub fn beat_alignment<P: AsRef<[Vec3]>>(
    points: &[P],
    music_beats: &[usize],
    seed: u64,
) -> BeatAlignment {
    let motion_beats = kinematic_beats(points);
    let score = beat_align_score(music_beats, &motion_beats);
    let chance = shifted_chance(music_beats, &motion_beats, points.len(), seed).unwrap_or(0.0);
    BeatAlignment {
        score,
        chance,
        music_beats: music_beats.to_vec(),
        motion_beats,
    }
}

/// Music beats given in seconds as frame indices at `fps`, rounded to the nearest frame.
pub fn seconds_to_frames(beats_s: &[f64], fps: f64) -> Vec<usize> {
    beats_s
        .iter()
        .filter(|b| b.is_finite() && **b >= 0.0)
        .map(|b| (b * fps).round() as usize)
        .collect()
}

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny seeded generator, so the chance level is
/// the same on every run.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point bouncing at 2 Hz stops at every turn: speed minima every 7.5 frames.
    fn bouncing(frames: usize) -> Vec<Vec<Vec3>> {
        (0..frames)
            .map(|i| {
                let t = i as f32 / 30.0;
                vec![Vec3::new(0.0, 0.0, (std::f32::consts::TAU * t).sin() * 0.1)]
            })
            .collect()
    }

    #[test]
    fn a_bouncing_point_beats_at_its_turns_and_beats_chance() {
        // 1 Hz sine: turns (speed zero) at t = 0.25 + 0.5 k s, frames 7.5 + 15 k.
        let pts = bouncing(300);
        let beats = kinematic_beats(&pts);
        assert!((18..=20).contains(&beats.len()), "{beats:?}");
        for b in &beats {
            let r = (*b as f64 - 7.0).rem_euclid(15.0);
            assert!(
                !(1.0..14.0).contains(&r),
                "beat at {b} is not at a turn: {beats:?}"
            );
        }
        let music: Vec<usize> = (1..19).map(|k| 7 + 15 * k).collect();
        let a = beat_alignment(&pts, &music, 0);
        assert!(a.score > 0.9, "{a:?}");
        assert!(a.chance < 0.7 && a.chance > 0.1, "{a:?}");
        let off: Vec<usize> = music.iter().map(|b| b + 7).collect();
        assert!(beat_align_score(&off, &beats) < 0.2);
    }

    #[test]
    fn score_is_the_gaussian_of_the_distance() {
        assert_eq!(beat_align_score(&[10], &[10]), 1.0);
        let e = (-9.0f64 / 18.0).exp();
        assert!((beat_align_score(&[10, 20], &[13, 20]) - (e + 1.0) / 2.0).abs() < 1e-12);
        assert_eq!(beat_align_score(&[], &[1]), 0.0);
        assert_eq!(beat_align_score(&[1], &[]), 0.0);
    }

    #[test]
    fn chance_is_seeded_and_needs_room_to_shift() {
        let m = [10, 40, 70];
        let k = [12, 41, 69];
        assert_eq!(
            shifted_chance(&m, &k, 200, 3),
            shifted_chance(&m, &k, 200, 3)
        );
        assert_eq!(shifted_chance(&m, &k, 60, 3), None);
    }

    #[test]
    fn smoothing_keeps_a_constant_and_pads_with_the_edges() {
        assert!(
            gaussian_smooth(&[2.0; 7], 5.0)
                .iter()
                .all(|v| (v - 2.0).abs() < 1e-12)
        );
        let s = gaussian_smooth(&[0.0, 0.0, 10.0], 1.0);
        assert!(s[2] > s[1] && s[1] > s[0], "{s:?}");
    }
}
