//! Typed bus errors: what went wrong, on which servo, with the servo's own error bits named.

use bridge::dxl1::StatusBits;
use bridge::dxl2::StatusError;
use bridge::{DecodeError, Protocol, ServoId};
use std::fmt;
use std::time::Duration;

/// The error a servo reported in its status packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServoError {
    /// Protocol 2.0 error byte.
    Dxl2(StatusError),
    /// Protocol 1.0 error bits (Dynamixel meanings).
    Dxl1(StatusBits),
    /// Feetech error bits.
    Feetech(StatusBits),
}

impl ServoError {
    /// Wrap a raw error byte in the protocol's meaning.
    pub fn from_byte(protocol: Protocol, byte: u8) -> Self {
        match protocol {
            Protocol::Dxl2 => ServoError::Dxl2(StatusError(byte)),
            Protocol::Dxl1 => ServoError::Dxl1(StatusBits(byte)),
            Protocol::Sts | Protocol::Scs => ServoError::Feetech(StatusBits(byte)),
        }
    }

    /// True if only the Protocol 2.0 hardware alert is set: the instruction itself succeeded.
    pub fn is_alert_only(&self) -> bool {
        matches!(self, ServoError::Dxl2(e) if e.alert() && e.kind().is_none())
    }

    /// True if the bits report the servo's hardware (voltage, temperature, load, current,
    /// encoder), not a refused instruction: a fault the servo may shut itself down for.
    pub fn is_hardware(&self) -> bool {
        use bridge::feetech::status_bits as feetech;
        match self {
            ServoError::Dxl2(e) => e.alert(),
            ServoError::Dxl1(b) => {
                b.0 & (StatusBits::INPUT_VOLTAGE | StatusBits::OVERHEATING | StatusBits::OVERLOAD)
                    != 0
            }
            ServoError::Feetech(b) => {
                b.0 & (feetech::VOLTAGE
                    | feetech::OVERHEAT
                    | feetech::OVERCURRENT
                    | feetech::OVERLOAD)
                    != 0
            }
        }
    }

    /// The raw error byte.
    pub fn byte(&self) -> u8 {
        match self {
            ServoError::Dxl2(e) => e.0,
            ServoError::Dxl1(b) | ServoError::Feetech(b) => b.0,
        }
    }
}

impl fmt::Display for ServoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ServoError::Dxl2(e) => write!(f, "{e} (error byte {:#04x})", e.0),
            ServoError::Dxl1(b) => write!(f, "{b} (error byte {:#04x})", b.0),
            ServoError::Feetech(b) => {
                let names: Vec<_> = b
                    .describe(&bridge::feetech::status_bits::MEANINGS)
                    .collect();
                if names.is_empty() {
                    write!(f, "unknown error bits {:#04x}", b.0)
                } else {
                    write!(f, "{} (error byte {:#04x})", names.join(", "), b.0)
                }
            }
        }
    }
}

/// The meaning of a Protocol 2.0 `hardware_error_status` byte.
pub fn hardware_bits(byte: u8) -> String {
    let names: Vec<&str> = bridge::dxl2::status::HARDWARE_ERROR_BITS
        .iter()
        .filter(|(bit, _)| byte & bit != 0)
        .map(|&(_, name)| name)
        .collect();
    if names.is_empty() {
        format!("hardware_error_status {byte:#04x}")
    } else {
        format!("{} (hardware_error_status {byte:#04x})", names.join(", "))
    }
}

/// Everything a bus operation can fail with.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// No (complete) reply arrived in time.
    #[error("servo {id}: no reply within {timeout:?} (check id, baud rate, protocol and wiring)")]
    Timeout {
        /// The servo waited for.
        id: ServoId,
        /// How long we waited.
        timeout: Duration,
    },
    /// A reply arrived but its checksum or framing is wrong.
    #[error("servo {id}: corrupted reply: {source}")]
    Corrupt {
        /// The servo waited for.
        id: ServoId,
        /// What the decoder rejected.
        source: DecodeError,
    },
    /// A well-formed reply that does not answer the request.
    #[error("servo {id}: unexpected reply: {reason}")]
    Unexpected {
        /// The servo waited for.
        id: ServoId,
        /// What was wrong with it.
        reason: String,
    },
    /// The servo answered with error bits set.
    #[error("servo {id} reported: {error}")]
    Servo {
        /// The servo.
        id: ServoId,
        /// Its error bits, named.
        error: ServoError,
    },
    /// The instruction does not exist in this protocol.
    #[error("{protocol} has no {what}")]
    Unsupported {
        /// The bus protocol.
        protocol: Protocol,
        /// The missing instruction.
        what: &'static str,
    },
    /// The request itself cannot be encoded (too many servos, a value out of range).
    #[error("cannot encode request: {0}")]
    Encode(String),
    /// The servo's model is not known, so its registers are not.
    #[error("servo {id}: model unknown (ping it first, or name it in the robot file)")]
    UnknownModel {
        /// The servo.
        id: ServoId,
    },
    /// The serial port or other transport failed.
    #[error("transport: {0}")]
    Transport(#[from] std::io::Error),
}

impl BusError {
    /// True for errors worth retrying: lost or damaged replies.
    pub fn is_retryable(&self) -> bool {
        matches!(self, BusError::Timeout { .. } | BusError::Corrupt { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hardware_error_status_bits_are_named() {
        assert_eq!(
            hardware_bits(0x24),
            "overheating error, overload error (hardware_error_status 0x24)"
        );
        assert_eq!(hardware_bits(0x40), "hardware_error_status 0x40");
    }
}
