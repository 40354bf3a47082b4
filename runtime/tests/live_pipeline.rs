//! Live mode's threads end to end on a synthesised groove played as if live: audio →
//! streaming features and beats → window generation with the overlap inpainted → the
//! output loop on a simulated OP3. The generator here is a test double (the model-backed
//! one is tested with the model); everything around it is the product's code.

#![allow(clippy::unwrap_used)] // a test: a failed step should fail loudly

use glam::Quat;
use pamd::audio::groove::Groove;
use pamd::audio::live::LiveAudio;
use pamd::bus::sim::SimTransport;
use pamd::bus::{BusConfig, ProtocolBus};
use pamd::features::{FeatureRow, ONSET};
use pamd::live::{GenerateError, LiveConfig, LiveMode, WindowGenerator};
use pamd::motion::Pose;
use pamd::playback::{EndReason, Hooks, PlayConfig, Player, Recording, SimWallClock};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Each window's `keep` and output.
type WindowLog = Arc<Mutex<Vec<(Vec<Pose>, Vec<Pose>)>>>;

/// Raises the left arm with the onset envelope; checks nothing itself but logs every
/// window's `keep` and output so the test can check the inpainting.
struct OnsetArm {
    log: WindowLog,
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
        for row in &features[keep.len()..] {
            let mut p = Pose::standing();
            let lift = (row[ONSET.start] / 4.0).clamp(0.0, 1.0);
            p.rotations[16] = Quat::from_rotation_z(-1.4 + 1.2 * lift);
            out.push(p);
        }
        self.log.lock().unwrap().push((keep.to_vec(), out.clone()));
        Ok(out)
    }
}

fn run(mode: LiveMode) {
    let groove = Groove {
        bpm: 120.0,
        bars: 6,
        rate_hz: 22_050,
    };
    let source = groove.play_as_live();
    let audio = LiveAudio::new(Box::new(source)).unwrap();
    let robot = pamd::robot::load("op3").unwrap();
    let log = Arc::new(Mutex::new(Vec::new()));
    let config = LiveConfig {
        mode,
        ..LiveConfig::default()
    };
    let mut pipeline = pamd::live::start(
        audio,
        Box::new(OnsetArm {
            log: Arc::clone(&log),
        }),
        robot.clone(),
        config,
        Instant::now(),
    )
    .unwrap();

    let mut bus = ProtocolBus::new(
        SimTransport::new(robot.sim_bus().unwrap()),
        BusConfig::new(robot.protocol),
    );
    robot.apply_goal_limits(&mut bus).unwrap();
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

    // Every window after the first was given the previous window's second half.
    let log = log.lock().unwrap();
    assert!(log.len() >= 4, "{} windows for 12 s", log.len());
    assert!(log[0].0.is_empty());
    for w in log.windows(2) {
        assert_eq!(w[1].0, w[0].1[75..].to_vec(), "{mode:?}: overlap inpainted");
    }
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
    let windows = log.len();
    drop(log);
    let dance = pipeline.join();
    assert_eq!(
        dance.len(),
        150 + 75 * (windows - 1),
        "every delivered frame, in order"
    );
}

#[test]
fn lookahead_mode_dances_to_a_groove() {
    run(LiveMode::Lookahead);
}

#[test]
fn delay_mode_dances_to_a_groove() {
    run(LiveMode::Delay);
}
