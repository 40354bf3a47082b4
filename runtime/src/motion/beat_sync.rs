//! Beat sync: retimes a dance so that its kinematic beats (the minima of mean joint speed that
//! BAS counts) land on the music beats they are near. The time map passes through matched
//! (music beat, kinematic beat) pairs; between two, the playback rate is 1 at both ends and
//! rises or falls in a raised-cosine bump between them, so a speed minimum keeps its place
//! and shape at the beat it was moved to (a rate that stepped at the beat would shift the
//! minimum of the smoothed speed by more than the move). The rate stays within
//! [1 / max_rate, max_rate], and the first and last frames stay where they are (live mode
//! retimes each hop on its own and the hops still join).

use super::fk::joint_positions;
use super::pose::{Motion, Pose};
use super::resample::interpolate;
use crate::eval::bas::kinematic_beats;

/// How far the retiming may go.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeatSync {
    /// The farthest a kinematic beat moves to meet a music beat, frames.
    pub max_shift_frames: usize,
    /// The fastest local playback rate (source frames per output frame); its inverse is the
    /// slowest.
    pub max_rate: f64,
}

impl Default for BeatSync {
    /// 6 frames (0.2 s at 30 fps, a third of a beat at 100 BPM), and at most 1.5x or 1/1.5x
    /// speed at the peak of a bump.
    fn default() -> Self {
        Self {
            max_shift_frames: 6,
            max_rate: 1.5,
        }
    }
}

/// How many earlier pairs the matching looks back over for each pair (besides the start).
const LOOKBACK: usize = 256;

/// A monotone map from output frames to source frames (fractional), piecewise linear.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeMap {
    /// (output frame, source frame) knots, both strictly increasing, first (0, 0), last
    /// (n - 1, n - 1).
    knots: Vec<(usize, usize)>,
}

impl TimeMap {
    /// The source time shown at output frame `t`.
    pub fn source(&self, t: usize) -> f64 {
        let i = self.knots.partition_point(|&(out, _)| out <= t);
        if i == 0 {
            return self.knots.first().map_or(0.0, |k| k.1 as f64);
        }
        let (b0, k0) = self.knots[i - 1];
        match self.knots.get(i) {
            Some(&(b1, k1)) => {
                let len = (b1 - b0) as f64;
                let extra = (k1 - k0) as f64 - len;
                let u = (t - b0) as f64 / len;
                let bump = u - (std::f64::consts::TAU * u).sin() / std::f64::consts::TAU;
                k0 as f64 + (t - b0) as f64 + extra * bump
            }
            None => k0 as f64,
        }
    }

    /// Music beats met by a kinematic beat: the knots between the two ends.
    pub fn matched(&self) -> usize {
        self.knots.len().saturating_sub(2)
    }
}

/// What a retiming did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Synced {
    /// Music beats a kinematic beat was moved onto (or already on).
    pub matched: usize,
    /// Music beats inside the stretch retimed.
    pub beats: usize,
}

impl BeatSync {
    /// The map for `frames` frames with kinematic beats `motion_beats` (speed-array indices,
    /// as [`kinematic_beats`] gives them) and `music_beats` (frame indices): the most music
    /// beats matched, ties broken by the least total shift.
    pub fn map(&self, motion_beats: &[usize], music_beats: &[usize], frames: usize) -> TimeMap {
        let last = frames.saturating_sub(1);
        let identity = TimeMap {
            knots: vec![(0, 0), (last, last)],
        };
        if frames < 2 {
            return identity;
        }
        let mut nodes = vec![(0usize, 0usize)];
        for &b in music_beats.iter().filter(|&&b| b > 0 && b < last) {
            for &k in motion_beats.iter().filter(|&&k| k > 0 && k < last) {
                if k.abs_diff(b) <= self.max_shift_frames {
                    nodes.push((b, k));
                }
            }
        }
        nodes.sort_unstable();
        nodes.dedup();
        nodes.push((last, last));
        // best[i]: (beats matched, -total shift) of the best chain from the start to node i.
        let mut best: Vec<Option<(usize, i64)>> = vec![None; nodes.len()];
        let mut from = vec![0usize; nodes.len()];
        best[0] = Some((0, 0));
        for i in 1..nodes.len() {
            let (b, k) = nodes[i];
            let gain = usize::from(i + 1 < nodes.len());
            // The start and the last LOOKBACK nodes: a chain skips that many only where no
            // node between is reachable, and an hour-long song stays linear in its beats.
            let near = i.saturating_sub(LOOKBACK).max(1);
            for j in std::iter::once(0).chain(near..i) {
                let (Some((n, s)), (bj, kj)) = (best[j], nodes[j]) else {
                    continue;
                };
                if bj >= b || kj >= k || !self.rate_ok(b - bj, k - kj) {
                    continue;
                }
                let cand = (n + gain, s - k.abs_diff(b) as i64);
                if best[i].is_none_or(|cur| cand > cur) {
                    best[i] = Some(cand);
                    from[i] = j;
                }
            }
        }
        let end = nodes.len() - 1;
        if best[end].is_none() {
            return identity;
        }
        let mut knots = vec![nodes[end]];
        let mut i = end;
        while i != 0 {
            i = from[i];
            knots.push(nodes[i]);
        }
        knots.reverse();
        TimeMap { knots }
    }

    /// Whether `out` output frames can show `src` source frames: the bump's peak rate,
    /// 1 + 2 (src - out) / out, within the bounds.
    fn rate_ok(&self, out: usize, src: usize) -> bool {
        let peak = 1.0 + 2.0 * (src as f64 - out as f64) / out as f64;
        peak <= self.max_rate && peak * self.max_rate >= 1.0
    }

