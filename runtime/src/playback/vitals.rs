//! The servos' temperature and supply voltage while they dance: one servo read a tick in
//! turn, so each is seen about once a second, against the limits its own control table
//! holds. A servo this close to its temperature shutdown, or a supply sagging to the
//! servos' cut-off, stops the dance safely before the servo's protection does it
//! mid-move.

use super::health::Fault;
use crate::bus::registers::read_value;
use crate::bus::{ServoBus, ServoId};
use bridge::control_table::{Register, ServoModel, names};
use std::time::Duration;

/// Stop this many °C under a servo's temperature limit.
pub const TEMPERATURE_MARGIN_C: i32 = 5;
/// Stop this many 0.1 V above a servo's minimum input voltage.
pub const VOLTAGE_MARGIN_DV: i32 = 3;
/// Readings in a row under the voltage line, whichever servos, before it counts: the
/// servos share a supply, and a load spike sags it only briefly.
const LOW_READINGS: u32 = 2;
/// Each servo is read about this often (four times less often while the bus is slow).
const EVERY_SERVO: Duration = Duration::from_secs(1);
/// How much less often the servos are read while the bus is slow.
const SLOW_BUS_FACTOR: u32 = 4;

/// A table's register for the temperature limit or the minimum voltage (Dynamixel and
/// Feetech name them differently).
fn limit_register(model: &ServoModel, names: &[&str]) -> Option<&'static Register> {
    names.iter().find_map(|n| model.register(n))
}

/// One servo's lines, °C and 0.1 V.
#[derive(Debug, Clone, Copy)]
struct Lines {
    hot_c: Option<i32>,
    low_dv: Option<i32>,
}

/// The watcher: whose turn it is, and each servo's lines.
#[derive(Debug, Clone)]
pub struct Vitals {
    lines: Vec<Lines>,
    low_in_row: u32,
    turn: usize,
    next: Duration,
    spacing: Duration,
}

