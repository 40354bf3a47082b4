//! Simulated servos that speak the real protocols byte for byte.
//!
//! [`SimBus`] is the wire: instruction bytes in, status packets out, each stamped with the
//! time its last byte reaches the host (return delay and, with pacing, wire time at the
//! baud rate). [`SimTransport`] plugs it into a [`crate::bus::ProtocolBus`] in-process on a
//! virtual clock; [`pty`] serves it on a pseudo-terminal for external clients.

mod faults;
mod protocol1;
mod protocol2;
pub mod pty;
mod servo;
mod transport;

pub use faults::Faults;
pub use servo::{SimServo, WriteRefusal, WriteResult};
pub use transport::SimTransport;

use crate::bus::transport::wire_time;
use crate::bus::wire::WireDecoder;
use bridge::control_table::ServoModel;
use bridge::{Protocol, ServoId, Ticks, dxl1, dxl2};
use faults::{ReplyFate, Rng};
use std::time::Duration;

/// One goal a simulated servo received.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GoalRecord {
    /// Bus time the instruction completed.
    pub time: Duration,
    /// The servo.
    pub id: ServoId,
    /// The goal it was sent.
    pub goal: Ticks,
    /// False if the servo refused it (outside its limits).
    pub accepted: bool,
}

/// A status packet on its way back to the host.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// Bus time its last byte reaches the host.
    pub ready_at: Duration,
    /// The packet.
    pub bytes: Vec<u8>,
}

/// A set of simulated servos sharing one half-duplex bus.
#[derive(Debug, Clone)]
pub struct SimBus {
    protocol: Protocol,
    baud: u32,
    pacing: bool,
    servos: Vec<SimServo>,
    decoder: WireDecoder,
    rng: Rng,
    goals: Vec<GoalRecord>,
    /// Whether goals are logged into `goals`.
    log_goals: bool,
    /// Time the bus is busy with replies until.
    busy_until: Duration,
}

impl SimBus {
    /// An empty bus. With `pacing`, packets take their wire time at `baud`.
    pub fn new(protocol: Protocol, baud: u32, pacing: bool) -> Self {
        SimBus {
            protocol,
            baud,
            pacing,
            servos: Vec::new(),
            decoder: WireDecoder::new(protocol),
            rng: Rng::new(0x5eed),
            goals: Vec::new(),
            log_goals: true,
            busy_until: Duration::ZERO,
        }
    }

    /// Whether every goal received is logged for [`Self::goals`] (the default, for tests and
    /// `sim-bus --record`). A bus that plays for hours turns it off: the log grows by 20
    /// servos × 100 Hz × 24 bytes, about 3 MB a minute.
    pub fn set_goal_log(&mut self, log: bool) {
        self.log_goals = log;
        if !log {
            self.goals = Vec::new();
        }
    }

    /// Whether packets take their wire time (off: answers as fast as possible).
    pub fn set_pacing(&mut self, pacing: bool) {
        self.pacing = pacing;
    }

    /// Add a servo at factory settings. Fails if the model speaks another protocol or the id is taken.
    pub fn add(
        &mut self,
        id: ServoId,
        model: &'static ServoModel,
    ) -> Result<&mut SimServo, String> {
        if model.protocol != self.protocol {
            return Err(format!(
                "{} speaks {}, the bus speaks {}",
                model.name, model.protocol, self.protocol
            ));
        }
        if id.0 > ServoId::MAX {
            return Err(format!(
                "id {id} is above the largest servo id {}",
                ServoId::MAX
            ));
        }
        if self.servos.iter().any(|s| s.id() == id) {
            return Err(format!("id {id} is already on the bus"));
        }
        self.servos.push(SimServo::new(id, model));
        self.servos.sort_by_key(|s| s.id());
        Ok(self.servo_mut(id).expect("just added"))
    }

    /// The protocol.
    pub fn protocol(&self) -> Protocol {
        self.protocol
    }

    /// The baud rate.
    pub fn baud(&self) -> u32 {
        self.baud
    }

    /// Seed the fault generator.
    pub fn seed(&mut self, seed: u64) {
        self.rng = Rng::new(seed);
    }

    /// The servos, by id.
    pub fn servos(&self) -> &[SimServo] {
        &self.servos
    }

    /// One servo.
    pub fn servo(&self, id: ServoId) -> Option<&SimServo> {
        self.servos.iter().find(|s| s.id() == id)
    }

    /// One servo, to change its state or faults.
    pub fn servo_mut(&mut self, id: ServoId) -> Option<&mut SimServo> {
        self.servos.iter_mut().find(|s| s.id() == id)
    }

    /// Every goal received so far.
    pub fn goals(&self) -> &[GoalRecord] {
        &self.goals
    }

    /// Take the goals received so far.
    pub fn take_goals(&mut self) -> Vec<GoalRecord> {
        std::mem::take(&mut self.goals)
    }

