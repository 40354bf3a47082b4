//! The host side of the firmware link: a [`ServoBus`] that sends timestamped keyframes to
//! the MCU (`firmware/`) instead of driving the servos itself. `--port link:DEVICE` picks it.
//!
//! [`LinkBus::connect`] says hello (versions must match), sends the robot's configuration
//! ([`LinkSetup`], made from a robot file by `crate::robot::Robot::link_setup`) and waits for it to be accepted. Then `write_goals` becomes one
//! keyframe stamped with the host clock, `set_torque` a torque message, and
//! `read_positions` answers from the newest telemetry. Register access is not carried.

pub mod error;
pub mod options;
pub mod port;

pub use error::LinkError;
pub use options::{LinkOptions, LinkSetup};
pub use port::{LinkPort, SerialLink};

use crate::bus::{BusError, Goal, PingInfo, Reading, ServoBus};
use bridge::control_table::ServoModel;
use bridge::link::{
    DeviceMessage, DeviceState, FrameDecoder, HostMessage, Keyframe, MAX_FRAME, RobotConfig,
    ServoFaultKind, Telemetry, VERSION,
};
use bridge::{Protocol, ServoId, Ticks};
use std::time::Duration;

/// The prefix of `--port` that selects the firmware link.
pub const PORT_PREFIX: &str = "link:";

/// The device path of a `link:DEVICE` port, or `None` for a direct serial port.
pub fn link_device(port: &str) -> Option<&str> {
    port.strip_prefix(PORT_PREFIX)
}

/// Newest telemetry and when it arrived (host time).
#[derive(Debug, Clone)]
struct Latest {
    at: Duration,
    telemetry: Telemetry,
}

/// A robot's servos behind the firmware, over port `P`.
#[derive(Debug)]
pub struct LinkBus<P> {
    port: P,
    protocol: Protocol,
    config: RobotConfig,
    ids: Vec<ServoId>,
    models: Vec<&'static ServoModel>,
    /// Last goal sent per servo, configuration order (keyframes carry every servo).
    goals: Vec<i32>,
    decoder: FrameDecoder,
    latest: Option<Latest>,
    options: LinkOptions,
    keyframes_sent: u64,
    /// Host time of the newest keyframe sent.
    last_keyframe: Option<Duration>,
}

impl<P: LinkPort> LinkBus<P> {
    /// Say hello, configure the firmware for `setup` and wait until it accepts.
    pub fn connect(port: P, setup: LinkSetup, options: LinkOptions) -> Result<Self, LinkError> {
        let LinkSetup {
            config,
            protocol,
            models,
        } = setup;
        let mut bus = LinkBus {
            port,
            protocol,
            ids: config.servos.iter().map(|s| ServoId(s.id)).collect(),
            models,
            goals: config.servos.iter().map(|s| s.safe_ticks).collect(),
            config,
            decoder: FrameDecoder::new(),
            latest: None,
            options,
            keyframes_sent: 0,
            last_keyframe: None,
        };
        bus.port.discard_input()?;
        bus.send(&HostMessage::Hello { version: VERSION })?;
        let device = bus.await_message("hello", |m| match m {
            DeviceMessage::Hello { version, .. } => Some(*version),
            _ => None,
        })?;
        if device != VERSION {
            return Err(LinkError::Version {
                host: VERSION,
                device,
            });
        }
        bus.send(&HostMessage::Config(bus.config.clone()))?;
        let answer = bus.await_message("configuration answer", |m| match m {
            DeviceMessage::ConfigAccepted { .. } => Some(Ok(())),
            DeviceMessage::ConfigRejected(why) => Some(Err(*why)),
            _ => None,
        })?;
        answer.map_err(LinkError::Rejected)?;
        Ok(bus)
    }

    /// The configuration the firmware runs.
    pub fn config(&self) -> &RobotConfig {
        &self.config
    }

    /// The newest telemetry, if any arrived.
    pub fn telemetry(&self) -> Option<&Telemetry> {
        self.latest.as_ref().map(|l| &l.telemetry)
    }

    /// Keyframes sent since connecting.
    pub fn keyframes_sent(&self) -> u64 {
        self.keyframes_sent
    }

    /// The port, e.g. to move a simulated clock.
    pub fn port_mut(&mut self) -> &mut P {
        &mut self.port
    }

