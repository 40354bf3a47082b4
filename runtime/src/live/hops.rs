//! The output loop's side of live mode: retargeted frames arrive in hops from the generation
//! thread and are looked up by time without blocking, allocating or freeing.

use super::idle::{Blend, IdleCycle};
use super::presence::Transition;
use super::stages::LiveError;
use crate::clock::MusicClock;
use crate::playback::{Target, Targets};
use crossbeam_channel::{Receiver, Sender, TryRecvError};

/// A run of retargeted frames: servo angles, radians, frame after frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Hop {
    /// Index of the first frame (30 fps, counted from the music's start).
    pub start_frame: usize,
    /// Frames × joints angles, row-major.
    pub angles: Vec<f32>,
}

/// What the generation thread sends.
#[derive(Debug)]
pub enum HopMessage {
    /// More frames.
    Hop(Hop),
    /// No more frames: the music ended (`Ok`), or live mode failed.
    Done(Result<(), LiveError>),
}

/// How many hops the output side holds at once (the current, the next, spares).
pub const HOP_SLOTS: usize = 4;

/// Frames served to the output loop by music time; implements [`Targets`].
///
/// The loop's dance time starts after its soft start, while the music has been playing
/// since music time 0: the first call anchors one to the other, so frame `i` is played
/// `i / fps` seconds (plus the delay) after the music began, however long the soft start.
#[derive(Debug)]
pub struct HopBuffer {
    joints: Vec<String>,
    fps: f64,
    delay_frames: f64,
    music: MusicClock,
    /// Music time at dance time 0, seconds; set by the first call.
    music_at_dance_start: Option<f64>,
    served_any: bool,
    held_after_first: u64,
    incoming: Receiver<HopMessage>,
    recycle: Sender<Vec<f32>>,
    slots: [Option<Hop>; HOP_SLOTS],
    done: Option<Result<(), LiveError>>,
    end_frame: usize,
    presence: Option<PresenceSide>,
}

/// The idle sway the dance is blended with while there is no music ([`super::idle`]).
#[derive(Debug)]
struct PresenceSide {
    idle: IdleCycle,
    changes: Receiver<Transition>,
    /// The next change, once received, until the frames played reach it.
    next: Option<Transition>,
    dancing: bool,
    blend: Blend,
    last_t: Option<f64>,
    /// The idle angles of the current tick.
    scratch: Vec<f32>,
}

impl HopBuffer {
    /// A buffer for `joints` at `fps` that plays `delay_s` behind the music that began at
    /// music time 0 on `music`; spent frame storage goes back through `recycle`.
    pub fn new(
        joints: Vec<String>,
        fps: f64,
        delay_s: f64,
        music: MusicClock,
        incoming: Receiver<HopMessage>,
        recycle: Sender<Vec<f32>>,
    ) -> Self {
        HopBuffer {
            joints,
            fps,
            delay_frames: delay_s * fps,
            music,
            music_at_dance_start: None,
            served_any: false,
            held_after_first: 0,
            incoming,
            recycle,
            slots: [const { None }; HOP_SLOTS],
            done: None,
            end_frame: 0,
            presence: None,
        }
    }

    /// Blend the dance with `idle` as the presence `changes` say ([`super::presence`]): the
    /// robot sways while there is no music (and before the first hop, which without this
    /// holds the robot still), and the dance eases in over [`super::idle::BLEND_S`] from
    /// the frame the music is heard again.
    pub fn with_presence(mut self, idle: IdleCycle, changes: Receiver<Transition>) -> Self {
        self.presence = Some(PresenceSide {
            idle,
            changes,
            next: None,
            dancing: false,
            blend: Blend::idle(),
            last_t: None,
            scratch: vec![0.0; self.joints.len()],
        });
        self
    }

    /// Whether only the idle sway is playing.
    pub fn is_idle(&self) -> bool {
        self.presence.as_ref().is_some_and(|p| p.blend.is_idle())
    }

    /// Music time at which the dance began (after the loop's soft start), seconds.
    pub fn music_at_dance_start_s(&self) -> Option<f64> {
        self.music_at_dance_start
    }

