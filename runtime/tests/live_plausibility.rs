//! The plausibility monitor inside live mode: a generator that twists the body into a
//! pose nobody makes once a window; the generation thread scores every new frame with the
//! shipped pose prior, counts the twisted ones for the status line and, with pull, replaces
//! them before they are retargeted, so the dance that was played has none.

#![allow(clippy::unwrap_used)] // a test: a failed step should fail loudly

use glam::{Quat, Vec3};
use pamd::audio::groove::Groove;
use pamd::audio::live::LiveAudio;
use pamd::bus::sim::SimTransport;
use pamd::clock::{Clock, MusicClock, SystemClock};
use pamd::eval::plausibility::PoseScorer;
use pamd::features::FeatureRow;
use pamd::live::hop_maker::PREVIEW_FRAMES;
use pamd::live::{GenerateError, LiveConfig, LiveMode, PlausibilityMonitor, WindowGenerator};
use pamd::model::{Manifest, Threads, default_dir};
use pamd::motion::Pose;
use pamd::playback::{EndReason, Hooks, PlayConfig, Player, SimWallClock};
use pamd::units::Radians;
use std::io::Write as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The frame of each window that is twisted.
const TWISTED_AT: usize = 120;

fn calm() -> Pose {
    let mut p = Pose::standing();
    p.rotations[16] = Quat::from_rotation_z(-1.2);
    p.rotations[17] = Quat::from_rotation_z(1.2);
    p
}

/// Hips, knees, shoulders and elbows turned 170° about the vertical.
fn twisted() -> Pose {
    let mut p = calm();
    for j in [1, 2, 4, 5, 16, 17, 18, 19] {
        p.rotations[j] = Quat::from_axis_angle(Vec3::Y, 170f32.to_radians());
    }
    p
}

/// Calm poses, but frame [`TWISTED_AT`] of every window twisted.
struct OneTwist;

impl WindowGenerator for OneTwist {
    fn window_frames(&self) -> usize {
        150
    }

    fn generate(
        &mut self,
        features: &[FeatureRow],
        keep: &[Pose],
    ) -> Result<Vec<Pose>, GenerateError> {
        let mut out: Vec<Pose> = keep.to_vec();
        out.extend(
            (keep.len()..features.len()).map(|i| if i == TWISTED_AT { twisted() } else { calm() }),
        );
        Ok(out)
    }
}

#[test]
fn twisted_frames_are_counted_and_pulled_before_the_robot() {
    let manifest = match Manifest::load(&default_dir()) {
        Ok(m) => m,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "skipping: no shipped model ({e})");
            return;
        }
    };
    let mut scorer = PoseScorer::load(&manifest, Threads::ONE).unwrap();
    let mut d = Vec::new();
    scorer.score(&[calm(), twisted()], &mut d).unwrap();
    assert!(d[1].0 > 4.0 * d[0].0, "the prior tells them apart: {d:?}");
    let threshold = Radians((d[0].0 * d[1].0).sqrt());
    let monitor = PlausibilityMonitor::new(scorer, threshold, true);

    let groove = Groove {
        bpm: 120.0,
        bars: 4,
        rate_hz: 22_050,
    };
    let clock: Arc<dyn Clock> = Arc::new(SystemClock::new());
    let source = groove.play_as_live(Arc::clone(&clock));
    let audio = LiveAudio::new(Box::new(source)).unwrap();
    let robot = pamd::robot::load("op3").unwrap();
    // Without beat sync every later window inpaints exactly 75 frames.
    let config = LiveConfig {
        mode: LiveMode::Lookahead,
        beat_sync: None,
        ..LiveConfig::default()
    };
    let mut pipeline = pamd::live::start_monitored(
        audio,
        Box::new(OneTwist),
        Some(monitor),
        robot.clone(),
        config,
        MusicClock::start(clock),
    )
    .unwrap();
    let mut bus = robot
        .bus(SimTransport::new(robot.sim_bus().unwrap()))
        .unwrap();
    let stop = AtomicBool::new(false);
    let player = Player::new(&robot, 3000);
    let progress = player.progress();
    let report = player
        .run(
            &mut bus,
            &mut SimWallClock::start(),
            &mut pipeline.targets,
            &PlayConfig::default(),
            Hooks {
                stop: &stop,
                record: None,
                on_dance_start: None,
            },
        )
        .unwrap();
    assert_eq!(
        report.ended,
        EndReason::Finished,
        "{:?}",
        pipeline.targets.failure()
    );

    let stats = Arc::clone(&pipeline.stats);
    let windows = stats.windows.load(Ordering::Relaxed);
    // Window 0 generates frames 0..150, each later one 75..150 after its inpainted first
    // half: the twist at 120 is new in every window, and played (a hop leaves its window's
    // last PREVIEW_FRAMES to the next).
    assert!(windows >= 2, "{windows} windows");
    assert_eq!(stats.implausible_frames.load(Ordering::Relaxed), windows);
    assert_eq!(stats.pulled_frames.load(Ordering::Relaxed), windows);
    assert_eq!(
        stats.scored_frames.load(Ordering::Relaxed),
        150 + 75 * (windows - 1)
    );
    let line = pamd::live::status::line(&stats, &progress, LiveMode::Lookahead, 0.0, false);
    assert!(line.contains(&format!("implausible {windows}/")), "{line}");
    let summary = pamd::live::status::plausibility_summary(&stats, threshold.0).unwrap();
    assert!(summary.contains(&format!("{windows} of")), "{summary}");

    let dance = pipeline.join();
    assert_eq!(
        dance.len() as u64,
        (150 - PREVIEW_FRAMES) as u64 + 75 * (windows - 1)
    );
    assert!(
        dance.iter().all(|p| *p != twisted()),
        "no twisted frame reached the output"
    );
    let k = TWISTED_AT;
    assert!(
        dance[k].rotations[4].angle_between(calm().rotations[4]) < 170f32.to_radians() * 0.8,
        "frame {k} was pulled toward the calm pose"
    );
}
