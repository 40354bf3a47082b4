//! Live mode without the clock: a song streamed through the same features and generation
//! stages as the threads run ([`super::stages`]), each hop made from the rows the features
//! thread would have published when the generation thread started it. The dance is the one
//! `pamd live --input SONG` plays when generation keeps up, made as fast as the model runs
//! and the same on every run.

use super::config::LiveConfig;
use super::hop_maker::HopMaker;
use super::presence::Transition;
use super::seam::SeamGap;
use super::stages::{FeatureStage, GenerationStage, HeardUpdate, LiveError, Next};
use crate::features::{BEAT, HOP, SAMPLE_RATE, events};
use crate::motion::Pose;
use crate::retime::Synced;

/// The dance a replay made.
#[derive(Debug, Clone, Default)]
pub struct Replayed {
    /// The human dance, frame by frame at 30 fps from the music's start.
    pub dance: Vec<Pose>,
    /// Servo angles, frames × joints, the same frames.
    pub angles: Vec<f32>,
    /// Music time at which the rows each hop's window was made from had been heard, seconds.
    pub started_s: Vec<f64>,
    /// Beat sync's counts over all hops.
    pub synced: Synced,
    /// The streamed beat column over the whole song, frames: the beats the hops heard.
    pub beats: Vec<usize>,
    /// The beats beat sync aimed each hop at in the frames it played
    /// ([`HopMaker::aimed_beats`]).
    pub aimed: Vec<usize>,
    /// Each inpainted hop's seam gap ([`HopMaker::seam_gaps`]).
    pub seams: Vec<SeamGap>,
    /// The presence gates' changes ([`super::presence`]), in order.
    pub changes: Vec<Transition>,
    /// The beat tracker's beats as it announced them, seconds from the stream's start
    /// (at the sound's onset, as a beat is scored).
    pub tracker_beats_s: Vec<f64>,
    /// Segments of heard music begun after the first ([`super::segments`]).
    pub segments: usize,
}

