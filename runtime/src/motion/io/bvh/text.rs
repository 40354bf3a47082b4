//! BVH text: the HIERARCHY (joints, offsets, channels) and the MOTION values, any
//! skeleton. Every error names the line.

use std::path::Path;

use glam::Vec3;

use crate::motion::io::error::MotionError;
use crate::motion::pose::Fps;
use crate::motion::rotation::Axis;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Channel {
    Position(Axis),
    Rotation(Axis),
}

#[derive(Debug)]
pub(super) struct BvhJoint {
    pub name: String,
    pub line: usize,
    pub parent: Option<usize>,
    pub offset: Vec3,
    pub channels: Vec<Channel>,
}

struct Tokens<'a> {
    words: Vec<(usize, &'a str)>,
    at: usize,
    path: &'a Path,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str, path: &'a Path) -> Self {
        let words = text
            .lines()
            .enumerate()
            .flat_map(|(i, l)| l.split_whitespace().map(move |w| (i + 1, w)))
            .collect();
        Self { words, at: 0, path }
    }

    fn line(&self) -> usize {
        self.words
            .get(self.at.min(self.words.len().saturating_sub(1)))
            .map_or(0, |w| w.0)
    }

    fn err(&self, reason: impl Into<String>) -> MotionError {
        MotionError::Bvh {
            path: self.path.into(),
            line: self.line(),
            reason: reason.into(),
        }
    }

    fn next(&mut self, what: &str) -> Result<&'a str, MotionError> {
        let w = self
            .words
            .get(self.at)
            .ok_or_else(|| self.err(format!("file ends where {what} should be")))?
            .1;
        self.at += 1;
        Ok(w)
    }

    fn expect(&mut self, word: &str) -> Result<(), MotionError> {
        let w = self.next(word)?;
        if w.eq_ignore_ascii_case(word) {
            Ok(())
        } else {
            self.at -= 1;
            Err(self.err(format!("expected '{word}', found '{w}'")))
        }
    }

    fn number(&mut self, what: &str) -> Result<f32, MotionError> {
        let w = self.next(what)?;
        w.parse().map_err(|_| {
            self.at -= 1;
            self.err(format!("{what}: '{w}' is not a number"))
        })
    }

    fn number_f64(&mut self, what: &str) -> Result<f64, MotionError> {
        let w = self.next(what)?;
        w.parse().map_err(|_| {
            self.at -= 1;
            self.err(format!("{what}: '{w}' is not a number"))
        })
    }

    fn peek(&self) -> Option<&'a str> {
        self.words.get(self.at).map(|w| w.1)
    }
}

fn parse_joint(
    t: &mut Tokens<'_>,
    parent: Option<usize>,
    joints: &mut Vec<BvhJoint>,
    depth: usize,
) -> Result<(), MotionError> {
    if depth > 64 {
        return Err(t.err("hierarchy nested deeper than 64"));
    }
    let line = t.line();
    let name = t.next("a joint name")?.to_string();
    t.expect("{")?;
    t.expect("OFFSET")?;
    let offset = Vec3::new(
        t.number("OFFSET x")?,
        t.number("OFFSET y")?,
        t.number("OFFSET z")?,
    );
    t.expect("CHANNELS")?;
    let n = t.number("channel count")?;
    if !(0.0..=6.0).contains(&n) || n.fract() != 0.0 {
        return Err(t.err(format!("joint '{name}': {n} channels (0 to 6 expected)")));
    }
    let mut channels = Vec::new();
    for _ in 0..n as usize {
        let c = t.next("a channel name")?;
        let axis = match c.as_bytes().first().map(u8::to_ascii_lowercase) {
            Some(b'x') => Axis::X,
            Some(b'y') => Axis::Y,
            Some(b'z') => Axis::Z,
            _ => return Err(t.err(format!("unknown channel '{c}'"))),
        };
        let lower = c.to_ascii_lowercase();
        channels.push(match &lower[1..] {
            "position" => Channel::Position(axis),
            "rotation" => Channel::Rotation(axis),
            _ => return Err(t.err(format!("unknown channel '{c}'"))),
        });
    }
    let me = joints.len();
    joints.push(BvhJoint {
        name,
        line,
        parent,
        offset,
        channels,
    });
    loop {
        match t.next("JOINT, End Site or '}'")? {
            w if w.eq_ignore_ascii_case("JOINT") => parse_joint(t, Some(me), joints, depth + 1)?,
            w if w.eq_ignore_ascii_case("End") => {
                t.expect("Site")?;
                t.expect("{")?;
                t.expect("OFFSET")?;
                for a in ["x", "y", "z"] {
                    t.number(&format!("End Site OFFSET {a}"))?;
                }
                t.expect("}")?;
            }
            "}" => return Ok(()),
            w => {
                t.at -= 1;
                return Err(t.err(format!("expected JOINT, End Site or '}}', found '{w}'")));
            }
        }
    }
}

/// A parsed BVH file: its joints and its frames' raw channel values.
pub(super) struct BvhText {
    /// Joints in file order, parents first.
    pub joints: Vec<BvhJoint>,
    /// The frame rate from `Frame Time`.
    pub fps: Fps,
    /// Channel values, `per_frame` a frame, in the hierarchy's order.
    pub values: Vec<f32>,
    /// Values a frame.
    pub per_frame: usize,
    /// Whether each frame holds a non-finite or absurd value.
    pub bad: Vec<bool>,
}

/// Parse a BVH file's text.
pub(super) fn parse_text(text: &str, path: &Path) -> Result<BvhText, MotionError> {
    let mut t = Tokens::new(text, path);
    t.expect("HIERARCHY")?;
    t.expect("ROOT")?;
    let mut joints = Vec::new();
    parse_joint(&mut t, None, &mut joints, 0)?;
    if let Some(w) = t.peek().filter(|w| w.eq_ignore_ascii_case("ROOT")) {
        return Err(t.err(format!("a second {w}: pamd reads one skeleton a file")));
    }
    t.expect("MOTION")?;
    t.expect("Frames:")?;
    let frames = t.number("the frame count")?;
    if frames < 0.0 || frames.fract() != 0.0 {
        return Err(t.err(format!("frame count {frames} is not a whole number")));
    }
    let frames = frames as usize;
    t.expect("Frame")?;
    t.expect("Time:")?;
    let frame_time = t.number_f64("the frame time")?;
    let fps = Fps::new(1.0 / frame_time).map_err(|_| {
        t.err(format!(
            "Frame Time {frame_time} s is outside the {}-{} s pamd plays",
            1.0 / Fps::MAX.get(),
            1.0 / Fps::MIN.get()
        ))
    })?;
    let per_frame: usize = joints.iter().map(|j| j.channels.len()).sum();
    if per_frame == 0 {
        return Err(t.err("the hierarchy declares no channels"));
    }
    // The declared count is not trusted for allocation: at most what the values can fill.
    let values_left = t.words.len() - t.at;
    let room = frames.min(values_left / per_frame + 1);
    let mut values = Vec::with_capacity(room * per_frame);
    let mut bad = Vec::with_capacity(room);
    for f in 0..frames {
        let mut finite = true;
        for _ in 0..per_frame {
            let v = t.number(&format!("frame {f} of {per_frame} values"))?;
            finite &= crate::motion::io::limits::usable(v);
            values.push(v);
        }
        bad.push(!finite);
    }
    if let Some(w) = t.peek() {
        return Err(t.err(format!(
            "values past the {frames} frames the header declares (found '{w}')"
        )));
    }
    Ok(BvhText {
        joints,
        fps,
        values,
        per_frame,
        bad,
    })
}