    /// `poses` retimed onto `music_beats` (frame indices into `poses`).
    pub fn apply(&self, poses: &[Pose], music_beats: &[usize]) -> (Vec<Pose>, Synced) {
        let (map, synced) = self.map_poses(poses, music_beats);
        (retime(poses, &map), synced)
    }

    /// A whole motion retimed onto `music_beats`; contact labels follow the nearest source
    /// frame.
    pub fn apply_motion(&self, motion: &Motion, music_beats: &[usize]) -> (Motion, Synced) {
        let (map, synced) = self.map_poses(&motion.poses, music_beats);
        let contacts = motion.contacts.as_ref().map(|c| {
            (0..motion.poses.len())
                .map(|t| {
                    c.get(map.source(t).round() as usize)
                        .copied()
                        .unwrap_or([0.0; 4])
                })
                .collect()
        });
        let out = Motion {
            fps: motion.fps,
            poses: retime(&motion.poses, &map),
            contacts,
            meta: motion.meta.clone(),
        };
        (out, synced)
    }

    fn map_poses(&self, poses: &[Pose], music_beats: &[usize]) -> (TimeMap, Synced) {
        let positions: Vec<_> = poses.iter().map(joint_positions).collect();
        let map = self.map(&kinematic_beats(&positions), music_beats, poses.len());
        let synced = Synced {
            matched: map.matched(),
            beats: music_beats.iter().filter(|&&b| b < poses.len()).count(),
        };
        (map, synced)
    }
}

/// The poses at the map's source times: exact on whole frames, slerped between them.
pub fn retime(poses: &[Pose], map: &TimeMap) -> Vec<Pose> {
    let Some(last) = poses.len().checked_sub(1) else {
        return Vec::new();
    };
    (0..poses.len())
        .map(|t| {
            let at = map.source(t).clamp(0.0, last as f64);
            let k = at.floor() as usize;
            let frac = (at - k as f64) as f32;
            if k >= last || frac == 0.0 {
                poses[k.min(last)]
            } else {
                interpolate(&poses[k], &poses[k + 1], frac)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::bas::beat_align_score;
    use glam::Vec3;

    /// A pelvis walking along x whose speed dips every `period` frames starting at `phase`.
    fn swinging(frames: usize, period: f64, phase: f64) -> Vec<Pose> {
        let mut x = 0.0f32;
        (0..frames)
            .map(|i| {
                let t = i as f64 - phase;
                let speed = 1.0 - 0.9 * (std::f64::consts::TAU * t / period).cos();
                x += (speed / 30.0) as f32;
                let mut p = Pose::standing();
                p.root = Vec3::new(x, 0.0, 0.9);
                p
            })
            .collect()
    }

    fn kin(poses: &[Pose]) -> Vec<usize> {
        kinematic_beats(&poses.iter().map(joint_positions).collect::<Vec<_>>())
    }

    #[test]
    fn dips_near_the_beats_are_moved_onto_them() {
        let beats: Vec<usize> = (0..10).map(|i| 10 + 20 * i).collect();
        let late = swinging(210, 20.0, 16.0); // dips 5 frames after each beat
        let before = beat_align_score(&beats, &kin(&late));
        let (synced, s) = BeatSync::default().apply(&late, &beats);
        let after = beat_align_score(&beats, &kin(&synced));
        assert_eq!(synced.len(), late.len());
        assert!(s.matched >= 8 && s.beats == 10, "{s:?}");
        assert!(before < 0.5 && after > 0.9, "BAS {before} -> {after}");
        assert_eq!(synced[0], late[0]);
        assert_eq!(synced[209], late[209]);
    }

    #[test]
    fn dips_farther_than_the_limit_stay_where_they_are() {
        let beats: Vec<usize> = (0..10).map(|i| 10 + 20 * i).collect();
        let off = swinging(210, 20.0, 20.0); // half a period from every beat
        let sync = BeatSync::default();
        let map = sync.map(&kin(&off), &beats, off.len());
        assert_eq!(map.matched(), 0);
        assert_eq!(retime(&off, &map), off);
    }

    #[test]
    fn the_rate_never_leaves_its_bounds() {
        let sync = BeatSync {
            max_shift_frames: 6,
            max_rate: 1.5,
        };
        // Meeting beat 20 at frame 15 would need a peak rate of 0 after (10 -> 12).
        let map = sync.map(&[12, 15, 40], &[10, 20, 40], 60);
        for t in 1..60 {
            let rate = map.source(t) - map.source(t - 1);
            assert!(
                (1.0 / 1.5 - 1e-9..=1.5 + 1e-9).contains(&rate),
                "rate {rate} at {t}"
            );
        }
        // The rate is 1 on both sides of a knot.
        assert!((map.source(11) - map.source(10) - 1.0).abs() < 0.05);
        assert!((map.source(10) - map.source(9) - 1.0).abs() < 0.05);
        assert_eq!(map.source(0), 0.0);
        assert_eq!(map.source(59), 59.0);
        assert_eq!(map.matched(), 2);
    }

    #[test]
    fn short_and_empty_motions_pass_through() {
        let sync = BeatSync::default();
        assert!(sync.apply(&[], &[0]).0.is_empty());
        let one = vec![Pose::standing()];
        assert_eq!(sync.apply(&one, &[0]).0, one);
    }
}
