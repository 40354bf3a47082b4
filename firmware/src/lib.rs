//! The MCU side of pamd's hardware-in-the-loop path: it receives timed keyframes from the
//! host over the link ([`bridge::link`]), buffers them a jitter margin deep, interpolates
//! them at the bus rate, enforces the configuration's limits again, drives the half-duplex
//! servo bus with the bridge's encoders, and eases to the safe pose when the host goes quiet.
//!
//! - [`device::Firmware`]: the loop body, generic over embedded-io UARTs, an embedded-hal
//!   direction pin and a [`clock::Monotonic`] clock; a board calls `poll` in its main loop.
//! - [`keyframes`], [`limits`], [`servo_bus`], [`half_duplex`], [`host_clock`]: its parts.
//!
//! The same code runs on the Pico (`firmware/pico`) and in the host's firmware-in-the-loop
//! tests (`runtime/tests/firmware_in_the_loop.rs`).
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod clock;
pub mod device;
pub mod half_duplex;
pub mod host_clock;
pub mod keyframes;
pub mod limits;
pub mod servo_bus;

use bridge::Protocol;

/// The HAL traits the core is generic over, for boards and simulators that implement them.
pub use {embedded_hal, embedded_io};

pub use clock::{Micros, Monotonic};
pub use device::Firmware;
pub use half_duplex::{HalfDuplex, SetBaud, UnsupportedBaud};

/// Protocols the bus master speaks.
pub const SUPPORTED_PROTOCOLS: [Protocol; 4] = Protocol::ALL;
