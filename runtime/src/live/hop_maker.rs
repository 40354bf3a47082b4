//! One hop of live dance from the rows heard so far: the window's features (heard, then
//! predicted from the beat grid), the window with its overlap inpainted, the plausibility
//! monitor, beat sync and retargeting. The generation thread runs it when a hop is due;
//! [`super::replay`] runs it on a song without the clock.

use super::generator::{GenerateError, WindowGenerator};
use super::lookahead::window_features;
use super::plausibility::{PlausibilityMonitor, WindowVerdict};
use crate::features::{BEAT, FeatureRow, events};
use crate::motion::beat_sync::{BeatSync, Synced};
use crate::motion::{Pose, fk};
use crate::retarget::human::HumanFrame;
use crate::retarget::stance::StanceReference;
use crate::retarget::{LegMode, Options, Retargeter};
use crate::robot::Robot;

/// Why a hop could not be made.
#[derive(Debug, thiserror::Error)]
pub enum HopError {
    /// The model failed or gave a window of the wrong length.
    #[error(transparent)]
    Generate(#[from] GenerateError),
    /// The pose prior failed.
    #[error("plausibility monitor: {0}")]
    Monitor(#[from] crate::model::ModelError),
}

/// What one hop did, for the counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HopReport {
    /// Index of the hop's first frame (30 fps, from the music's start).
    pub start_frame: usize,
    /// The plausibility monitor's counts (zero without one).
    pub verdict: WindowVerdict,
    /// Beat sync's counts (zero without it).
    pub synced: Synced,
}

/// Makes hops in order: hop 0 is the first window whole, hop k > 0 the second half of
/// window k, which covers frames [k·hop, k·hop + window) and inpaints its first half with
/// the frames hop k − 1 played.
pub struct HopMaker {
    generator: Box<dyn WindowGenerator>,
    monitor: Option<PlausibilityMonitor>,
    sync: Option<BeatSync>,
    robot: Robot,
    legs: LegMode,
    /// The last window as played.
    previous: Vec<Pose>,
    /// Every frame played so far, for the stance reference.
    humans: Vec<HumanFrame>,
    next: usize,
}

impl std::fmt::Debug for HopMaker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HopMaker")
            .field("robot", &self.robot.name)
            .field("next", &self.next)
            .finish_non_exhaustive()
    }
}

impl HopMaker {
    /// Hops from `generator` for `robot`, scored by `monitor` and retimed by `sync` if given.
    pub fn new(
        generator: Box<dyn WindowGenerator>,
        monitor: Option<PlausibilityMonitor>,
        sync: Option<BeatSync>,
        robot: Robot,
        legs: LegMode,
    ) -> Self {
        HopMaker {
            generator,
            monitor,
            sync,
            robot,
            legs,
            previous: Vec::new(),
            humans: Vec::new(),
            next: 0,
        }
    }

    /// Frames in a window.
    pub fn window(&self) -> usize {
        self.generator.window_frames()
    }

    /// Frames a hop after the first adds: half a window.
    pub fn hop(&self) -> usize {
        self.window() / 2
    }

    /// The hop to be made next.
    pub fn next_hop(&self) -> usize {
        self.next
    }

    /// First frame of hop `k`.
    pub fn first_new_frame(&self, k: usize) -> usize {
        if k == 0 { 0 } else { (k + 1) * self.hop() }
    }

    /// Feature rows hop `k`'s window covers, counted from the music's start.
    pub fn rows_needed(&self, k: usize) -> usize {
        k * self.hop() + self.window()
    }

    /// Make the next hop from the rows `heard` so far and the tracker's beat period
    /// (frames), if known: its poses (the human dance, as played) are appended to `poses`,
    /// and its servo angles, frames × joints, replace `angles`.
    pub fn make(
        &mut self,
        heard: &[FeatureRow],
        beat_period_frames: Option<f64>,
        poses: &mut Vec<Pose>,
        angles: &mut Vec<f32>,
    ) -> Result<HopReport, HopError> {
        let k = self.next;
        let window = self.window();
        let hop = self.hop();
        let features = window_features(heard, k * hop, window, beat_period_frames);
        let keep = if k == 0 {
            &[][..]
        } else {
            &self.previous[hop..]
        };
        let mut window_poses = self.generator.generate(&features, keep)?;
        if window_poses.len() != window {
            return Err(GenerateError::Shape {
                expected: window,
                got: window_poses.len(),
            }
            .into());
        }
        let from = if k == 0 { 0 } else { hop };
        let mut report = HopReport {
            start_frame: self.first_new_frame(k),
            ..HopReport::default()
        };
        if let Some(monitor) = &mut self.monitor {
            report.verdict = monitor.check(&mut window_poses[from..])?;
        }
        if let Some(sync) = &self.sync {
            let beats = events(&features, BEAT.start);
            let (timed, synced) = sync.apply_after(&window_poses, &beats, from);
            window_poses[from..].copy_from_slice(&timed);
            report.synced = synced;
        }
        let fresh = &window_poses[from..];
        let first_fresh = self.humans.len();
        self.humans.extend(
            fresh
                .iter()
                .map(|p| HumanFrame::from_globals(&fk::forward(p))),
        );
        let reference = StanceReference::from_frames(&self.humans);
        let retargeter = Retargeter::new(
            &self.robot,
            Options {
                leg_mode: self.legs,
                ..Options::default()
            },
        );
        let joints = self.robot.joints.len();
        angles.clear();
        angles.resize(fresh.len() * joints, 0.0);
        for (h, out) in self.humans[first_fresh..]
            .iter()
            .zip(angles.chunks_mut(joints))
        {
            retargeter.limited_frame(h, &reference, out);
        }
        poses.extend_from_slice(fresh);
        self.previous = window_poses;
        self.next += 1;
        Ok(report)
    }
}
