//! One hop of live dance from the music heard so far: the window's features (heard, then
//! predicted from the beat grid), the window with its overlap inpainted and its seam to the
//! frames played eased ([`super::seam`]), the plausibility monitor, beat sync and
//! retargeting. The generation thread runs it when a hop is due;
//! [`super::replay`] runs it on a song without the clock.
//!
//! A hop's servo angles are fitted to the joints' speed and acceleration limits as a whole
//! dance is ([`Retargeter::fit_rates`]), seeing the frames sent before them, and sync on the
//! robot times the window by those angles played through the output loop's rate limiters
//! ([`super::loop_model`]): by what the servos will do, not by motion they cannot make.
//!
//! A window's last [`PREVIEW_FRAMES`] are not played with its hop: beat sync sees them, so
//! a hop's last speed minima are measured with the frames that follow them, and a hop may
//! end ahead into them. They are kept, from the first one not shown, as the start of the
//! next hop, so the frames sync planned against are the frames that play.

use super::Heard;
use super::config::LiveConfig;
use super::config::SyncOn;
use super::generator::{GenerateError, WindowGenerator};
use super::lookahead::window_features;
use super::loop_model::LoopModel;
use super::plausibility::{PlausibilityMonitor, WindowVerdict};
use super::seam::{SeamGap, ease_seam};
use crate::features::{BEAT, FRAME_RATE, events};
use crate::motion::{Pose, fk};
use crate::retarget::balance::BalanceState;
use crate::retarget::human::HumanFrame;
use crate::retarget::robot_fk::{MOVING_POINTS, moving_points};
use crate::retarget::stance::{StanceHistory, StanceReference};
use crate::retarget::{LegMode, Options, Retargeter};
use crate::retime::{BeatSync, Synced};
use crate::rhythm::Bpm;
use crate::rhythm::retrack::{RetrackTempo, retrack_since};
use crate::robot::Robot;
use glam::Vec3;

/// Frames of the dance played that its stance reference is taken over: five minutes, longer
/// than a song, so a song's reference is its whole dance's as offline, while a dance that
/// plays for hours keeps a bounded memory.
const STANCE_HISTORY_FRAMES: usize = 5 * 60 * FRAME_RATE as usize;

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

/// Frames at the end of each window seen by beat sync but left for the next hop. Live
/// replay's BAS over nine songs, two seeds and both modes peaked here: 10, 20, 30 and 40
/// frames gave +0.052, +0.072, +0.076 and +0.066 above chance (`examples/live_replay`).
pub const PREVIEW_FRAMES: usize = 30;

/// Frames sent before a hop that its rate fitting sees (the fit's one-second mean).
const FIT_CONTEXT: usize = 30;

/// Frames over which a hop's fitted angles meet the last ones sent (smoothstep, so the
/// joints' speed does not step at the seam).
const FIT_SEAM_FRAMES: usize = 30;

/// Which frames each hop plays. Window k covers frames [k·hop, k·hop + window). Hop 0 plays
/// the first window but its last [`PREVIEW_FRAMES`]; hop k > 0 plays the `hop` frames of
/// window k from (k + 1)·hop − [`PREVIEW_FRAMES`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HopSchedule {
    /// Frames in a window.
    pub window: usize,
}

impl HopSchedule {
    /// Frames a hop after the first plays: half a window.
    pub fn hop(self) -> usize {
        self.window / 2
    }

    /// The window frames hop `k` plays, from its first.
    pub fn played(self, k: usize) -> std::ops::Range<usize> {
        let (window, hop) = (self.window, self.hop());
        let preview = PREVIEW_FRAMES.min(hop);
        if k == 0 {
            0..window - preview
        } else {
            hop - preview..window - preview
        }
    }

    /// First frame of hop `k`, from the music's start.
    pub fn first_new_frame(self, k: usize) -> usize {
        k * self.hop() + self.played(k).start
    }

    /// Feature rows the frames hop `k` plays reach, counted from the music's start; the rows
    /// of its window's preview are predicted where they are not heard yet.
    pub fn rows_needed(self, k: usize) -> usize {
        k * self.hop() + self.played(k).end
    }
}

