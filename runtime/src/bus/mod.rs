//! The servo bus layer: one [`ServoBus`] trait that retargeting, playback, live mode and the
//! firmware link use, whatever the protocol or wire underneath.
//!
//! - [`client::ProtocolBus`] speaks Dynamixel 1.0/2.0 or Feetech over any [`Transport`];
//! - [`serial`] is the real USB adapter; [`sim`] the simulated servos, in-process or on a pty;
//! - [`link`] is the firmware link: keyframes to an MCU that drives the servos (`--port link:DEV`).

pub mod client;
pub mod error;
pub mod link;
pub mod registers;
pub mod serial;
pub mod sim;
pub mod transport;
pub mod wire;

pub use bridge::control_table::ServoModel;
pub use bridge::{Protocol, ServoId, Ticks};
pub use client::{BusConfig, ProtocolBus, ReadMode, RetryPolicy};
pub use error::{BusError, ServoError};
pub use transport::Transport;

/// What a servo answered to PING.
#[derive(Debug, Clone, Copy)]
pub struct PingInfo {
    /// The servo.
    pub id: ServoId,
    /// Its model number (PING reply on Protocol 2.0, the model-number register otherwise).
    pub model_number: u16,
    /// Firmware version, where the protocol reports it.
    pub firmware: Option<u8>,
    /// The model, if this runtime knows it.
    pub model: Option<&'static ServoModel>,
}

impl PingInfo {
    /// The model name, or `unknown (N)`.
    pub fn model_name(&self) -> String {
        match self.model {
            Some(m) => m.name.to_string(),
            None => format!("unknown model {}", self.model_number),
        }
    }
}

/// A goal position for one servo.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Goal {
    /// The servo.
    pub id: ServoId,
    /// Where it should go.
    pub position: Ticks,
}

/// What one servo answered to a real-time position read ([`ServoBus::read_each`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reading {
    /// Its present position, with the status packet's error bits when any were set.
    Position {
        /// The present position.
        ticks: Ticks,
        /// Error bits of the reply (a Protocol 2.0 hardware alert, an overload bit).
        error: Option<ServoError>,
    },
    /// It answered with error bits and no position.
    Refused(ServoError),
    /// No reply, or a damaged one, in the time allowed.
    #[default]
    Missing,
}

impl Reading {
    /// The position, if the servo gave one.
    pub fn ticks(&self) -> Option<Ticks> {
        match self {
            Reading::Position { ticks, .. } => Some(*ticks),
            _ => None,
        }
    }

    /// The error bits the servo reported, if any.
    pub fn error(&self) -> Option<ServoError> {
        match self {
            Reading::Position { error, .. } => *error,
            Reading::Refused(e) => Some(*e),
            Reading::Missing => None,
        }
    }
}

/// A servo bus: find servos, read and write their registers, and the real-time pair
/// "send every goal in one packet, read every position back".
pub trait ServoBus {
    /// The protocol on the wire.
    fn protocol(&self) -> Protocol;

    /// Ask one servo for its model (and learn it, so its registers can be used by name).
    fn ping(&mut self, id: ServoId) -> Result<PingInfo, BusError>;

    /// Ping each id; servos that do not answer are left out, other errors stop the scan.
    fn scan(&mut self, ids: &mut dyn Iterator<Item = ServoId>) -> Result<Vec<PingInfo>, BusError> {
        let mut found = Vec::new();
        for id in ids {
            match self.ping(id) {
                Ok(info) => found.push(info),
                Err(BusError::Timeout { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        Ok(found)
    }

    /// The model of a servo this bus has pinged or been told about.
    fn model(&self, id: ServoId) -> Option<&'static ServoModel>;

    /// Read `out.len()` bytes from a servo's control table at `address`.
    fn read(&mut self, id: ServoId, address: u16, out: &mut [u8]) -> Result<(), BusError>;

    /// Write `data` to a servo's control table at `address` and wait for its acknowledgement.
    fn write(&mut self, id: ServoId, address: u16, data: &[u8]) -> Result<(), BusError>;

    /// Send every goal in one sync write (clamped to each servo's goal limits first).
    fn write_goals(&mut self, goals: &[Goal]) -> Result<(), BusError>;

    /// Read the present position of each servo in `ids` into `out` (same length).
    fn read_positions(&mut self, ids: &[ServoId], out: &mut [Ticks]) -> Result<(), BusError>;

    /// Read each servo's present position once, without retrying: what each one answered,
    /// so one lost reply or one servo's error bits do not hide the others. Fails only where
    /// the bus itself does (the transport, a request that cannot be encoded).
    fn read_each(&mut self, ids: &[ServoId], out: &mut [Reading]) -> Result<(), BusError>;

    /// Switch torque on or off for each servo in `ids`.
    fn set_torque(&mut self, ids: &[ServoId], on: bool) -> Result<(), BusError>;
}
