//! Every metric of one dance against its song: beat alignment beside its chance level,
//! beat-phase locking, PFC, diversity over its windows and, with a pose prior, plausibility.

use super::bas::{BeatAlignment, beat_alignment};
use super::diversity::window_diversity;
use super::error::EvalError;
use super::pelvis_flips::{FLIP, pelvis_flips};
use super::pfc::pfc_and_unscaled;
use super::phase_lock::{PhaseLocking, pelvis_bottoms, phase_locking};
use super::plausibility::{Plausibility, PoseScorer, summarise};
use super::root_jitter::{RootJitter, root_jitter};
use crate::features::{BEAT, Extractor, SAMPLE_RATE};
use crate::motion::skeleton::JOINTS;
use crate::motion::{Fps, Motion, fk, resample};
use crate::units::Radians;
use glam::Vec3;
use std::path::Path;

/// Seed of the chance level's offsets: fixed, so a dance always gets the same chance level.
pub const CHANCE_SEED: u64 = 0;

/// The metrics of one dance.
#[derive(Debug, Clone, PartialEq)]
pub struct DanceReport {
    /// Frames scored (30 fps; the shorter of the dance and the song).
    pub frames: usize,
    /// BAS and its chance level.
    pub beats: BeatAlignment,
    /// EDGE's PFC (× 10⁴); `None` under three frames.
    pub pfc: Option<f64>,
    /// PFC before the scaling by the root's peak acceleration.
    pub pfc_unscaled: Option<f64>,
    /// The root's rms acceleration and its share above 10 Hz.
    pub root_jitter: Option<RootJitter>,
    /// Frames whose heading snapped more than [`FLIP`] from the frame before.
    pub pelvis_flips: Vec<usize>,
    /// Diversity over the dance's 5 s windows, metres; `None` under two windows.
    pub diversity: Option<f64>,
    /// The pose prior's verdict, where one was given.
    pub plausibility: Option<Plausibility>,
    /// Beat-phase locking of the kinematic beats; `None` with under two between beats.
    pub kinematic_lock: Option<PhaseLocking>,
    /// Beat-phase locking of the pelvis's lowest points (its rise and fall).
    pub pelvis_lock: Option<PhaseLocking>,
}

/// The beat frames (30 fps) of a song: the feature extractor's beat one-hot.
pub fn song_beats(song: &Path) -> Result<(Vec<usize>, usize), EvalError> {
    let samples = crate::audio::load_mono(song, SAMPLE_RATE)?;
    let features = Extractor::new()
        .offline(&samples)
        .map_err(|source| EvalError::Features {
            path: song.into(),
            source,
        })?;
    Ok((features.events(BEAT.start), features.frames()))
}

/// The length of a song in feature frames (30 fps), from its audio alone: for beats given
/// some other way, without running the extractor.
pub fn song_frames(song: &Path) -> Result<usize, EvalError> {
    let samples = crate::audio::load_mono(song, SAMPLE_RATE)?;
    crate::features::signal_frames(&samples).map_err(|source| EvalError::Features {
        path: song.into(),
        source,
    })
}

/// World joint positions of every pose, metres.
pub fn positions(motion: &Motion) -> Vec<[Vec3; JOINTS]> {
    motion.poses.iter().map(fk::joint_positions).collect()
}

/// Evaluate `motion` against `music_beats` (frames at 30 fps, the song `song_frames` long):
/// the motion is brought to 30 fps and cut to the song; `prior` scores every frame against
/// `threshold`.
pub fn evaluate(
    motion: &Motion,
    path: &Path,
    music_beats: &[usize],
    song_frames: usize,
    prior: Option<(&mut PoseScorer, Radians)>,
) -> Result<DanceReport, EvalError> {
    let mut motion = resample::to_fps(motion, Fps::CONTRACT);
    motion.poses.truncate(song_frames);
    if motion.is_empty() {
        return Err(EvalError::Empty { path: path.into() });
    }
    let frames = motion.len();
    let beats: Vec<usize> = music_beats
        .iter()
        .copied()
        .filter(|&b| b < frames)
        .collect();
    let pos = positions(&motion);
    let plausibility = match prior {
        Some((scorer, threshold)) => {
            let mut d = Vec::with_capacity(frames);
            scorer.score(&motion.poses, &mut d)?;
            summarise(&d, threshold)
        }
        None => None,
    };
    let alignment = beat_alignment(&pos, &beats, CHANCE_SEED);
    let (pfc, pfc_unscaled) = pfc_and_unscaled(&pos).unzip();
    Ok(DanceReport {
        frames,
        kinematic_lock: phase_locking(&alignment.motion_beats, &beats),
        pelvis_lock: phase_locking(&pelvis_bottoms(&pos), &beats),
        beats: alignment,
        pfc,
        pfc_unscaled,
        root_jitter: root_jitter(&pos),
        pelvis_flips: pelvis_flips(&motion.poses, FLIP),
        diversity: window_diversity(&pos),
        plausibility,
    })
}
