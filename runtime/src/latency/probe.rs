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

/// Music seconds to wait for the first clicks before giving up.
const NO_CLICKS_S: f64 = 30.0;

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
            let waited_too_long = now > NO_CLICKS_S;
            return if self.ended || waited_too_long {
                Target::Ended
            } else {
                Target::Ready
            };
        };
        // The clicks stopped: the source ended, or a microphone hears no more of them.
        let gone = if self.ended { 2.0 } else { 4.0 };
        if now > last + gone * period {
            return Target::Ended;
        }
        // +1 at even clicks, -1 at odd ones, a cosine between: turning points on the clicks.
        let sign = if self.heard % 2 == 1 { 1.0 } else { -1.0 };
        let phase = std::f64::consts::PI * (now - last) / period;
        out[self.joint] += self.amplitude * (sign * phase.cos()) as f32;
        Target::Ready
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::ManualClock;
    use std::sync::Arc;

    fn probe() -> (ClickProbe, crossbeam_channel::Sender<f64>) {
        let robot = crate::robot::load("op3").expect("op3");
        let joint = robot
            .joints
            .iter()
            .position(|j| j.name == "head_pan")
            .expect("head");
        let (tx, rx) = crossbeam_channel::bounded(64);
        let music = MusicClock::start(Arc::new(ManualClock::new()));
        (ClickProbe::new(&robot, joint, 0.1, music, rx), tx)
    }

    #[test]
    fn turns_on_every_click_and_stops_when_they_do() {
        let (mut p, tx) = probe();
        let joint = p.joint;
        let rest = p.rest[joint];
        let mut out = vec![0.0; p.joints.len()];
        // The first tick anchors the dance to the music clock, still at 0.
        assert_eq!(p.at(0.0, &mut out), Target::Ready);
        for k in 0..4 {
            tx.send(1.0 + 0.6 * f64::from(k)).expect("send");
        }
        // Four clicks heard, the last at 2.8 s (the fourth: -A there): +A at 3.4 s.
        assert_eq!(p.at(3.4, &mut out), Target::Ready);
        assert!(
            (out[joint] - (rest + 0.1)).abs() < 1e-4,
            "{}",
            out[joint] - rest
        );
        assert_eq!(p.at(3.1, &mut out), Target::Ready);
        assert!(
            (out[joint] - rest).abs() < 1e-4,
            "half way: {}",
            out[joint] - rest
        );
        // No click for four periods: done.
        assert_eq!(p.at(2.8 + 4.0 * 0.6 + 0.01, &mut out), Target::Ended);
    }

    #[test]
    fn gives_up_when_no_clicks_come() {
        let (mut p, _tx) = probe();
        let mut out = vec![0.0; p.joints.len()];
        assert_eq!(p.at(0.0, &mut out), Target::Ready);
        assert_eq!(p.at(5.0, &mut out), Target::Ready);
        assert_eq!(p.at(NO_CLICKS_S + 0.1, &mut out), Target::Ended);
    }
}
