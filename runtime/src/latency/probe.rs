//! The latency procedure's motion: every joint at rest but one, which swings with a turning
//! point on every click, phase-locked to the clicks heard so far. As the output loop's
//! [`Targets`], on the music clock as live mode's hop buffer is.

use crate::clock::MusicClock;
use crate::playback::{Target, Targets};
use crate::robot::Robot;
use crossbeam_channel::{Receiver, TryRecvError};

/// Clicks the swing's period is measured over, at most.
const PERIOD_CLICKS: usize = 8;

/// Clicks heard before the swing starts.
const START_CLICKS: usize = 3;

/// The swing as targets: joint `joint` at `rest ± amplitude`, turning on each click.
#[derive(Debug)]
pub struct ClickProbe {
    joints: Vec<String>,
    rest: Vec<f32>,
    joint: usize,
    amplitude: f32,
    music: MusicClock,
    clicks: Receiver<f64>,
    /// The last [`PERIOD_CLICKS`] clicks heard, a ring, music seconds.
    recent: [f64; PERIOD_CLICKS],
    heard: usize,
    ended: bool,
    music_at_dance_start: Option<f64>,
}

impl ClickProbe {
    /// The swing of `robot`'s joint `joint` by `amplitude` radians each way (kept inside
    /// its limits), the other joints at rest, turning on each click time that arrives on
    /// `clicks` (music seconds on `music`; the sender dropped when the clicks end).
    pub fn new(
        robot: &Robot,
        joint: usize,
        amplitude: f32,
        music: MusicClock,
        clicks: Receiver<f64>,
    ) -> Self {
        let rest: Vec<f32> = robot.joints.iter().map(|j| j.rest.to_radians().0).collect();
        let (min, max) = robot.joints[joint].limits_radians();
        let room = (rest[joint] - min).min(max - rest[joint]).max(0.0);
        ClickProbe {
            joints: robot.joints.iter().map(|j| j.name.clone()).collect(),
            rest,
            joint,
            amplitude: amplitude.min(0.8 * room),
            music,
            clicks,
            recent: [0.0; PERIOD_CLICKS],
            heard: 0,
            ended: false,
            music_at_dance_start: None,
        }
    }

    /// Music time at the dance's first tick, seconds.
    pub fn music_at_dance_start_s(&self) -> Option<f64> {
        self.music_at_dance_start
    }

    /// The swing's amplitude, radians (the one asked for, or less to stay in the limits).
    pub fn amplitude(&self) -> f32 {
        self.amplitude
    }

    /// The last click heard and the period of the last few, seconds.
    fn grid(&self) -> Option<(f64, f64)> {
        if self.heard < START_CLICKS {
            return None;
        }
        let n = self.heard.min(PERIOD_CLICKS);
        let last = self.recent[(self.heard - 1) % PERIOD_CLICKS];
        let first = self.recent[(self.heard - n) % PERIOD_CLICKS];
        Some((last, (last - first) / (n - 1) as f64))
    }
}

impl Targets for ClickProbe {
    fn joints(&self) -> &[String] {
        &self.joints
    }

    fn first(&mut self, out: &mut [f32]) -> bool {
        out.copy_from_slice(&self.rest);
        true
    }

    fn at(&mut self, t: f64, out: &mut [f32]) -> Target {
        let music = &self.music;
        let offset = *self
            .music_at_dance_start
            .get_or_insert_with(|| music.now_s() - t);
        let now = t + offset;
        loop {
            match self.clicks.try_recv() {
                Ok(click) => {
                    self.recent[self.heard % PERIOD_CLICKS] = click;
                    self.heard += 1;
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.ended = true;
                    break;
                }
            }
        }
        out.copy_from_slice(&self.rest);
        let Some((last, period)) = self.grid() else {
            return if self.ended {
                Target::Ended
            } else {
                Target::Ready
            };
        };
        if self.ended && now > last + 2.0 * period {
            return Target::Ended;
        }
        // +1 at even clicks, -1 at odd ones, a cosine between: turning points on the clicks.
        let sign = if self.heard % 2 == 1 { 1.0 } else { -1.0 };
        let phase = std::f64::consts::PI * (now - last) / period;
        out[self.joint] += self.amplitude * (sign * phase.cos()) as f32;
        Target::Ready
    }
}