    /// Song time of the frame the dance's first tick played, seconds: the music time then,
    /// less the delay. Tick time t plays the frame at this plus t.
    pub fn frame_time_at_dance_start_s(&self) -> Option<f64> {
        self.music_at_dance_start
            .map(|m| m - self.delay_frames / self.fps)
    }

    /// Ticks the loop held because a frame was late, after the first frame was served
    /// (the wait for the first window is expected and not counted).
    pub fn held_after_first(&self) -> u64 {
        self.held_after_first
    }

    /// Why generation stopped early, once it has.
    pub fn failure(&self) -> Option<&LiveError> {
        self.done.as_ref().and_then(|d| d.as_ref().err())
    }

    fn frames_in(&self, hop: &Hop) -> usize {
        hop.angles.len() / self.joints.len().max(1)
    }

    fn take_incoming(&mut self, now_frame: usize) {
        loop {
            match self.incoming.try_recv() {
                Ok(HopMessage::Hop(hop)) => {
                    self.end_frame = self.end_frame.max(hop.start_frame + self.frames_in(&hop));
                    // A free slot, or the oldest one that ended before now.
                    let slot = self.slots.iter().position(Option::is_none).or_else(|| {
                        (0..HOP_SLOTS)
                            .min_by_key(|&i| self.slots[i].as_ref().map_or(0, |h| h.start_frame))
                    });
                    // The recycle channel has room for every buffer in flight, so this never drops.
                    if let Some(i) = slot
                        && let Some(old) = self.slots[i].replace(hop)
                    {
                        let _ = self.recycle.try_send(old.angles);
                    }
                }
                Ok(HopMessage::Done(why)) => self.done = Some(why),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    if self.done.is_none() {
                        self.done = Some(Err(LiveError::GenerationStopped));
                    }
                    break;
                }
            }
        }
        // Give spent hops back.
        for slot in &mut self.slots {
            let spent = slot.as_ref().is_some_and(|h| {
                h.start_frame + h.angles.len() / self.joints.len().max(1) + 1 < now_frame
            });
            if spent && let Some(old) = slot.take() {
                let _ = self.recycle.try_send(old.angles);
            }
        }
    }

    fn frame(&self, i: usize) -> Option<&[f32]> {
        let n = self.joints.len();
        self.slots.iter().flatten().find_map(|h| {
            let len = h.angles.len() / n.max(1);
            (i >= h.start_frame && i < h.start_frame + len)
                .then(|| &h.angles[(i - h.start_frame) * n..(i - h.start_frame + 1) * n])
        })
    }
}

impl Targets for HopBuffer {
    fn joints(&self) -> &[String] {
        &self.joints
    }

    fn first(&mut self, out: &mut [f32]) -> bool {
        match &self.presence {
            Some(p) => {
                p.idle.at(0.0, out);
                true
            }
            None => false,
        }
    }

    fn at(&mut self, t: f64, out: &mut [f32]) -> Target {
        let music = &self.music;
        let offset = *self
            .music_at_dance_start
            .get_or_insert_with(|| music.now_s() - t);
        let x = (t + offset) * self.fps - self.delay_frames;
        let i = x.max(0.0).floor() as usize;
        self.take_incoming(i);
        if self.done.is_some() && i + 1 >= self.end_frame {
            return Target::Ended;
        }
        let served = x >= 0.0 && self.interpolate(i, (x - i as f64) as f32, out);
        let mut presence = self.presence.take();
        let target = match &mut presence {
            Some(p) if served => {
                p.update(t, x, true);
                p.idle.at(x, &mut p.scratch);
                p.blend.mix(&p.scratch, out);
                Target::Ready
            }
            Some(p) if p.blend.is_idle() => {
                p.update(t, x, false);
                p.idle.at(x, out);
                Target::Ready
            }
            _ if served => Target::Ready,
            p => {
                // Held: the blend waits with the robot.
                if let Some(p) = p {
                    p.last_t = Some(t);
                }
                self.held_after_first += u64::from(self.served_any);
                Target::Late
            }
        };
        self.served_any |= served;
        self.presence = presence;
        target
    }
}