/// Replay live mode (`config`'s mode, lead and delay) over mono `samples` at
/// [`SAMPLE_RATE`], making the hops with `maker`: the pipeline's features and generation
/// stages, driven by the music time of the samples delivered instead of a clock.
pub fn replay(
    samples: &[f32],
    maker: &mut HopMaker,
    config: LiveConfig,
) -> Result<Replayed, LiveError> {
    let mut features = FeatureStage::new(config.tracker);
    let mut stage = GenerationStage::new(&mut *maker, config);
    let chunks: Vec<&[f32]> = samples.chunks(HOP).collect();
    let chunk_s = HOP as f64 / f64::from(SAMPLE_RATE);
    let mut out = Replayed::default();
    // State c: c chunks delivered, at music time c · chunk_s. The generation thread holds
    // the same rows until the next chunk arrives, so it starts a window in state c if it
    // would start just before then. With the last chunk the stream also ends.
    let mut c = 0;
    loop {
        let next_s = (c + 1) as f64 * chunk_s - 1e-9;
        match stage.next(next_s) {
            Next::Wait(_) => {
                let mut hear = |update: HeardUpdate, stage: &mut GenerationStage<_>| {
                    out.changes.extend_from_slice(&update.changes);
                    let first = stage.rows_heard();
                    out.beats
                        .extend(events(&update.rows, BEAT.start).iter().map(|b| b + first));
                    stage.hear(update);
                };
                let Some(chunk) = chunks.get(c) else {
                    // No samples at all: the stream ends at once.
                    hear(features.finish()?, &mut stage);
                    stage.end(Ok(()));
                    continue;
                };
                hear(features.push(chunk)?, &mut stage);
                c += 1;
                if c == chunks.len() {
                    hear(features.finish()?, &mut stage);
                    stage.end(Ok(()));
                }
            }
            Next::Make => {
                out.started_s.push(c as f64 * chunk_s);
                let mut angles = Vec::new();
                let report = stage.make(&mut out.dance, &mut angles)?;
                out.angles.extend_from_slice(&angles);
                out.synced.beats += report.synced.beats;
                out.synced.matched += report.synced.matched;
            }
            Next::Done(end) => {
                end?;
                out.segments = stage.segments().changes();
                out.tracker_beats_s = features
                    .tracker()
                    .beats()
                    .iter()
                    .map(|b| b.time.0)
                    .collect();
                out.aimed = maker.aimed_beats().to_vec();
                out.seams = maker.seam_gaps().to_vec();
                return Ok(out);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::groove::Groove;
    use crate::features::FeatureRow;
    use crate::live::hop_maker::PREVIEW_FRAMES;
    use crate::live::{GenerateError, LiveMode, WindowGenerator};

    /// Standing still: what is tested here is when each window starts.
    struct Still;

    impl WindowGenerator for Still {
        fn window_frames(&self) -> usize {
            150
        }

        fn generate(
            &mut self,
            features: &[FeatureRow],
            keep: &[Pose],
        ) -> Result<Vec<Pose>, GenerateError> {
            assert_eq!(features.len(), 150);
            let mut out = keep.to_vec();
            out.resize(150, Pose::standing());
            Ok(out)
        }
    }

    fn groove_replay(mode: LiveMode) -> Replayed {
        let groove = Groove {
            bpm: 120.0,
            bars: 6,
            rate_hz: SAMPLE_RATE,
        };
        let robot = crate::robot::load("op3").expect("op3");
        let config = LiveConfig {
            mode,
            beat_sync: None,
            ..LiveConfig::default()
        };
        let mut maker = HopMaker::new(Box::new(Still), None, robot, &config);
        replay(&groove.render(), &mut maker, config).expect("replay")
    }

    #[test]
    fn the_robot_idles_through_a_gap_and_dances_again_after_it() {
        use crate::live::idle::{IdleCycle, blend_frames};
        use crate::live::presence::Presence;
        let groove = |bpm: f32| {
            Groove {
                bpm,
                bars: 8,
                rate_hz: SAMPLE_RATE,
            }
            .render()
        };
        let mut samples = groove(110.0);
        let gap_s = samples.len() as f64 / f64::from(SAMPLE_RATE);
        // 6 s of faint hiss, then another song.
        let mut x = 1u32;
        samples.extend((0..6 * SAMPLE_RATE).map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x as f32 / u32::MAX as f32 - 0.5) * 0.002
        }));
        let back_s = samples.len() as f64 / f64::from(SAMPLE_RATE);
        samples.extend(groove(140.0));
        let robot = crate::robot::load("op3").expect("op3");
        let config = LiveConfig {
            beat_sync: None,
            ..LiveConfig::default()
        };
        let mut maker = HopMaker::new(Box::new(Still), None, robot.clone(), &config);
        let live = replay(&samples, &mut maker, config).expect("replay");
        let to: Vec<Presence> = live.changes.iter().map(|c| c.to).collect();
        assert_eq!(
            to[..3],
            [Presence::Music, Presence::Silent, Presence::Music],
            "{:?}",
            live.changes
        );
        assert_eq!(live.segments, 1, "the second song is a new segment");
        let idle = IdleCycle::new(&robot, config.legs);
        let (_, weights) = blend_frames(&live.angles, robot.joints.len(), &live.changes, &idle);
        let first = |from_s: f64, w: f32| {
            (0..weights.len())
                .find(|&f| f as f64 / 30.0 >= from_s && weights[f] == w)
                .map(|f| f as f64 / 30.0 - from_s)
        };
        let idled = first(gap_s, 0.0).expect("idled");
        assert!(idled < 2.0, "idle {idled} s after the music stopped");
        let danced = first(back_s, 1.0).expect("danced again");
        assert!(danced < 4.0, "dancing {danced} s after the music came back");
        // The blend never steps: a frame moves it at most the smoothstep's steepest, 1.5
        // times its even share.
        let step = weights
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f32::max);
        let even = (1.0 / (30.0 * crate::live::idle::BLEND_S)) as f32;
        assert!(step <= 1.5 * even + 1e-4, "blend step {step}");
    }

    #[test]
    fn every_hop_is_made_from_the_rows_heard_when_it_starts() {
        // 12 s of music, 361 rows: window 0 but its preview, then hops of 75 frames until
        // one starts after the stream ended with every frame covered (lookahead may start
        // one more before).
        let first = 150 - PREVIEW_FRAMES;
        let look = groove_replay(LiveMode::Lookahead);
        assert_eq!(look.dance.len(), first + 75 * (look.started_s.len() - 1));
        assert!(look.dance.len() >= 361, "{} frames", look.dance.len());
        assert_eq!(look.angles.len(), look.dance.len() * 20);
        let lead = LiveConfig::default().lead_s;
        for (k, &t) in look.started_s.iter().enumerate().skip(1) {
            let due = ((k + 1) * 75 - PREVIEW_FRAMES) as f64 / 30.0;
            // Started by the timer before its hop was due, not later (the first window
            // waits for 2 s of rows, 2 s plus the features' 1.87 s).
            assert!(
                t <= (due - lead).max(3.9) + 1e-9 && t > due - lead - 0.1,
                "hop {k} at {t}"
            );
        }
        let delay = groove_replay(LiveMode::Delay);
        let past_the_end = (first..).step_by(75).find(|&f| f >= 361);
        assert_eq!(
            Some(delay.dance.len()),
            past_the_end,
            "hops until the first hop end at or past row 361"
        );
        for (k, &t) in delay.started_s.iter().enumerate() {
            // Delay mode waits until the last row its hop plays is out of the features.
            let last_row_s = (first + 75 * k) as f64 / 30.0;
            assert!(
                t >= last_row_s.min(12.0) - 0.05,
                "window {k} started at {t} s"
            );
        }
    }
}
