//! Live mode's threads end to end on a synthesised groove played as if live: audio →
//! streaming features and beats → window generation with the overlap inpainted → the
//! output loop on a simulated OP3. The generator here is a test double (the model-backed
//! one is tested with the model); everything around it is the product's code.

#![allow(clippy::unwrap_used)] // a test: a failed step should fail loudly

use glam::Quat;
use pamd::audio::groove::Groove;
use pamd::audio::live::LiveAudio;
use pamd::audio::resample::resample;
use pamd::bus::sim::SimTransport;
use pamd::clock::{Clock, MusicClock, SystemClock};
use pamd::features::{FeatureRow, ONSET, SAMPLE_RATE};
use pamd::live::hop_maker::{HopMaker, PREVIEW_FRAMES};
use pamd::live::hops::HopBuffer;
use pamd::live::replay::replay;
use pamd::live::{GenerateError, LiveConfig, LiveMode, WindowGenerator};
use pamd::motion::Pose;
use pamd::playback::{EndReason, Hooks, PlayConfig, Player, Recording, SimWallClock};
use pamd::retime::BeatSync;
use pamd::robot::Robot;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Each window's `keep` and output.
type WindowLog = Arc<Mutex<Vec<(Vec<Pose>, Vec<Pose>)>>>;

/// Music times (s) at which the right arm is raised for [`PULSE_S`]: irregular, so a dance
/// played at the wrong offset cannot line up with them.
const PULSES_S: [f64; 5] = [4.5, 6.0, 8.5, 9.5, 11.0];
const PULSE_S: f64 = 0.4;

/// Raises the left arm with the onset envelope and the right arm at [`PULSES_S`] of music
/// time (it counts windows: window k starts at frame 75 k); checks nothing itself but logs
/// every window's `keep` and output so the test can check the inpainting.
struct OnsetArm {
    log: WindowLog,
    windows: usize,
}

fn pulse_at(frame: usize) -> bool {
    let t = frame as f64 / 30.0;
    PULSES_S.iter().any(|&p| t >= p && t < p + PULSE_S)
}

impl WindowGenerator for OnsetArm {
    fn window_frames(&self) -> usize {
        150
    }

    fn generate(
        &mut self,
        features: &[FeatureRow],
        keep: &[Pose],
    ) -> Result<Vec<Pose>, GenerateError> {
        if features.len() != 150 {
            return Err(GenerateError::Shape {
                expected: 150,
                got: features.len(),
            });
        }
        let mut out: Vec<Pose> = keep.to_vec();
        let first = 75 * self.windows + keep.len();
        for (i, row) in features[keep.len()..].iter().enumerate() {
            let mut p = Pose::standing();
            let lift = (row[ONSET.start] / 4.0).clamp(0.0, 1.0);
            p.rotations[16] = Quat::from_rotation_z(-1.4 + 1.2 * lift);
            let raise = if pulse_at(first + i) { 0.6 } else { 0.0 };
            p.rotations[17] = Quat::from_rotation_z(1.4 - raise);
            out.push(p);
        }
        self.windows += 1;
        self.log.lock().unwrap().push((keep.to_vec(), out.clone()));
        Ok(out)
    }
}

/// Live mode on the groove; `beat_sync` retimes each hop (the music-clock check assumes the
/// generator's own timing, so it runs only without it).
/// One real-time run at a time: each plays a groove on the wall clock with its threads, and
/// four side by side on a two-core machine shift the output loop against the music clock.
static REAL_TIME: Mutex<()> = Mutex::new(());