/// Makes hops in order, as [`HopSchedule`] places them. Window k inpaints what comes before
/// hop k: the frames hop k − 1 played, then the frames of window k − 1 after the last one it
/// showed.
pub struct HopMaker {
    generator: Box<dyn WindowGenerator>,
    monitor: Option<PlausibilityMonitor>,
    sync: Option<BeatSync>,
    sync_on: SyncOn,
    robot: Robot,
    legs: LegMode,
    /// Re-track the heard beats with hindsight before each window ([`crate::rhythm::retrack`]).
    retrack: bool,
    /// The tempo they are re-tracked at, over the music heard since `segment`.
    retrack_tempo: RetrackTempo,
    segment: usize,
    /// Ease the gap at each seam ([`super::seam`]).
    ease_seams: bool,
    /// The next window's first frames, inpainted: the last frames played and the frames
    /// after the last one shown.
    keep: Vec<Pose>,
    /// The frames played, for the stance reference.
    stance: StanceHistory,
    /// Balanced legs' state after the frames played.
    balance: BalanceState,
    /// The output loop's rate limiters after the frames sent, for sync on the robot.
    loop_model: LoopModel,
    /// The last [`FIT_CONTEXT`] frames of servo angles sent, frames × joints.
    sent: Vec<f32>,
    /// The beats sync aimed each hop at in the frames it played, music frames.
    aimed: Vec<usize>,
    /// Each inpainted hop's seam gap, before easing.
    seams: Vec<SeamGap>,
    /// Beats (music frames) to sync every hop to instead of its window's: a measurement of
    /// what the heard and predicted beats cost ([`HopMaker::aim_at`]).
    aim: Option<Vec<usize>>,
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
    /// Hops from `generator` for `robot`, scored by `monitor` if given, with `config`'s beat
    /// sync, beat re-tracking and leg mode.
    pub fn new(
        generator: Box<dyn WindowGenerator>,
        monitor: Option<PlausibilityMonitor>,
        robot: Robot,
        config: &LiveConfig,
    ) -> Self {
        HopMaker {
            loop_model: LoopModel::new(&robot, config.loop_rate_hz, FRAME_RATE),
            generator,
            monitor,
            sync: config.beat_sync,
            sync_on: config.sync_on,
            robot,
            legs: config.legs,
            retrack: config.retrack_beats,
            retrack_tempo: RetrackTempo::default(),
            segment: 0,
            ease_seams: config.ease_seams,
            keep: Vec::new(),
            stance: StanceHistory::new(STANCE_HISTORY_FRAMES),
            balance: BalanceState::new(FRAME_RATE),
            sent: Vec::new(),
            aimed: Vec::new(),
            seams: Vec::new(),
            aim: None,
            next: 0,
        }
    }

    #[cfg(any(test, feature = "lab"))]
    /// Sync each hop to `beats` (frames from the music's start, ascending), such as the
    /// offline beat track of the whole song, instead of the beats its window heard or
    /// predicted. The model still hears the window's own features. For measurement only:
    /// live mode cannot know these beats.
    pub fn aim_at(&mut self, beats: Vec<usize>) {
        self.aim = Some(beats);
    }

    /// The beats beat sync aimed the hops at in the frames they played, so far, in music
    /// frames from the start: heard, re-tracked or predicted, as each hop had them.
    pub fn aimed_beats(&self) -> &[usize] {
        &self.aimed
    }

    /// Each inpainted hop's gap between the last frame played and its window's own version
    /// of it, before easing, so far.
    pub fn seam_gaps(&self) -> &[SeamGap] {
        &self.seams
    }

    /// Frames in a window.
    pub fn window(&self) -> usize {
        self.generator.window_frames()
    }

    /// Which frames each hop plays, for this generator's windows.
    pub fn schedule(&self) -> HopSchedule {
        HopSchedule {
            window: self.window(),
        }
    }

    /// Frames a hop after the first plays: half a window.
    pub fn hop(&self) -> usize {
        self.schedule().hop()
    }

    /// The hop to be made next.
    pub fn next_hop(&self) -> usize {
        self.next
    }

    /// First frame of hop `k` ([`HopSchedule::first_new_frame`]).
    pub fn first_new_frame(&self, k: usize) -> usize {
        self.schedule().first_new_frame(k)
    }