    /// Advance every motor to `now`.
    pub fn step(&mut self, now: Duration) {
        for s in &mut self.servos {
            s.step(now);
        }
    }

    fn wire(&self, bytes: usize) -> Duration {
        if self.pacing {
            wire_time(bytes, self.baud)
        } else {
            Duration::ZERO
        }
    }

    /// Bytes from the host that finished arriving at `arrival`; returns the replies they cause.
    pub fn receive(&mut self, bytes: &[u8], arrival: Duration) -> Vec<Reply> {
        let mut replies = Vec::new();
        let mut offset = 0;
        while offset < bytes.len() {
            offset += self.decoder.push(&bytes[offset..]);
            self.drain_frames(arrival, &mut replies);
        }
        replies
    }

    fn drain_frames(&mut self, arrival: Duration, replies: &mut Vec<Reply>) {
        let mut frame_buf = Vec::new();
        loop {
            // Copy the frame out so the decoder's borrow ends before dispatch.
            let (id, code) = match self.decoder.next_frame() {
                None => return,
                Some(Err(_)) => continue,
                Some(Ok(f)) => {
                    frame_buf.clear();
                    frame_buf.extend_from_slice(f.params);
                    (f.id, f.code)
                }
            };
            let len = frame_buf.len()
                + match self.protocol {
                    Protocol::Dxl2 => dxl2::frame::OVERHEAD,
                    _ => dxl1::OVERHEAD,
                };
            let now = arrival.max(self.busy_until) + self.wire(len);
            self.step(now);
            let mut out = Outbox::new(now);
            match self.protocol {
                Protocol::Dxl2 => protocol2::dispatch(self, id, code, &frame_buf, now, &mut out),
                _ => protocol1::dispatch(self, id, code, &frame_buf, now, &mut out),
            }
            self.schedule(out, replies);
        }
    }

    /// Turn queued packets into timed replies, applying each servo's faults.
    fn schedule(&mut self, out: Outbox, replies: &mut Vec<Reply>) {
        let mut t = out.now;
        for (id, mut bytes) in out.packets {
            let Some(idx) = self.servos.iter().position(|s| s.id() == id) else {
                continue;
            };
            let servo = &mut self.servos[idx];
            let fate = servo.faults.fate(&mut self.rng);
            let delay = servo.return_delay() + servo.faults.delay;
            let start = t.max(out.now + delay);
            let end = start
                + if self.pacing {
                    wire_time(bytes.len(), self.baud)
                } else {
                    Duration::ZERO
                };
            t = end;
            match fate {
                ReplyFate::Drop => continue,
                ReplyFate::Corrupt => {
                    if let Some(last) = bytes.last_mut() {
                        *last ^= 0x5A;
                    }
                }
                ReplyFate::Send => {}
            }
            replies.push(Reply {
                ready_at: end,
                bytes,
            });
        }
        self.busy_until = t;
    }

    /// Apply a write to servo `idx` at `now`, logging any goal it carries.
    fn write_servo(&mut self, idx: usize, address: u16, data: &[u8], now: Duration) -> WriteResult {
        let result = self.servos[idx].write(address, data);
        self.record(now, idx, &result);
        result
    }

    /// Apply servo `idx`'s held REG_WRITE at `now`; `None` if it holds none.
    fn action_servo(&mut self, idx: usize, now: Duration) -> Option<WriteResult> {
        let result = self.servos[idx].action()?;
        self.record(now, idx, &result);
        Some(result)
    }

    fn record(&mut self, now: Duration, idx: usize, result: &WriteResult) {
        if !self.log_goals {
            return;
        }
        if let Some(goal) = result.goal {
            self.goals.push(GoalRecord {
                time: now,
                id: self.servos[idx].id(),
                goal,
                accepted: result.refused.is_none(),
            });
        }
    }

    /// Indices of servos an instruction to `id` reaches (every servo for broadcast), skipping vanished ones.
    fn targets(&self, id: u8) -> Vec<usize> {
        self.servos
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.faults.vanished && (id == ServoId::BROADCAST.0 || s.id().0 == id))
            .map(|(i, _)| i)
            .collect()
    }

    /// Index of the (present, not vanished) servo with `id`.
    fn find(&self, id: u8) -> Option<usize> {
        self.servos
            .iter()
            .position(|s| s.id().0 == id && !s.faults.vanished)
    }
}

/// Status packets one instruction produced, in bus order, with the servo that sends each.
#[derive(Debug)]
struct Outbox {
    now: Duration,
    packets: Vec<(ServoId, Vec<u8>)>,
}

impl Outbox {
    fn new(now: Duration) -> Self {
        Outbox {
            now,
            packets: Vec::new(),
        }
    }

    fn push(&mut self, from: ServoId, bytes: Vec<u8>) {
        self.packets.push((from, bytes));
    }
}
