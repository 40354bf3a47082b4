//! Registers by name or address, read and written as integer values through any [`ServoBus`].

use super::{BusError, ServoBus, ServoError, ServoId};
use bridge::control_table::names;
use bridge::control_table::{Register, ServoModel};
use thiserror::Error;

/// A register the user named that the servo's table does not have.
#[derive(Debug, Error)]
pub enum RegisterError {
    /// No register of that name.
    #[error("{model} has no register named '{name}' (known: {known})")]
    UnknownName {
        /// The servo model.
        model: &'static str,
        /// What was asked for.
        name: String,
        /// The names it does have.
        known: String,
    },
    /// No register starts at that address.
    #[error("{model} has no register starting at address {address}")]
    UnknownAddress {
        /// The servo model.
        model: &'static str,
        /// What was asked for.
        address: u64,
    },
    /// The value does not fit the register.
    #[error("register {name}: {source}")]
    Value {
        /// The register.
        name: &'static str,
        /// Why.
        source: bridge::control_table::ValueError,
    },
    /// The register is read only.
    #[error("register {name} of {model} is read-only")]
    ReadOnly {
        /// The register.
        name: &'static str,
        /// The servo model.
        model: &'static str,
    },
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
}

/// Find a register by canonical name (`goal_position`, `Goal-Position`) or decimal address.
pub fn resolve(model: &'static ServoModel, key: &str) -> Result<&'static Register, RegisterError> {
    if let Ok(address) = key.trim().parse::<u64>() {
        return u16::try_from(address)
            .ok()
            .and_then(|a| model.register_at(a))
            .ok_or(RegisterError::UnknownAddress {
                model: model.name,
                address,
            });
    }
    let wanted = key.trim().to_ascii_lowercase().replace(['-', ' '], "_");
    model
        .register(&wanted)
        .ok_or_else(|| RegisterError::UnknownName {
            model: model.name,
            name: key.to_string(),
            known: model
                .registers
                .iter()
                .map(|r| r.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// Read a register's value.
pub fn read_value(
    bus: &mut dyn ServoBus,
    id: ServoId,
    model: &ServoModel,
    reg: &'static Register,
) -> Result<i32, RegisterError> {
    let mut buf = [0u8; 4];
    let bytes = &mut buf[..reg.size as usize];
    bus.read(id, reg.address, bytes)?;
    reg.decode(bytes, model.byte_order())
        .map_err(|source| RegisterError::Value {
            name: reg.name,
            source,
        })
}

/// Write a register's value (refusing read-only registers and values that do not fit).
pub fn write_value(
    bus: &mut dyn ServoBus,
    id: ServoId,
    model: &ServoModel,
    reg: &'static Register,
    value: i32,
) -> Result<(), RegisterError> {
    if reg.access == bridge::control_table::Access::Read {
        return Err(RegisterError::ReadOnly {
            name: reg.name,
            model: model.name,
        });
    }
    let mut buf = [0u8; 4];
    let bytes = &mut buf[..reg.size as usize];
    reg.encode(value, model.byte_order(), bytes)
        .map_err(|source| RegisterError::Value {
            name: reg.name,
            source,
        })?;
    bus.write(id, reg.address, bytes)?;
    Ok(())
}
/// Name a hardware error: Protocol 2.0 servos only raise an alert bit, so their
/// `hardware_error_status` register is read to say which.
pub fn describe_hardware<B: ServoBus>(
    bus: &mut B,
    id: ServoId,
    model: &ServoModel,
    error: ServoError,
) -> String {
    if !matches!(error, ServoError::Dxl2(_)) {
        return error.to_string();
    }
    match hardware_error_status(bus, id, model) {
        None => format!(
            "a hardware alert ({} has no hardware_error_status)",
            model.name
        ),
        Some(Ok(byte)) => super::error::hardware_bits(byte),
        Some(Err(e)) => format!("a hardware alert (hardware_error_status unreadable: {e})"),
    }
}

/// A servo's `hardware_error_status` byte; `None` where its table has none (Protocol 1.0
/// and Feetech servos put those bits in every status packet instead).
pub fn hardware_error_status<B: ServoBus>(
    bus: &mut B,
    id: ServoId,
    model: &ServoModel,
) -> Option<Result<u8, BusError>> {
    let reg = model.register(names::HARDWARE_ERROR_STATUS)?;
    let mut byte = [0u8; 1];
    Some(bus.read(id, reg.address, &mut byte).map(|()| byte[0]))
}