    /// Feature rows the frames hop `k` plays reach ([`HopSchedule::rows_needed`]).
    pub fn rows_needed(&self, k: usize) -> usize {
        self.schedule().rows_needed(k)
    }

    /// Make the next hop from the music `heard` so far: its poses (the human dance, as
    /// played) are appended to `poses`, and its servo angles, frames × joints, replace
    /// `angles`.
    pub fn make(
        &mut self,
        heard: Heard<'_>,
        poses: &mut Vec<Pose>,
        angles: &mut Vec<f32>,
    ) -> Result<HopReport, HopError> {
        let k = self.next;
        let schedule = self.schedule();
        let (window, hop) = (schedule.window, schedule.hop());
        // Window k covers music frames [window_start, window_start + window).
        let window_start = k * hop;
        let (heard, retracked) = if self.retrack {
            let tracker = heard
                .beat_period_frames
                .map(|p| Bpm::from_period(p, FRAME_RATE));
            if heard.since != self.segment {
                self.segment = heard.since;
                self.retrack_tempo = RetrackTempo::default();
            }
            let since = heard.since.min(heard.envelope.len());
            let tempo = self.retrack_tempo.tempo(&heard.envelope[since..], tracker);
            // The bars ahead are predicted at the tempo the heard beats are re-tracked at,
            // so the beats they copy stay in phase.
            let heard = Heard {
                beat_period_frames: tempo.map(|b| b.period_frames(FRAME_RATE)),
                ..heard
            };
            (
                heard,
                tempo.map(|b| retrack_since(heard.envelope, since, b)),
            )
        } else {
            (heard, None)
        };
        let features = window_features(heard, window_start, window, retracked.as_ref());
        let mut window_poses = self.generator.generate(&features, &self.keep)?;
        if window_poses.len() != window {
            return Err(GenerateError::Shape {
                expected: window,
                got: window_poses.len(),
            }
            .into());
        }
        let known = self.keep.len();
        if let Some(played) = self.keep.last() {
            let own = window_poses[known - 1];
            self.seams.push(SeamGap::between(played, &own));
            if self.ease_seams {
                ease_seam(played, &own, &mut window_poses[known..]);
            }
        }
        window_poses[..known].copy_from_slice(&self.keep);
        let played = schedule.played(k);
        let mut report = HopReport {
            start_frame: schedule.first_new_frame(k),
            ..HopReport::default()
        };
        if let Some(monitor) = &mut self.monitor {
            report.verdict = monitor.check(&mut window_poses[known..])?;
        }
        let fresh = match &self.sync {
            Some(sync) => {
                let beats = match &self.aim {
                    Some(aim) => aim
                        .iter()
                        .filter(|&&b| (window_start..window_start + window).contains(&b))
                        .map(|&b| b - window_start)
                        .collect(),
                    None => events(&features, BEAT.start),
                };
                self.aimed.extend(
                    beats
                        .iter()
                        .filter(|b| played.contains(b))
                        .map(|b| window_start + b),
                );
                let (timed, synced) = match self.sync_on {
                    SyncOn::Dance => {
                        sync.apply_between(&window_poses, &beats, played.start, played.end)
                    }
                    SyncOn::Robot => {
                        let shown = self.robot_points(&window_poses, played.start);
                        sync.apply_between_on(
                            &window_poses,
                            &shown,
                            &beats,
                            played.start,
                            played.end,
                        )
                    }
                };
                report.synced = synced;
                timed
            }
            None => window_poses[played.clone()].to_vec(),
        };
        // The next window starts `hop` frames on: the last frames played, then the frames
        // after the last one shown (from `offset` past the hop's end).
        let unshown = played
            .end
            .saturating_add_signed(report.synced.offset)
            .clamp(played.start + 1, window);
        self.keep.clear();
        self.keep
            .extend_from_slice(&fresh[hop.saturating_sub(played.start).min(fresh.len())..]);
        self.keep.extend_from_slice(&window_poses[unshown..]);
        let fresh_humans = humans_of(&fresh);
        for human in &fresh_humans {
            self.stance.push(human);
        }
        let reference = self.stance.reference();
        let retargeter = self.retargeter();
        let mut balance = self.balance;
        retargeter.limited_frames(&fresh_humans, &reference, &mut balance, angles);
        // The frames after the last one shown, which the next hop starts with, let the fit
        // see where the dance goes.
        let mut ahead = Vec::new();
        let mut ahead_balance = balance;
        retargeter.limited_frames(
            &humans_of(&window_poses[unshown..]),
            &reference,
            &mut ahead_balance,
            &mut ahead,
        );
        self.fit_rates(angles, &ahead);
        let joints = self.robot.joints.len();
        self.sent.extend_from_slice(angles);
        let stale = self.sent.len().saturating_sub(FIT_CONTEXT * joints);
        self.sent.drain(..stale);
        self.loop_model.send(angles);
        self.balance = balance;
        poses.extend_from_slice(&fresh);
        self.next += 1;
        Ok(report)
    }