fn run(mode: LiveMode, beat_sync: Option<BeatSync>) {
    let _one_at_a_time = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let groove = Groove {
        bpm: 120.0,
        bars: 6,
        rate_hz: 22_050,
    };
    let clock: Arc<dyn Clock> = Arc::new(SystemClock::new());
    let source = groove.play_as_live(Arc::clone(&clock));
    let audio = LiveAudio::new(Box::new(source)).unwrap();
    let robot = pamd::robot::load("op3").unwrap();
    let log = Arc::new(Mutex::new(Vec::new()));
    let config = LiveConfig {
        mode,
        beat_sync,
        ..LiveConfig::default()
    };
    let mut pipeline = pamd::live::start(
        audio,
        Box::new(OnsetArm {
            log: Arc::clone(&log),
            windows: 0,
        }),
        robot.clone(),
        config,
        MusicClock::start(clock),
    )
    .unwrap();

    let mut bus = robot
        .bus(SimTransport::new(robot.sim_bus().unwrap()))
        .unwrap();
    let mut recording = Recording::with_capacity(robot.joints.len(), 4000);
    let stop = AtomicBool::new(false);
    let report = Player::new(&robot, 4000)
        .run(
            &mut bus,
            &mut SimWallClock::start(),
            &mut pipeline.targets,
            &PlayConfig::default(),
            Hooks {
                stop: &stop,
                record: Some(&mut recording),
                on_dance_start: None,
            },
        )
        .unwrap();
    assert_eq!(
        report.ended,
        EndReason::Finished,
        "{mode:?}: {:?}",
        pipeline.targets.failure()
    );
    let tempo = pipeline.stats.tempo().expect("a tempo");
    assert!((tempo - 120.0).abs() < 3.0, "{mode:?}: tracked {tempo} BPM");

    let log = log.lock().unwrap();
    assert!(log.len() >= 4, "{} windows for 12 s", log.len());
    assert!(log[0].0.is_empty());
    // The left shoulder moved with the music, inside its limits.
    let j = robot
        .joints
        .iter()
        .position(|j| j.name == "l_sho_roll")
        .unwrap();
    let (lo, hi) = robot.joints[j].tick_limits();
    let goals: Vec<f32> = (0..recording.len())
        .map(|i| recording.goal_row(i)[j])
        .collect();
    assert!(goals.iter().all(|&g| g >= lo.0 as f32 && g <= hi.0 as f32));
    let spread = goals.iter().cloned().fold(f32::MIN, f32::max)
        - goals.iter().cloned().fold(f32::MAX, f32::min);
    assert!(
        spread > 50.0,
        "{mode:?}: the arm hardly moved ({spread} ticks)"
    );
    if beat_sync.is_none() {
        check_music_clock(
            &robot,
            &recording,
            mode,
            &pipeline.targets,
            groove.duration_s(),
        );
    }
    let stats = Arc::clone(&pipeline.stats);
    let windows = log.len();
    let dance = pipeline.join();
    if mode == LiveMode::Delay {
        // Delay mode's windows wait for all their rows, so the clockless replay of the same
        // samples makes the same dance.
        let samples = resample(&groove.render(), groove.rate_hz, SAMPLE_RATE).unwrap();
        let generator = OnsetArm {
            log: Arc::new(Mutex::new(Vec::new())),
            windows: 0,
        };
        let mut maker = HopMaker::new(Box::new(generator), None, robot, &config);
        let replayed = replay(&samples, &mut maker, config).unwrap();
        assert_eq!(replayed.dance.len(), dance.len());
        assert!(
            replayed.dance == dance,
            "the replay's dance differs from live mode's"
        );
    }
    let first = 150 - PREVIEW_FRAMES;
    assert_eq!(
        dance.len(),
        first + 75 * (windows - 1),
        "every delivered frame, in order"
    );
    // Every window after the first was given the frames played for its first
    // 75 − PREVIEW_FRAMES, then the frames of the window before after the last one shown
    // (the preview, less what a hop that ended ahead showed, plus what one behind did not).
    let context = 75 - PREVIEW_FRAMES;
    for (k, (keep, _)) in log.iter().enumerate().skip(1) {
        assert_eq!(
            keep[..context],
            dance[75 * k..75 * k + context],
            "{mode:?}: overlap inpainted"
        );
        let unshown = keep.len() - context;
        let before = &log[k - 1].1;
        assert_eq!(
            keep[context..],
            before[150 - unshown..],
            "{mode:?}: window {k}"
        );
        match beat_sync {
            None => assert_eq!(unshown, PREVIEW_FRAMES),
            Some(s) => assert!(unshown <= PREVIEW_FRAMES + s.max_shift_frames),
        }
    }
    let (beats, synced) = (
        stats.sync_beats.load(Ordering::Relaxed),
        stats.synced_beats.load(Ordering::Relaxed),
    );
    if beat_sync.is_some() {
        // 120 BPM; the windows carry the tracked beats of the music heard by then, and the
        // arm rises with the groove's onsets.
        assert!(
            beats >= 10 && synced > 0 && synced <= beats,
            "{synced} of {beats} beats synced"
        );
        let mut raw: Vec<Pose> = log[0].1[..first].to_vec();
        for (_, window) in log.iter().skip(1) {
            raw.extend_from_slice(&window[context..first]);
        }
        assert!(dance != raw, "beat sync matched beats but retimed nothing");
    } else {
        assert_eq!(beats, 0);
    }
}

