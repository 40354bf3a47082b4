//! Beat-phase locking: where in the beat cycle a dance's events fall, and how consistently.
//!
//! Each event (a kinematic beat, or the bottom of the pelvis's bounce) between two music
//! beats gets the phase φ = 2π (e − bᵢ) / (bᵢ₊₁ − bᵢ); the locking strength is the length of
//! the mean of e^{iφ} (0: anywhere in the beat, 1: always at the same phase) and its angle the
//! preferred phase (0 on the beat, ±180° on the half-beat). Unlike BAS it rewards a dance
//! that keeps any fixed phase, so a dancer who bounces on the off-beat still counts as locked.
//! Events of random phase give a strength of about √π / (2√n) (the Rayleigh distribution's
//! mean), the chance level printed beside it; `rayleigh_p` is the probability of a strength
//! at least this large by chance (Zar, Biostatistical Analysis, eq. 27.4).

use super::bas::{gaussian_smooth, local_minima};
use crate::motion::skeleton::JOINTS;
use glam::Vec3;

/// σ of the pelvis-height smoothing before its minima are taken, frames: the kinematic
/// beats' own smoothing (Bailando's 5 frames).
pub const PELVIS_SMOOTH_SIGMA_FRAMES: f64 = super::bas::SMOOTH_SIGMA_FRAMES;

/// How strongly a set of events keeps one phase of the beat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseLocking {
    /// Events that fell between two music beats.
    pub events: usize,
    /// Length of the mean phase vector, 0..1.
    pub strength: f64,
    /// Its angle, degrees in (−180, 180]: 0 on the beat, 90 a quarter-beat after it.
    pub phase_deg: f64,
    /// Mean strength of as many events at random phases.
    pub chance: f64,
    /// Rayleigh test: the chance of a strength this large from events at random phases.
    pub rayleigh_p: f64,
}

/// Phase locking of `events` (frames) to `beats` (frames, ascending); `None` with fewer
/// than two events between beats.
pub fn phase_locking(events: &[usize], beats: &[usize]) -> Option<PhaseLocking> {
    let (mut c, mut s, mut n) = (0.0f64, 0.0f64, 0usize);
    for &e in events {
        let i = beats.partition_point(|&b| b <= e);
        if i == 0 || i == beats.len() {
            continue;
        }
        let (b0, b1) = (beats[i - 1], beats[i]);
        let phi = std::f64::consts::TAU * (e - b0) as f64 / (b1 - b0) as f64;
        c += phi.cos();
        s += phi.sin();
        n += 1;
    }
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let r = (c * c + s * s).sqrt() / nf;
    let z = nf * r * r;
    let p = (-z).exp()
        * (1.0 + (2.0 * z - z * z) / (4.0 * nf)
            - (24.0 * z - 132.0 * z * z + 76.0 * z.powi(3) - 9.0 * z.powi(4)) / (288.0 * nf * nf));
    Some(PhaseLocking {
        events: n,
        strength: r,
        phase_deg: s.atan2(c).to_degrees(),
        chance: std::f64::consts::PI.sqrt() / (2.0 * nf.sqrt()),
        rayleigh_p: p.clamp(0.0, 1.0),
    })
}

/// The bottoms of the pelvis's bounce: frames where its smoothed height (z, metres) has a
/// local minimum.
pub fn pelvis_bottoms(positions: &[[Vec3; JOINTS]]) -> Vec<usize> {
    let z: Vec<f64> = positions.iter().map(|p| f64::from(p[0].z)).collect();
    local_minima(&gaussian_smooth(&z, PELVIS_SMOOTH_SIGMA_FRAMES))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_at_one_phase_lock_and_scattered_ones_do_not() {
        let beats: Vec<usize> = (0..40).map(|k| 15 * k).collect();
        // A quarter-beat after every beat.
        let on: Vec<usize> = beats[..39].iter().map(|b| b + 4).collect();
        let l = phase_locking(&on, &beats).expect("events");
        assert_eq!(l.events, 39);
        assert!(l.strength > 0.99, "{l:?}");
        assert!((l.phase_deg - 96.0).abs() < 1e-9, "4 of 15 frames: {l:?}");
        assert!(l.rayleigh_p < 1e-6, "{l:?}");
        // Phases spread evenly over the cycle.
        let spread: Vec<usize> = (0..39).map(|k| 15 * k + (k * 4) % 15).collect();
        let r = phase_locking(&spread, &beats).expect("events");
        assert!(r.strength < 0.2 && r.rayleigh_p > 0.2, "{r:?}");
        // Events before the first beat or after the last are not counted.
        assert!(phase_locking(&[0, 700], &beats).is_none());
    }

    #[test]
    fn a_bouncing_pelvis_bottoms_out_once_a_bounce() {
        let positions: Vec<[Vec3; JOINTS]> = (0..300)
            .map(|f| {
                let mut p = [Vec3::ZERO; JOINTS];
                // A 2 Hz bounce at 30 fps: 15 frames a bounce.
                let t = f as f32 / 30.0;
                p[0].z = 0.9 + 0.03 * (std::f32::consts::TAU * 2.0 * t).sin();
                p
            })
            .collect();
        let bottoms = pelvis_bottoms(&positions);
        assert_eq!(bottoms.len(), 19, "{bottoms:?}");
        // sin is lowest at 3/4 of its period: 11.25 frames into each 15.
        assert!(
            bottoms.iter().all(|b| (b % 15).abs_diff(11) <= 1),
            "{bottoms:?}"
        );
    }
}