    fn retargeter(&self) -> Retargeter<'_> {
        Retargeter::new(
            &self.robot,
            Options {
                leg_mode: self.legs,
                ..Options::default()
            },
        )
    }

    /// Fit `angles` (frames × joints, to be sent next) to the joints' speed and acceleration
    /// limits as a whole dance is fitted ([`Retargeter::fit_rates`]), seeing the frames sent
    /// before them and the frames `ahead` of them; where the fit would have moved the last
    /// frame sent, the difference is eased out over [`FIT_SEAM_FRAMES`] so nothing jumps.
    fn fit_rates(&self, angles: &mut [f32], ahead: &[f32]) {
        let joints = self.robot.joints.len();
        let (before, frames) = (self.sent.len() / joints, angles.len() / joints);
        let mut columns: Vec<Vec<f32>> = (0..joints)
            .map(|j| {
                [&self.sent[..], angles, ahead]
                    .iter()
                    .flat_map(|part| part.chunks_exact(joints).map(move |f| f[j]))
                    .collect()
            })
            .collect();
        self.retargeter().fit_rates(&mut columns, FRAME_RATE);
        for (j, (col, joint)) in columns.iter().zip(&self.robot.joints).enumerate() {
            let moved = before
                .checked_sub(1)
                .map_or(0.0, |last| col[last] - self.sent[last * joints + j]);
            let (min, max) = joint.limits_radians();
            for i in 0..frames {
                let s = ((i + 1) as f32 / FIT_SEAM_FRAMES as f32).min(1.0);
                let left = 1.0 - s * s * (3.0 - 2.0 * s);
                angles[i * joints + j] = (col[before + i] - moved * left).clamp(min, max);
            }
        }
    }

    /// What the robot shows of each of `poses`: its moving points, retargeted against the
    /// stance of the frames played so far (or of `poses`, before any); from `unsent` on,
    /// fitted to the joints' rates and played through the output loop's rate limiters after
    /// the frames sent, as the servos will show them.
    fn robot_points(&self, poses: &[Pose], unsent: usize) -> Vec<[Vec3; MOVING_POINTS]> {
        let humans = humans_of(poses);
        let reference = if self.stance.is_empty() {
            StanceReference::from_frames(&humans)
        } else {
            self.stance.reference()
        };
        let mut angles = Vec::new();
        let mut balance = self.balance;
        self.retargeter()
            .limited_frames(&humans, &reference, &mut balance, &mut angles);
        let joints = self.robot.joints.len();
        let unsent = unsent.min(humans.len()) * joints;
        self.fit_rates(&mut angles[unsent..], &[]);
        let mut played = Vec::with_capacity(angles.len() - unsent);
        self.loop_model.preview(&angles[unsent..], &mut played);
        angles[unsent..].copy_from_slice(&played);
        angles
            .chunks(joints)
            .map(|frame| moving_points(&self.robot, frame))
            .collect()
    }
}