#[test]
fn lookahead_mode_dances_to_a_groove() {
    run(LiveMode::Lookahead, None);
}

#[test]
fn delay_mode_dances_to_a_groove() {
    run(LiveMode::Delay, None);
}

#[test]
fn beat_sync_retimes_the_hops_and_inpaints_what_was_played() {
    run(LiveMode::Lookahead, LiveConfig::default().beat_sync);
}

#[test]
fn beat_synced_delay_mode_plays_what_the_replay_makes() {
    run(LiveMode::Delay, LiveConfig::default().beat_sync);
}

/// Music time by which the dance has fully blended in over the idle sway, seconds: the
/// presence gates need 3 s of pulse and a third of a second more, then the blend 1 s.
const DANCE_IN_S: f64 = 4.4;

/// The right arm rises on the music's clock: each rise the robot made in the dance comes
/// within a few tenths of a second after a pulse (plus the delay), whenever the dance began
/// (the rate limiter takes about 0.25 s to the midpoint; the rest is slack for a loaded machine).
fn check_music_clock(
    robot: &Robot,
    rec: &Recording,
    mode: LiveMode,
    targets: &HopBuffer,
    music_s: f64,
) {
    let j = robot
        .joints
        .iter()
        .position(|j| j.name == "r_sho_roll")
        .unwrap();
    let start = targets.music_at_dance_start_s().expect("the dance began");
    let delay = LiveConfig {
        mode,
        ..LiveConfig::default()
    }
    .behind_music_s();
    // Dance rows only (not the soft start, not the idle sway before the dance has blended
    // in, not the ease to rest after the music); the recording's clock starts with the
    // music, to a few milliseconds.
    let blended_in = delay + DANCE_IN_S;
    let rows: Vec<(f64, f32)> = (0..rec.len())
        .map(|i| (f64::from(rec.time(i)), rec.goal_row(i)[j]))
        .filter(|&(t, _)| t > (start + 0.05).max(blended_in) && t < music_s + delay)
        .collect();
    let (lo, hi) = rows.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &(_, g)| {
        (lo.min(g), hi.max(g))
    });
    assert!(hi - lo > 50.0, "{mode:?}: the right arm hardly moved");
    let mid = 0.5 * (lo + hi);
    // The raised side is the one the arm spends less time on.
    let above = rows.iter().filter(|r| r.1 > mid).count() * 2 < rows.len();
    let raised = |g: f32| (g > mid) == above;
    let rises: Vec<f64> = rows
        .windows(2)
        .filter(|w| !raised(w[0].1) && raised(w[1].1))
        .map(|w| w[1].0)
        .collect();
    assert!(rises.len() >= 2, "{mode:?}: rises at {rises:?}");
    for t in &rises {
        let lag = PULSES_S
            .iter()
            .map(|p| t - (p + delay))
            .min_by(|a, b| a.abs().total_cmp(&b.abs()))
            .unwrap();
        assert!(
            (-0.2..0.8).contains(&lag),
            "{mode:?}: a rise at {t:.2} s is {lag:.2} s from the nearest pulse (dance began {start:.2} s into the music; rises {rises:?})"
        );
    }
}
