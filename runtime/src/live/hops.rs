//! The output loop's side of live mode: retargeted frames arrive in hops from the generation
//! thread and are looked up by time without blocking, allocating or freeing.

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
#[derive(Debug, Clone, PartialEq)]
pub enum HopMessage {
    /// More frames.
    Hop(Hop),
    /// No more frames: the music ended (or generation stopped; the reason).
    Done(Option<String>),
}

/// How many hops the output side holds at once (the current, the next, spares).
pub const HOP_SLOTS: usize = 4;

/// Frames served to the output loop by time; implements [`Targets`].
#[derive(Debug)]
pub struct HopBuffer {
    joints: Vec<String>,
    fps: f64,
    delay_frames: f64,
    incoming: Receiver<HopMessage>,
    recycle: Sender<Vec<f32>>,
    slots: [Option<Hop>; HOP_SLOTS],
    done: Option<Option<String>>,
    end_frame: usize,
}

impl HopBuffer {
    /// A buffer for `joints` at `fps` that plays `delay_s` behind the music; spent frame
    /// storage goes back through `recycle`.
    pub fn new(
        joints: Vec<String>,
        fps: f64,
        delay_s: f64,
        incoming: Receiver<HopMessage>,
        recycle: Sender<Vec<f32>>,
    ) -> Self {
        HopBuffer {
            joints,
            fps,
            delay_frames: delay_s * fps,
            incoming,
            recycle,
            slots: [const { None }; HOP_SLOTS],
            done: None,
            end_frame: 0,
        }
    }

    /// Why generation stopped early, once it has.
    pub fn failure(&self) -> Option<&str> {
        self.done.as_ref().and_then(|d| d.as_deref())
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
                        self.done = Some(Some("the generation thread stopped".into()));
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

    fn first(&mut self, _out: &mut [f32]) -> bool {
        false
    }

    fn at(&mut self, t: f64, out: &mut [f32]) -> Target {
        let x = t * self.fps - self.delay_frames;
        let i = x.max(0.0).floor() as usize;
        self.take_incoming(i);
        if self.done.is_some() && i + 1 >= self.end_frame {
            return Target::Ended;
        }
        if x < 0.0 {
            return Target::Late;
        }
        let (Some(a), b) = (self.frame(i), self.frame(i + 1)) else {
            return Target::Late;
        };
        let w = (x - i as f64) as f32;
        match b {
            Some(b) => {
                for ((o, a), b) in out.iter_mut().zip(a).zip(b) {
                    *o = a + w * (b - a);
                }
            }
            None => out.copy_from_slice(a),
        }
        Target::Ready
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crossbeam_channel::bounded;

    #[test]
    fn serves_frames_across_hops_and_says_when_late_or_done() {
        let (tx, rx) = bounded(8);
        let (back, spent) = bounded(8);
        let mut buf = HopBuffer::new(vec!["a".into()], 10.0, 0.0, rx, back);
        let mut out = [0.0f32];
        assert_eq!(buf.at(0.0, &mut out), Target::Late);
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
            (out[0] - 2.5).abs() < 1e-6,
            "interpolates across the hop boundary: {}",
            out[0]
        );
        assert_eq!(
            buf.at(0.9, &mut out),
            Target::Late,
            "frame 9 has not come yet"
        );
        tx.send(HopMessage::Done(None)).unwrap();
        assert_eq!(buf.at(0.9, &mut out), Target::Ended);
        assert!(
            spent.try_recv().is_ok(),
            "the spent hop came back for reuse"
        );
    }
}