/// The retargeter's view of each of `poses`: its joints in the world.
fn humans_of(poses: &[Pose]) -> Vec<HumanFrame> {
    poses
        .iter()
        .map(|p| HumanFrame::from_globals(&fk::forward(p)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::{FEATURE_DIM, FeatureRow, ONSET};
    use crate::motion::skeleton::Joint;
    use crate::rhythm::retrack::HEARD_TEMPO_AFTER_FRAMES;
    use glam::{Quat, Vec3};
    use std::sync::{Arc, Mutex};

    /// Beats every 20 frames from 6; the dance's speed dips 4 frames after each.
    const BEAT_PERIOD: usize = 20;
    const FIRST_BEAT: usize = 6;

    /// What the fake generator was given and gave, window by window.
    #[derive(Default)]
    struct Log {
        features: Vec<Vec<FeatureRow>>,
        keeps: Vec<Vec<Pose>>,
        windows: Vec<Vec<Pose>>,
    }

    /// A pelvis walking along x, `keep` first, then a speed that dips late for every beat
    /// of the window's music frames. With `arm_swing` (radians), the arms also swing up and
    /// down by that much, still at the top and the bottom 4 frames before each beat.
    struct Swinging {
        log: Arc<Mutex<Log>>,
        arm_swing: f64,
    }

    impl WindowGenerator for Swinging {
        fn window_frames(&self) -> usize {
            150
        }

        fn generate(
            &mut self,
            features: &[FeatureRow],
            keep: &[Pose],
        ) -> Result<Vec<Pose>, GenerateError> {
            let mut log = self.log.lock().expect("log");
            log.features.push(features.to_vec());
            let start = 75 * log.windows.len();
            let mut out = keep.to_vec();
            let mut x = keep.last().map_or(0.0, |p| p.root.x);
            while out.len() < 150 {
                let frame = (start + out.len()) as f64;
                let t = frame - (FIRST_BEAT + 4) as f64;
                let phase = std::f64::consts::TAU * t / BEAT_PERIOD as f64;
                x += ((1.0 - 0.9 * phase.cos()) / 30.0) as f32;
                let mut p = Pose::standing();
                p.root = Vec3::new(x, 0.0, 0.9);
                if self.arm_swing > 0.0 {
                    let t = frame + (BEAT_PERIOD / 2 - FIRST_BEAT + 4) as f64;
                    let phase = std::f64::consts::PI * t / BEAT_PERIOD as f64;
                    let down = (1.0 + self.arm_swing * phase.sin()) as f32;
                    p.rotations[Joint::LShoulder.index()] = Quat::from_rotation_z(-down);
                    p.rotations[Joint::RShoulder.index()] = Quat::from_rotation_z(down);
                }
                out.push(p);
            }
            log.keeps.push(keep.to_vec());
            log.windows.push(out.clone());
            Ok(out)
        }
    }

    /// 900 feature rows with a beat every [`BEAT_PERIOD`] frames from [`FIRST_BEAT`].
    fn beat_rows() -> Vec<FeatureRow> {
        let mut rows = vec![[0.0f32; FEATURE_DIM]; 900];
        for row in rows.iter_mut().skip(FIRST_BEAT).step_by(BEAT_PERIOD) {
            row[BEAT.start] = 1.0;
        }
        rows
    }

    /// A hop maker over [`Swinging`] for the OP3, and the log of what it generated.
    fn swinging_maker(config: &LiveConfig) -> (HopMaker, Arc<Mutex<Log>>) {
        let log = Arc::new(Mutex::new(Log::default()));
        let robot = crate::robot::load("op3").expect("op3");
        let generator = Swinging {
            log: log.clone(),
            arm_swing: 0.0,
        };
        let maker = HopMaker::new(Box::new(generator), None, robot, config);
        (maker, log)
    }

    /// `maker`'s next hop from `rows`, their onsets heard no further, at [`BEAT_PERIOD`].
    fn make(
        maker: &mut HopMaker,
        rows: &[FeatureRow],
        poses: &mut Vec<Pose>,
        angles: &mut Vec<f32>,
    ) -> HopReport {
        let envelope: Vec<f32> = rows.iter().map(|r| r[ONSET.start]).collect();
        let heard = Heard {
            rows,
            envelope: &envelope,
            beat_period_frames: Some(BEAT_PERIOD as f64),
            since: 0,
            rows_from: 0,
        };
        maker.make(heard, poses, angles).expect("hop")
    }

    #[test]
    fn each_hop_starts_on_the_frame_after_the_last_one_shown() {
        // The swinging pelvis is the dance's own motion: the robot shows none of it.
        let config = LiveConfig {
            retrack_beats: false,
            sync_on: SyncOn::Dance,
            ..LiveConfig::default()
        };
        let (mut maker, log) = swinging_maker(&config);
        let rows = beat_rows();
        let (mut poses, mut angles) = (Vec::new(), Vec::new());
        let mut offsets = Vec::new();
        for k in 0..8 {
            let report = make(&mut maker, &rows, &mut poses, &mut angles);
            assert_eq!(report.start_frame, maker.first_new_frame(k));
            assert_eq!(poses.len(), maker.first_new_frame(k + 1), "hop {k}");
            assert_eq!(angles.len(), (poses.len() - report.start_frame) * 20);
            offsets.push(report.synced.offset);
        }
        let log = log.lock().expect("log");
        let context = 75 - PREVIEW_FRAMES;
        for k in 1..8 {
            let (keep, before) = (&log.keeps[k], &log.windows[k - 1]);
            let first = maker.first_new_frame(k);
            assert_eq!(keep[..context], poses[first - context..first], "window {k}");
            // The last frame hop k − 1 played shows its window's frame 149 − PREVIEW_FRAMES,
            // moved by the hop's offset.
            let unshown = (150 - PREVIEW_FRAMES as isize + offsets[k - 1]) as usize;
            assert_eq!(
                poses[first - 1],
                before[unshown - 1],
                "hop {} ends on it",
                k - 1
            );
            assert_eq!(keep[context..], before[unshown..], "window {k}");
            assert_eq!(
                poses[first], log.windows[k][context],
                "hop {k} plays on from it"
            );
        }
        assert!(
            offsets.iter().any(|&o| o != 0),
            "no hop ended off: {offsets:?}"
        );
    }

    /// A window whose own version of the frames it was given stands 30 cm to the side and
    /// 5 cm higher, its first joint turned 0.5 rad, and walks on from there at 1 cm a frame.
    struct Disagreeing;

    impl WindowGenerator for Disagreeing {
        fn window_frames(&self) -> usize {
            150
        }

        fn generate(
            &mut self,
            _features: &[FeatureRow],
            keep: &[Pose],
        ) -> Result<Vec<Pose>, GenerateError> {
            let mut out: Vec<Pose> = keep
                .iter()
                .map(|p| {
                    let mut own = *p;
                    own.root += Vec3::new(0.0, 0.3, 0.05);
                    own.rotations[1] = glam::Quat::from_rotation_x(0.5) * own.rotations[1];
                    own
                })
                .collect();
            let mut last = out.last().copied().unwrap_or_else(Pose::standing);
            while out.len() < 150 {
                last.root.x += 0.01;
                out.push(last);
            }
            Ok(out)
        }
    }

    #[test]
    fn a_window_that_disagrees_with_the_frames_played_does_not_jump_at_the_seam() {
        let rows = vec![[0.0f32; FEATURE_DIM]; 600];
        for ease_seams in [true, false] {
            let config = LiveConfig {
                beat_sync: None,
                retrack_beats: false,
                ease_seams,
                ..LiveConfig::default()
            };
            let robot = crate::robot::load("op3").expect("op3");
            let mut maker = HopMaker::new(Box::new(Disagreeing), None, robot, &config);
            let (mut poses, mut angles) = (Vec::new(), Vec::new());
            for _ in 0..4 {
                make(&mut maker, &rows, &mut poses, &mut angles);
            }
            let steps = poses.windows(2).map(|w| {
                let turn = w[1].rotations[1].angle_between(w[0].rotations[1]);
                ((w[1].root - w[0].root).length(), turn)
            });
            let (step, turn) = steps.fold((0.0f32, 0.0f32), |(a, b), (c, d)| (a.max(c), b.max(d)));
            if ease_seams {
                assert!(step < 0.02 && turn < 0.05, "step {step} m, turn {turn} rad");
            } else {
                assert!(step > 0.25 && turn > 0.45, "step {step} m, turn {turn} rad");
            }
        }
    }

    #[test]
    fn syncing_on_the_robot_puts_the_beats_it_shows_on_the_music() {
        // The dance's mean speed follows its pelvis, which the robot does not show; the
        // robot's follows the arms, whose minima fall 8 frames before the pelvis's. The arms
        // swing at the OP3's acceleration limit, so the servos lag them: synced on the
        // angles retargeted frame by frame, the servos showed their minima 6.1 frames off.
        let rows = beat_rows();
        let robot = crate::robot::load("op3").expect("op3");
        let mut miss = Vec::new();
        for sync_on in [SyncOn::Robot, SyncOn::Dance] {
            let config = LiveConfig {
                retrack_beats: false,
                sync_on,
                ..LiveConfig::default()
            };
            let generator = Swinging {
                log: Arc::default(),
                arm_swing: 0.4,
            };
            let mut maker = HopMaker::new(Box::new(generator), None, robot.clone(), &config);
            let (mut poses, mut angles, mut all) = (Vec::new(), Vec::new(), Vec::new());
            for _ in 0..6 {
                make(&mut maker, &rows, &mut poses, &mut angles);
                all.extend_from_slice(&angles);
            }
            // What the servos show: the angles sent, through the output loop's limiters.
            let mut played = Vec::new();
            LoopModel::new(&robot, config.loop_rate_hz, FRAME_RATE).preview(&all, &mut played);
            let shown: Vec<_> = played
                .chunks(robot.joints.len())
                .map(|frame| moving_points(&robot, frame))
                .collect();
            let minima = crate::eval::bas::kinematic_beats(&shown);
            // Beats after the first hop, inside the frames played.
            let beats = (FIRST_BEAT..shown.len() - 20)
                .step_by(BEAT_PERIOD)
                .filter(|&b| b >= 75);
            let distances: Vec<usize> = beats
                .map(|b| minima.iter().map(|&m| m.abs_diff(b)).min().unwrap_or(99))
                .collect();
            miss.push(distances.iter().sum::<usize>() as f64 / distances.len() as f64);
        }
        assert!(
            miss[0] <= 2.5,
            "synced on the robot: {:.1} frames off",
            miss[0]
        );
        assert!(
            miss[1] >= 4.0,
            "synced on the dance: {:.1} frames off",
            miss[1]
        );
    }

    #[test]
    fn hops_are_fitted_to_the_joints_rates_across_their_seams() {
        // Arms swinging ±0.8 rad on the beat want 18 rad/s², the OP3 allows 8.7.
        let rows = beat_rows();
        let robot = crate::robot::load("op3").expect("op3");
        let generator = Swinging {
            log: Arc::default(),
            arm_swing: 0.8,
        };
        let config = LiveConfig::default();
        let mut maker = HopMaker::new(Box::new(generator), None, robot.clone(), &config);
        let (mut poses, mut angles, mut all) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..6 {
            make(&mut maker, &rows, &mut poses, &mut angles);
            all.extend_from_slice(&angles);
        }
        let n = robot.joints.len();
        for (j, joint) in robot.joints.iter().enumerate() {
            let column: Vec<f32> = all.chunks(n).map(|f| f[j]).collect();
            let (v, _) = crate::robot::limits::peak_rates(&column, FRAME_RATE);
            let vmax = joint.max_velocity.to_radians_per_second().0;
            let amax = joint.max_accel.to_radians_per_second2().0;
            let over = column
                .windows(3)
                .filter(|w| ((w[2] - 2.0 * w[1] + w[0]) * 900.0).abs() > 1.05 * amax)
                .count();
            assert!(v <= vmax, "{} at {v} rad/s, past {vmax}", joint.name);
            // Only a few frames where a hop meets the frames sent before it, which the output
            // loop's limiter takes up; unfitted, 206 of the 495 frames were past the limit.
            assert!(
                over <= 8,
                "{} past {amax} rad/s² on {over} frames",
                joint.name
            );
        }
    }

    #[test]
    fn aimed_hops_sync_to_the_given_beats_and_the_model_hears_its_own() {
        // The rows carry no beats: unaimed, beat sync has nothing to meet.
        let rows = vec![[0.0f32; FEATURE_DIM]; 900];
        let aim: Vec<usize> = (FIRST_BEAT..900).step_by(BEAT_PERIOD).collect();
        for aimed in [false, true] {
            let config = LiveConfig {
                retrack_beats: false,
                sync_on: SyncOn::Dance,
                ..LiveConfig::default()
            };
            let (mut maker, log) = swinging_maker(&config);
            if aimed {
                maker.aim_at(aim.clone());
            }
            let (mut poses, mut angles) = (Vec::new(), Vec::new());
            let (mut beats, mut matched) = (0, 0);
            for _ in 0..4 {
                let report = make(&mut maker, &rows, &mut poses, &mut angles);
                beats += report.synced.beats;
                matched += report.synced.matched;
            }
            let log = log.lock().expect("log");
            assert!(log.features.iter().flatten().all(|r| r[BEAT.start] == 0.0));
            if aimed {
                assert!(beats >= 15 && matched > 0, "{matched} of {beats}");
                let played: Vec<usize> = aim
                    .iter()
                    .copied()
                    .filter(|&b| b < maker.first_new_frame(4))
                    .collect();
                assert_eq!(maker.aimed_beats(), played);
            } else {
                assert_eq!((beats, matched), (0, 0));
                assert!(maker.aimed_beats().is_empty());
            }
        }
    }

    #[test]
    fn re_tracking_puts_a_windows_heard_beats_on_the_onsets() {
        // Onsets every 20 frames from 6; the live tracker announced its beats half a beat
        // late, on 16.
        let mut rows = vec![[0.0f32; FEATURE_DIM]; 300];
        for (t, row) in rows.iter_mut().enumerate() {
            row[ONSET.start] = if t % 20 == 6 { 1.0 } else { 0.05 };
            row[BEAT.start] = if t % 20 == 16 { 1.0 } else { 0.0 };
        }
        for (on, phase, count) in [(false, 16, 8), (true, 6, 7)] {
            let config = LiveConfig {
                beat_sync: None,
                retrack_beats: on,
                ..LiveConfig::default()
            };
            let (mut maker, log) = swinging_maker(&config);
            let (mut poses, mut angles) = (Vec::new(), Vec::new());
            for k in 0..2 {
                let heard = &rows[..maker.rows_needed(k)];
                make(&mut maker, heard, &mut poses, &mut angles);
            }
            let log = log.lock().expect("log");
            // Window 1 covers frames 75..225, heard to 215, the rest predicted by bars.
            let beats: Vec<usize> = events(&log.features[1], BEAT.start)
                .into_iter()
                .map(|t| t + 75)
                .collect();
            assert_eq!(beats.len(), count, "retracking {on}: {beats:?}");
            assert!(
                beats.iter().all(|b| b % 20 == phase),
                "retracking {on}: {beats:?}"
            );
        }
    }

    #[test]
    fn past_20_s_re_tracking_takes_the_heard_musics_own_tempo() {
        // Onsets every 12 frames from 3 (150 BPM) while the tracker holds 20 frames a beat.
        let n = HEARD_TEMPO_AFTER_FRAMES + 300;
        let mut rows = vec![[0.0f32; FEATURE_DIM]; n];
        for (t, row) in rows.iter_mut().enumerate() {
            row[ONSET.start] = if t % 12 == 3 { 4.0 } else { 0.05 };
        }
        let config = LiveConfig {
            beat_sync: None,
            ..LiveConfig::default()
        };
        let (mut maker, log) = swinging_maker(&config);
        let (mut poses, mut angles) = (Vec::new(), Vec::new());
        let mut k = 0;
        while maker.rows_needed(k) <= n {
            let heard = &rows[..maker.rows_needed(k)];
            make(&mut maker, heard, &mut poses, &mut angles);
            k += 1;
        }
        let log = log.lock().expect("log");
        let on_onsets = |k: usize| {
            let beats = events(&log.features[k], BEAT.start);
            let start = maker.schedule().hop() * k;
            let hits = beats.iter().filter(|&&t| (t + start) % 12 == 3).count();
            (hits, beats.len())
        };
        // Early windows are re-tracked at the tracker's 20 frames, the last at 12.
        let (hits, beats) = on_onsets(1);
        assert!(
            hits * 2 < beats,
            "window 1: {hits} of {beats} beats on the onsets"
        );
        let (hits, beats) = on_onsets(k - 1);
        assert!(
            beats >= 11 && hits == beats,
            "window {}: {hits} of {beats}",
            k - 1
        );
    }
}