    /// Frame and send one message.
    pub fn send(&mut self, message: &HostMessage) -> Result<(), std::io::Error> {
        let mut out = [0u8; MAX_FRAME];
        let n = bridge::link::encode(message, &mut out)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
        self.port.send(&out[..n])
    }

    /// Tell the firmware the host is alive while no keyframes flow.
    pub fn heartbeat(&mut self) -> Result<(), std::io::Error> {
        let host_time_us = self.port.now().as_micros() as u64;
        self.send(&HostMessage::Heartbeat { host_time_us })
    }

    /// Read what the firmware sent, waiting up to `timeout` for the first byte; returns the
    /// messages other than telemetry (telemetry updates [`LinkBus::telemetry`]).
    pub fn receive(&mut self, timeout: Duration) -> Result<Vec<DeviceMessage>, std::io::Error> {
        let mut buf = [0u8; 512];
        let mut out = Vec::new();
        let mut wait = timeout;
        loop {
            let n = self.port.recv(&mut buf, wait)?;
            if n == 0 {
                return Ok(out);
            }
            for &b in &buf[..n] {
                match self.decoder.push::<DeviceMessage>(b) {
                    Some(Ok(DeviceMessage::Telemetry(telemetry))) => {
                        let at = self.port.now();
                        self.latest = Some(Latest { at, telemetry });
                    }
                    Some(Ok(other)) => out.push(other),
                    // Counted in the decoder's stats; the next frame resynchronises.
                    Some(Err(_)) | None => {}
                }
            }
            wait = Duration::ZERO;
        }
    }

    fn await_message<T>(
        &mut self,
        expected: &'static str,
        mut pick: impl FnMut(&DeviceMessage) -> Option<T>,
    ) -> Result<T, LinkError> {
        let waited = self.options.answer_timeout;
        let deadline = self.port.now() + waited;
        loop {
            let now = self.port.now();
            if now >= deadline {
                return Err(LinkError::NoAnswer { expected, waited });
            }
            for m in self.receive(deadline - now)? {
                if let Some(t) = pick(&m) {
                    return Ok(t);
                }
            }
        }
    }

    fn index(&self, id: ServoId) -> Option<usize> {
        self.ids.iter().position(|&i| i == id)
    }

    /// Longest a telemetry frame may be old before positions count as lost.
    fn telemetry_max_age(&self) -> Duration {
        let period = Duration::from_secs(1) * u32::from(self.config.telemetry_divider)
            / u32::from(self.config.bus_rate_hz.max(1));
        (period * 5).max(Duration::from_millis(50))
    }

    /// An error if the firmware's watchdog has taken over.
    fn check_state(&self) -> Result<(), BusError> {
        match self.telemetry().map(|t| t.state) {
            Some(state @ (DeviceState::Easing | DeviceState::Safe)) => Err(BusError::Unexpected {
                id: self.ids.first().copied().unwrap_or(ServoId::BROADCAST),
                reason: format!("the firmware's watchdog took over (state {state:?})"),
            }),
            _ => Ok(()),
        }
    }
}

impl<P: LinkPort> ServoBus for LinkBus<P> {
    fn protocol(&self) -> Protocol {
        self.protocol
    }

    /// Answers from the configuration: the firmware drives the servos, the host cannot ping them.
    fn ping(&mut self, id: ServoId) -> Result<PingInfo, BusError> {
        let i = self.index(id).ok_or(BusError::Timeout {
            id,
            timeout: Duration::ZERO,
        })?;
        let model = self.models[i];
        Ok(PingInfo {
            id,
            model_number: model.model_number,
            firmware: None,
            model: Some(model),
        })
    }

