//! Stance leg mode: the feet stay planted and the legs only bounce (bend the knees with the
//! dancer's pelvis height) and sway (shift the pelvis sideways with the dancer's weight),
//! inside a range that keeps the pelvis over the feet.

use super::angles::Leg;
use super::chains::{Side, leg_span, level_foot, solve_leg};
use super::human::HumanFrame;
use glam::Vec3;
use std::collections::VecDeque;

/// How far stance mode may bend and sway, and how strongly it follows the dancer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceLimits {
    /// Knee bend when the dancer stands tallest, radians (a slight bend is more stable).
    pub knee_standing: f32,
    /// Deepest knee bend, radians.
    pub knee_deepest: f32,
    /// Largest sideways pelvis shift, as a fraction of the robot's hip width.
    pub sway_fraction: f32,
    /// Robot bounce per unit of dancer bounce, both as fractions of leg length.
    pub bounce_gain: f32,
    /// Robot sway per unit of dancer sway, both as fractions of hip width.
    pub sway_gain: f32,
}

impl Default for StanceLimits {
    fn default() -> Self {
        StanceLimits {
            knee_standing: 10f32.to_radians(),
            knee_deepest: 50f32.to_radians(),
            sway_fraction: 0.25,
            bounce_gain: 1.0,
            sway_gain: 1.0,
        }
    }
}

/// The dancer's own standing reference, estimated over a whole motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceReference {
    /// The dancer's pelvis height when standing tall (95th percentile), metres.
    pub standing_height: f32,
    /// The dancer's usual sideways pelvis offset (median), metres.
    pub sway_centre: f32,
}

impl StanceReference {
    /// Estimate from every frame of a motion.
    pub fn from_frames(frames: &[HumanFrame]) -> Self {
        Self::from_samples(
            frames.iter().map(|f| f.pelvis_height),
            frames.iter().map(|f| f.pelvis_sway),
        )
    }

    fn from_samples(
        heights: impl IntoIterator<Item = f32>,
        sways: impl IntoIterator<Item = f32>,
    ) -> Self {
        StanceReference {
            standing_height: percentile(heights, 0.95).unwrap_or(0.9),
            sway_centre: percentile(sways, 0.5).unwrap_or(0.0),
        }
    }
}

/// The stance reference of a live dance: over the frames played so far, up to the last
/// `capacity` of them, so a dance that plays for hours keeps a bounded memory and cost.
#[derive(Debug, Clone)]
pub struct StanceHistory {
    /// Each frame's pelvis height and sway, oldest first.
    frames: VecDeque<(f32, f32)>,
    capacity: usize,
}

impl StanceHistory {
    /// An empty history that keeps the last `capacity` frames.
    pub fn new(capacity: usize) -> Self {
        StanceHistory {
            frames: VecDeque::with_capacity(capacity),
            capacity: capacity.max(1),
        }
    }

    /// Add the frame played next, forgetting the oldest past the capacity.
    pub fn push(&mut self, frame: &HumanFrame) {
        if self.frames.len() == self.capacity {
            self.frames.pop_front();
        }
        self.frames
            .push_back((frame.pelvis_height, frame.pelvis_sway));
    }

    /// Whether no frame has been played yet.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The reference over the frames kept, as [`StanceReference::from_frames`] of them.
    pub fn reference(&self) -> StanceReference {
        StanceReference::from_samples(
            self.frames.iter().map(|f| f.0),
            self.frames.iter().map(|f| f.1),
        )
    }
}

fn percentile(values: impl IntoIterator<Item = f32>, q: f32) -> Option<f32> {
    let mut finite: Vec<f32> = values.into_iter().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return None;
    }
    finite.sort_by(f32::total_cmp);
    let i = ((finite.len() - 1) as f32 * q).round() as usize;
    Some(finite[i])
}

/// Both stance legs (left, right) for one frame of the dancer.
pub fn stance_legs(
    human: &HumanFrame,
    reference: &StanceReference,
    limits: &StanceLimits,
    thigh: f32,
    shank: f32,
    hip_width: f32,
) -> (Leg, Leg) {
    let tallest = leg_span(thigh, shank, limits.knee_standing);
    let lowest = leg_span(thigh, shank, limits.knee_deepest);
    let bounce = ((reference.standing_height - human.pelvis_height) / human.leg_length.max(0.1))
        .max(0.0)
        * limits.bounce_gain;
    let span = (tallest - bounce * (thigh + shank)).clamp(lowest, tallest);

    let max_sway = limits.sway_fraction * hip_width;
    let sway = ((human.pelvis_sway - reference.sway_centre) / human.hip_width.max(0.05)
        * hip_width
        * limits.sway_gain)
        .clamp(-max_sway, max_sway);

    // Each ankle stays under its hip's standing spot; the pelvis moves `sway` to the left
    // and `span` above the ankles, so each leg points from its hip down and to the right.
    let ankle = Vec3::new(0.0, -sway, -span);
    let down = ankle / span.hypot(sway);
    let forward = (Vec3::X - Vec3::X.dot(down) * down).normalize_or(Vec3::X);
    // The knee sits forward of the hip-ankle line; the triangle's angles give the bend.
    let cos_knee =
        (span * span + sway * sway - thigh * thigh - shank * shank) / (2.0 * thigh * shank);
    let knee = cos_knee.clamp(-1.0, 1.0).acos();
    let reach = span.hypot(sway);
    let cos_hip = (thigh * thigh + reach * reach - shank * shank) / (2.0 * thigh * reach);
    let hip = cos_hip.clamp(-1.0, 1.0).acos();
    let thigh_dir = hip.cos() * down + hip.sin() * forward;
    let shank_dir = (ankle - thigh * thigh_dir).normalize_or(Vec3::NEG_Z);
    let leg = |side: Side| {
        let mut leg = solve_leg(thigh_dir, shank_dir, 0.0, side);
        leg.knee = knee;
        level_foot(&mut leg);
        leg
    };
    (leg(Side::Left), leg(Side::Right))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{Pose, fk};

    fn frame(height: f32, sway: f32) -> HumanFrame {
        HumanFrame {
            pelvis_height: height,
            pelvis_sway: sway,
            ..HumanFrame::from_globals(&fk::forward(&Pose::standing()))
        }
    }

    #[test]
    fn the_history_is_the_reference_of_the_last_frames_it_keeps() {
        let frames: Vec<HumanFrame> = (0..50)
            .map(|i| frame(0.8 + 0.002 * i as f32, 0.01 * (i % 7) as f32))
            .collect();
        let mut history = StanceHistory::new(20);
        assert!(history.is_empty());
        for (i, f) in frames.iter().enumerate() {
            history.push(f);
            let kept = &frames[(i + 1).saturating_sub(20)..=i];
            assert_eq!(history.reference(), StanceReference::from_frames(kept));
        }
        // The oldest frames are forgotten: the tallest 5% is now among the last 20.
        assert!(history.reference().standing_height > 0.8 + 0.002 * 45.0);
    }
}