impl HopBuffer {
    /// Frame `i` and the next, `w` of the way between them, into `out`; false when frame
    /// `i` has not come.
    fn interpolate(&self, i: usize, w: f32, out: &mut [f32]) -> bool {
        let Some(a) = self.frame(i) else {
            return false;
        };
        match self.frame(i + 1) {
            Some(b) => {
                for ((o, a), b) in out.iter_mut().zip(a).zip(b) {
                    *o = a + w * (b - a);
                }
            }
            None => out.copy_from_slice(a),
        }
        true
    }
}

impl PresenceSide {
    /// Takes the changes the frames played have reached (frame time `x`) and moves the
    /// blend over the time since the last tick toward the dance, if there is music and a
    /// dance frame to show.
    fn update(&mut self, t: f64, x: f64, has_dance: bool) {
        loop {
            if self.next.is_none() {
                self.next = self.changes.try_recv().ok();
            }
            match self.next {
                Some(change) if change.frame as f64 <= x => {
                    self.dancing = change.to.is_music();
                    self.next = None;
                }
                _ => break,
            }
        }
        let dt = self.last_t.map_or(0.0, |last| t - last);
        self.last_t = Some(t);
        self.blend.advance(dt, self.dancing && has_dance);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::{ManualClock, SystemClock};
    use crate::live::idle::BLEND_S;
    use crossbeam_channel::bounded;
    use std::sync::Arc;

    #[test]
    fn serves_frames_across_hops_and_says_when_late_or_done() {
        let (tx, rx) = bounded(8);
        let (back, spent) = bounded(8);
        let music = MusicClock::start(Arc::new(SystemClock::new()));
        let mut buf = HopBuffer::new(vec!["a".into()], 10.0, 0.0, music, rx, back);
        let mut out = [0.0f32];
        assert_eq!(buf.at(0.0, &mut out), Target::Late);
        // The music began just before the dance: frames are values 0, 1, 2, ... so what is
        // served is the music time in frames.
        let offset = buf.music_at_dance_start_s().expect("anchored") as f32;
        assert!((0.0..0.05).contains(&offset), "{offset}");
        tx.send(HopMessage::Hop(Hop {
            start_frame: 0,
            angles: vec![0.0, 1.0, 2.0],
        }))
        .unwrap();
        tx.send(HopMessage::Hop(Hop {
            start_frame: 3,
            angles: vec![3.0, 4.0],
        }))
        .unwrap();
        assert_eq!(buf.at(0.25, &mut out), Target::Ready);
        assert!(
            (out[0] - (2.5 + 10.0 * offset)).abs() < 1e-4,
            "interpolates across the hop boundary: {}",
            out[0]
        );
        assert_eq!(
            buf.at(0.9, &mut out),
            Target::Late,
            "frame 9 has not come yet"
        );
        tx.send(HopMessage::Done(Ok(()))).unwrap();
        assert_eq!(buf.at(0.9, &mut out), Target::Ended);
        assert!(
            spent.try_recv().is_ok(),
            "the spent hop came back for reuse"
        );
        assert_eq!(
            buf.held_after_first(),
            1,
            "the late frame 9, not the wait for frame 0"
        );
    }

    #[test]
    fn sways_idle_until_the_music_and_eases_between_dance_and_idle() {
        use crate::live::presence::Presence;
        let robot = crate::robot::load("op3").expect("op3");
        let joints: Vec<String> = robot.joints.iter().map(|j| j.name.clone()).collect();
        let n = joints.len();
        let idle = IdleCycle::new(&robot, crate::retarget::LegMode::Stance);
        let (tx, rx) = bounded(8);
        let (back, _spent) = bounded(8);
        let (changes_tx, changes) = bounded(8);
        let clock = ManualClock::new();
        let music = MusicClock::start(Arc::new(clock.clone()));
        let mut buf =
            HopBuffer::new(joints, 30.0, 0.0, music, rx, back).with_presence(idle.clone(), changes);
        let (mut out, mut want) = (vec![0.0f32; n], vec![0.0f32; n]);
        assert!(buf.first(&mut out));
        // Listening, no hop yet: the idle sway, served as a target.
        assert_eq!(buf.at(0.0, &mut out), Target::Ready);
        idle.at(0.0, &mut want);
        assert_eq!(out, want);
        // Dance frames 0.. hold 0.5 rad on every joint; music from frame 30 (1 s).
        tx.send(HopMessage::Hop(Hop {
            start_frame: 0,
            angles: vec![0.5; 300 * n],
        }))
        .unwrap();
        changes_tx
            .send(Transition {
                frame: 30,
                to: Presence::Music,
            })
            .unwrap();
        let weight = |buf: &mut HopBuffer, t: f64, out: &mut Vec<f32>, want: &mut Vec<f32>| {
            assert_eq!(buf.at(t, out), Target::Ready);
            idle.at(t * 30.0, want);
            let j = (0..n).max_by(|&a, &b| (0.5 - want[a]).abs().total_cmp(&(0.5 - want[b]).abs()));
            let j = j.unwrap();
            (out[j] - want[j]) / (0.5 - want[j])
        };
        let mut t = 0.0;
        while t < 0.985 {
            t += 0.01;
            assert!(
                weight(&mut buf, t, &mut out, &mut want).abs() < 1e-4,
                "idle at {t}"
            );
        }
        // Half way through the blend's second, and all dance after it.
        while t < 1.0 + BLEND_S / 2.0 - 1e-9 {
            t += 0.01;
            weight(&mut buf, t, &mut out, &mut want);
        }
        let half = weight(&mut buf, t, &mut out, &mut want);
        assert!((0.4..0.6).contains(&half), "{half}");
        while t < 2.5 {
            t += 0.01;
            weight(&mut buf, t, &mut out, &mut want);
        }
        assert!((weight(&mut buf, t, &mut out, &mut want) - 1.0).abs() < 1e-4);
        // Silence from frame 90 (3 s): back to idle within the blend's time.
        changes_tx
            .send(Transition {
                frame: 90,
                to: Presence::Silent,
            })
            .unwrap();
        while t < 3.0 + BLEND_S + 0.05 {
            t += 0.01;
            weight(&mut buf, t, &mut out, &mut want);
        }
        assert!(buf.is_idle());
        assert!(weight(&mut buf, t, &mut out, &mut want).abs() < 1e-4);
    }

    #[test]
    fn plays_frames_on_the_music_clock_however_late_the_dance_starts() {
        let (tx, rx) = bounded(8);
        let (back, _spent) = bounded(8);
        // The music began 2 s ago.
        let clock = ManualClock::new();
        let music = MusicClock::start(Arc::new(clock.clone()));
        clock.advance(std::time::Duration::from_secs(2));
        let mut buf = HopBuffer::new(vec!["a".into()], 10.0, 0.5, music, rx, back);
        tx.send(HopMessage::Hop(Hop {
            start_frame: 0,
            angles: (0..40).map(|i| i as f32).collect(),
        }))
        .unwrap();
        let mut out = [0.0f32];
        // The dance starts 2 s into the music, 0.5 s behind it: frame 15, not frame 0.
        assert_eq!(buf.at(0.0, &mut out), Target::Ready);
        let offset = buf.music_at_dance_start_s().expect("anchored");
        assert!((2.0..2.05).contains(&offset), "{offset}");
        let frame_time = buf.frame_time_at_dance_start_s().expect("anchored");
        assert!((frame_time - (offset - 0.5)).abs() < 1e-12, "{frame_time}");
        let expected = ((offset - 0.5) * 10.0) as f32;
        assert!((out[0] - expected).abs() < 1e-4, "{} vs {expected}", out[0]);
        assert_eq!(buf.at(1.0, &mut out), Target::Ready);
        assert!((out[0] - (expected + 10.0)).abs() < 1e-4, "{}", out[0]);
    }
}