impl Vitals {
    /// Lines for each servo from its table's limit registers: read from the servo where it
    /// answers (they are user settings), else the factory values.
    pub fn new<B: ServoBus>(
        bus: &mut B,
        servos: &[(ServoId, &'static ServoModel)],
        now: Duration,
    ) -> Self {
        let mut limit = |id, model: &'static ServoModel, names: &[&str]| {
            limit_register(model, names).map(|reg| {
                read_value(bus as &mut dyn ServoBus, id, model, reg).unwrap_or(reg.default)
            })
        };
        let lines = servos
            .iter()
            .map(|&(id, model)| Lines {
                hot_c: limit(id, model, &["temperature_limit", "max_temperature"])
                    .map(|c| c - TEMPERATURE_MARGIN_C),
                low_dv: limit(id, model, &["min_voltage_limit", "min_voltage"])
                    .filter(|&v| v > 0)
                    .map(|v| v + VOLTAGE_MARGIN_DV),
            })
            .collect();
        Vitals {
            lines,
            low_in_row: 0,
            turn: 0,
            next: now,
            spacing: EVERY_SERVO / servos.len().max(1) as u32,
        }
    }

    /// The servo to read at `now`, if one is due; `slow` while read-backs are spaced out.
    pub fn due(&mut self, now: Duration, slow: bool) -> Option<usize> {
        if self.lines.is_empty() || now < self.next {
            return None;
        }
        self.next = now + self.spacing * if slow { SLOW_BUS_FACTOR } else { 1 };
        let i = self.turn;
        self.turn = (self.turn + 1) % self.lines.len();
        Some(i)
    }

    /// A read that got no answer at `now`: the next waits a whole period, so a failing bus
    /// does not spend its ticks on retries for temperatures.
    pub fn unanswered(&mut self, now: Duration) {
        self.next = self.next.max(now + EVERY_SERVO);
    }

    /// Servo `i` (`id`, driving `joint`) read `celsius` and `decivolts` (either `None` where
    /// it has no such register or did not answer).
    pub fn observe(
        &mut self,
        i: usize,
        id: ServoId,
        joint: &str,
        celsius: Option<i32>,
        decivolts: Option<i32>,
    ) -> Result<(), Fault> {
        let lines = self.lines[i];
        if let (Some(c), Some(hot)) = (celsius, lines.hot_c)
            && c >= hot
        {
            return Err(Fault::Hot {
                id,
                joint: joint.to_string(),
                celsius: c,
                limit_c: hot + TEMPERATURE_MARGIN_C,
            });
        }
        match (decivolts, lines.low_dv) {
            (Some(v), Some(low)) if v <= low => {
                self.low_in_row += 1;
                if self.low_in_row >= LOW_READINGS {
                    return Err(Fault::LowVoltage {
                        id,
                        joint: joint.to_string(),
                        volts: f64::from(v) / 10.0,
                        cutoff_v: f64::from(low - VOLTAGE_MARGIN_DV) / 10.0,
                    });
                }
            }
            (Some(_), _) => self.low_in_row = 0,
            _ => {}
        }
        Ok(())
    }
}

/// Read a servo's present temperature (°C) and input voltage (0.1 V); `None` for what it
/// lacks or did not answer. Every table keeps the two side by side: one request reads both.
pub fn read_vitals<B: ServoBus>(
    bus: &mut B,
    id: ServoId,
    model: &ServoModel,
) -> (Option<i32>, Option<i32>) {
    let temperature = model.register(names::PRESENT_TEMPERATURE);
    let voltage = model.register(names::PRESENT_VOLTAGE);
    let (Some(t), Some(v)) = (temperature, voltage) else {
        let mut one = |reg: Option<&'static Register>| {
            reg.and_then(|reg| read_value(bus as &mut dyn ServoBus, id, model, reg).ok())
        };
        return (one(temperature), one(voltage));
    };
    let start = t.address.min(v.address);
    let end = (t.address + u16::from(t.size)).max(v.address + u16::from(v.size));
    let mut span = [0u8; 8];
    let Some(span) = span.get_mut(..usize::from(end - start)) else {
        let mut one = |reg| read_value(bus as &mut dyn ServoBus, id, model, reg).ok();
        return (one(t), one(v));
    };
    if bus.read(id, start, span).is_err() {
        return (None, None);
    }
    let decode = |reg: &Register| {
        let at = usize::from(reg.address - start);
        reg.decode(&span[at..at + usize::from(reg.size)], model.byte_order())
            .ok()
    };
    (decode(t), decode(v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use bridge::control_table::XM430_W350;

    fn vitals() -> Vitals {
        Vitals {
            lines: vec![
                Lines {
                    hot_c: Some(75),
                    low_dv: Some(98),
                };
                2
            ],
            low_in_row: 0,
            turn: 0,
            next: Duration::ZERO,
            spacing: Duration::from_millis(500),
        }
    }

    #[test]
    fn servos_take_turns_about_once_a_second() {
        let mut v = vitals();
        assert_eq!(v.due(Duration::ZERO, false), Some(0));
        assert_eq!(v.due(Duration::from_millis(100), false), None);
        assert_eq!(v.due(Duration::from_millis(500), true), Some(1));
        // Slow: four times the spacing.
        assert_eq!(v.due(Duration::from_millis(1000), false), None);
        assert_eq!(v.due(Duration::from_millis(2500), false), Some(0));
        v.unanswered(Duration::from_millis(2600));
        assert_eq!(v.due(Duration::from_millis(3000), false), None);
        assert_eq!(v.due(Duration::from_millis(3600), false), Some(1));
    }

    #[test]
    fn near_the_temperature_limit_is_a_fault_at_once() {
        let mut v = vitals();
        v.observe(0, ServoId(3), "knee", Some(74), Some(120))
            .unwrap();
        let fault = v
            .observe(0, ServoId(3), "knee", Some(75), Some(120))
            .unwrap_err();
        assert!(
            fault.to_string().contains("servo 3 (knee) is at 75 °C"),
            "{fault}"
        );
    }

    #[test]
    fn a_sag_must_be_read_twice() {
        let mut v = vitals();
        v.observe(1, ServoId(4), "hip", Some(40), Some(97)).unwrap();
        v.observe(0, ServoId(3), "knee", Some(40), Some(110))
            .unwrap();
        v.observe(1, ServoId(4), "hip", Some(40), Some(97)).unwrap();
        let fault = v
            .observe(0, ServoId(3), "knee", Some(40), Some(96))
            .unwrap_err();
        assert!(
            fault.to_string().contains("servo 3 (knee) reads 9.6 V"),
            "{fault}"
        );
    }

    #[test]
    fn the_lines_come_from_the_table() {
        let hot = limit_register(&XM430_W350, &["temperature_limit", "max_temperature"]);
        assert_eq!(hot.map(|r| r.default), Some(80));
    }
}