    fn model(&self, id: ServoId) -> Option<&'static ServoModel> {
        self.index(id).map(|i| self.models[i])
    }

    fn read(&mut self, _id: ServoId, _address: u16, _out: &mut [u8]) -> Result<(), BusError> {
        Err(BusError::Unsupported {
            protocol: self.protocol,
            what: "register reads through the firmware link",
        })
    }

    fn write(&mut self, _id: ServoId, _address: u16, _data: &[u8]) -> Result<(), BusError> {
        Err(BusError::Unsupported {
            protocol: self.protocol,
            what: "register writes through the firmware link",
        })
    }

    /// One keyframe stamped now, each goal clamped to the configured limits (the firmware
    /// clamps again); servos not named keep their previous goal.
    fn write_goals(&mut self, goals: &[Goal]) -> Result<(), BusError> {
        self.receive(Duration::ZERO)?;
        self.check_state()?;
        for g in goals {
            let i = self.index(g.id).ok_or_else(|| {
                BusError::Encode(format!(
                    "servo {} is not in the firmware's configuration",
                    g.id
                ))
            })?;
            let s = &self.config.servos[i];
            self.goals[i] = g.position.0.clamp(s.min_ticks, s.max_ticks);
        }
        let now = self.port.now();
        self.last_keyframe = Some(now);
        let keyframe = Keyframe {
            host_time_us: now.as_micros() as u64,
            goals_ticks: self.goals.iter().copied().collect(),
        };
        self.send(&HostMessage::Keyframe(keyframe))?;
        self.keyframes_sent += 1;
        Ok(())
    }

    /// The newest telemetry's positions ([`ServoBus::read_each`]); a servo it lacks is an
    /// error naming the servo.
    fn read_positions(&mut self, ids: &[ServoId], out: &mut [Ticks]) -> Result<(), BusError> {
        let mut readings = vec![Reading::Missing; ids.len()];
        self.read_each(ids, &mut readings)?;
        let timeout = self.telemetry_max_age();
        for ((&id, reading), slot) in ids.iter().zip(&readings).zip(out.iter_mut()) {
            *slot = match *reading {
                Reading::Position { ticks, .. } => ticks,
                Reading::Refused(error) => return Err(BusError::Servo { id, error }),
                Reading::Missing => return Err(BusError::Timeout { id, timeout }),
            };
        }
        Ok(())
    }

    /// Each servo from the newest telemetry (waiting for one if none is fresh); the servos
    /// the firmware reports faults for are missing or refused.
    fn read_each(&mut self, ids: &[ServoId], out: &mut [Reading]) -> Result<(), BusError> {
        out.fill(Reading::Missing);
        self.receive(Duration::ZERO)?;
        let max_age = self.telemetry_max_age();
        let fresh = |bus: &mut Self| {
            let now = bus.port.now();
            bus.latest
                .as_ref()
                .is_some_and(|l| now.saturating_sub(l.at) <= max_age)
        };
        if !fresh(self) {
            self.receive(max_age)?;
        }
        if !fresh(self) {
            return Ok(());
        }
        let Some(latest) = self.latest.as_ref() else {
            return Ok(());
        };
        for (&id, slot) in ids.iter().zip(out.iter_mut()) {
            let Some(i) = self.ids.iter().position(|&x| x == id) else {
                continue;
            };
            *slot = match latest.telemetry.faults.iter().find(|f| f.id == id.0) {
                Some(f) => match f.kind {
                    ServoFaultKind::Timeout | ServoFaultKind::Corrupt => Reading::Missing,
                    ServoFaultKind::Error(byte) => {
                        Reading::Refused(crate::bus::ServoError::from_byte(self.protocol, byte))
                    }
                },
                None => latest
                    .telemetry
                    .positions_ticks
                    .get(i)
                    .map_or(Reading::Missing, |&p| Reading::Position {
                        ticks: Ticks(p),
                        error: None,
                    }),
            };
        }
        Ok(())
    }

    /// Torque for every configured servo at once (the firmware switches them together).
    /// Before torque off, the keyframes still buffered on the MCU are let play out.
    fn set_torque(&mut self, _ids: &[ServoId], on: bool) -> Result<(), BusError> {
        if let (false, Some(last)) = (on, self.last_keyframe.take()) {
            let tick = Duration::from_secs(1) / u32::from(self.config.bus_rate_hz.max(1));
            let until = last + self.options.jitter_margin + 2 * tick;
            loop {
                let now = self.port.now();
                if now >= until {
                    break;
                }
                self.receive(until - now)?;
            }
        }
        self.send(&HostMessage::Torque { on })?;
        if on {
            // The firmware now holds the present positions; keyframes continue from there.
            self.latest = None;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_link_prefix_selects_the_firmware() {
        assert_eq!(link_device("link:/dev/ttyACM0"), Some("/dev/ttyACM0"));
        assert_eq!(link_device("/dev/ttyUSB0"), None);
    }
}
