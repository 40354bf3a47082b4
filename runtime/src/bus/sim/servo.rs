//! One simulated servo: its control-table memory and a motor that follows the goal at the
//! model's speed and acceleration profile.

use super::faults::Faults;
use bridge::control_table::{Access, Register, ServoModel, names};
use bridge::{Protocol, ServoId, Ticks};
use std::collections::VecDeque;
use std::time::Duration;

/// The register that flags a held REG_WRITE (named per table; absent on Feetech).
const REGISTERED: &str = "registered_instruction";

/// Why a simulated servo refused a write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WriteRefusal {
    /// Read-only register, EEPROM with torque on, or an address outside the table.
    Access,
    /// The write covers only part of a multi-byte register.
    Length,
    /// The value is beyond the configured limit (a goal outside the position limits).
    Limit,
}

/// The outcome of one write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteResult {
    /// The goal this write set or tried to set, if it touched goal_position.
    pub goal: Option<Ticks>,
    /// Why it was refused, if it was.
    pub refused: Option<WriteRefusal>,
}

/// A simulated servo.
#[derive(Debug, Clone)]
pub struct SimServo {
    model: &'static ServoModel,
    memory: Vec<u8>,
    position: f64,
    velocity: f64,
    last_step: Duration,
    registered: Option<(u16, Vec<u8>)>,
    /// Goals written and when, oldest first, while [`Faults::lag`] delays them.
    lagged: VecDeque<(Duration, f64)>,
    /// Faults to show.
    pub faults: Faults,
}

impl SimServo {
    /// A servo of `model` at factory settings with `id`, resting at its centre tick.
    pub fn new(id: ServoId, model: &'static ServoModel) -> Self {
        let mut servo = SimServo {
            model,
            memory: vec![0; model.table_len()],
            position: f64::from(model.position.center_tick),
            velocity: 0.0,
            last_step: Duration::ZERO,
            registered: None,
            lagged: VecDeque::new(),
            faults: Faults::default(),
        };
        servo.factory_reset(None);
        servo.set(names::ID, i32::from(id.0));
        servo
    }

    /// Restore factory values, keeping `keep` registers (by name) as they are.
    pub fn factory_reset(&mut self, keep: Option<&[&str]>) {
        let kept: Vec<(&'static Register, i32)> = keep
            .unwrap_or(&[])
            .iter()
            .filter_map(|n| self.model.register(n))
            .map(|r| (r, self.get_reg(r)))
            .collect();
        for reg in self.model.registers {
            self.set_reg(reg, reg.default);
        }
        for (reg, v) in kept {
            self.set_reg(reg, v);
        }
        let centre = self.model.position.center_tick;
        self.set(names::GOAL_POSITION, centre);
        self.sync_feedback();
    }

    /// Power-cycle: RAM back to defaults, EEPROM kept, torque off.
    pub fn reboot(&mut self) {
        let ram: Vec<&'static Register> =
            self.model.registers.iter().filter(|r| !r.eeprom).collect();
        for reg in ram {
            self.set_reg(reg, reg.default);
        }
        self.set(names::GOAL_POSITION, self.position.round() as i32);
        self.registered = None;
        self.velocity = 0.0;
        self.sync_feedback();
    }

    /// The model.
    pub fn model(&self) -> &'static ServoModel {
        self.model
    }

    /// The servo's current id (its `id` register).
    pub fn id(&self) -> ServoId {
        ServoId(self.get(names::ID).unwrap_or(0) as u8)
    }

    /// The motor's true position, ticks.
    pub fn position(&self) -> f64 {
        self.position
    }

    /// Move the shaft by hand (torque off) or place it (tests).
    pub fn set_position(&mut self, ticks: f64) {
        self.position = ticks;
        self.velocity = 0.0;
        self.sync_feedback();
    }

    /// Value of a register by name.
    pub fn get(&self, name: &str) -> Option<i32> {
        self.model.register(name).map(|r| self.get_reg(r))
    }

    /// Set a register by name, bypassing access rules (tests, faults).
    pub fn set(&mut self, name: &str, value: i32) {
        if let Some(r) = self.model.register(name) {
            self.set_reg(r, value);
        }
    }

    fn get_reg(&self, r: &Register) -> i32 {
        let range = r.address as usize..r.address as usize + r.size as usize;
        self.memory
            .get(range)
            .and_then(|b| r.decode(b, self.model.byte_order()).ok())
            .unwrap_or(0)
    }

    fn set_reg(&mut self, r: &Register, value: i32) {
        let (min, max) = r.value_range();
        let v = i64::from(value).clamp(min, max) as i32;
        let order = self.model.byte_order();
        let range = r.address as usize..r.address as usize + r.size as usize;
        if let Some(bytes) = self.memory.get_mut(range) {
            let _ = r.encode(v, order, bytes);
        }
    }

    /// True if torque is on.
    pub fn torque_on(&self) -> bool {
        self.get(names::TORQUE_ENABLE).unwrap_or(0) != 0
    }

    /// Return delay before a status packet.
    pub fn return_delay(&self) -> Duration {
        Duration::from_micros(2 * self.get(names::RETURN_DELAY_TIME).unwrap_or(0).max(0) as u64)
    }

    /// True if the servo answers writes (status return level).
    pub fn replies_to_writes(&self) -> bool {
        let level = self.get(names::STATUS_RETURN_LEVEL).unwrap_or(2);
        match self.model.protocol {
            Protocol::Sts | Protocol::Scs => level >= 1,
            _ => level >= 2,
        }
    }

    /// True if the servo answers reads.
    pub fn replies_to_reads(&self) -> bool {
        match self.model.protocol {
            Protocol::Sts | Protocol::Scs => true,
            _ => self.get(names::STATUS_RETURN_LEVEL).unwrap_or(2) >= 1,
        }
    }

    /// Read `len` bytes at `address`; `None` if outside the table.
    pub fn read(&self, address: u16, len: usize) -> Option<&[u8]> {
        self.memory.get(address as usize..address as usize + len)
    }

    /// Check, then apply a write of `data` at `address`.
    pub fn write(&mut self, address: u16, data: &[u8]) -> WriteResult {
        let refused = |goal, why| WriteResult {
            goal,
            refused: Some(why),
        };
        let start = address as usize;
        let end = start + data.len();
        if data.is_empty() || end > self.memory.len() {
            return refused(None, WriteRefusal::Access);
        }
        let mut touched: Vec<&'static Register> = Vec::new();
        // Registers are listed with aliases after their primary; the first match owns the bytes.
        for reg in self.model.registers {
            let (a, b) = (
                reg.address as usize,
                reg.address as usize + reg.size as usize,
            );
            if b <= start || a >= end || touched.iter().any(|t| t.address == reg.address) {
                continue;
            }
            if a < start || b > end {
                return refused(None, WriteRefusal::Length);
            }
            touched.push(reg);
        }
        let bytes_in_registers: usize = touched.iter().map(|r| r.size as usize).sum();
        if bytes_in_registers != data.len() {
            // Part of the write lands on reserved addresses.
            return refused(None, WriteRefusal::Access);
        }
        let order = self.model.byte_order();
        let torque_on = self.torque_on();
        let mut goal = None;
        for reg in &touched {
            let off = reg.address as usize - start;
            let value = reg
                .decode(&data[off..off + reg.size as usize], order)
                .unwrap_or(0);
            if reg.access == Access::Read {
                return refused(None, WriteRefusal::Access);
            }
            if reg.eeprom && torque_on && self.model.protocol == Protocol::Dxl2 {
                return refused(None, WriteRefusal::Access);
            }
            if reg.name == names::GOAL_POSITION {
                goal = Some(Ticks(value));
                let lo = self
                    .get(names::MIN_POSITION_LIMIT)
                    .unwrap_or(self.model.position.min_tick);
                let hi = self
                    .get(names::MAX_POSITION_LIMIT)
                    .unwrap_or(self.model.position.max_tick);
                if value < lo || value > hi {
                    return refused(goal, WriteRefusal::Limit);
                }
            }
        }
        self.memory[start..end].copy_from_slice(data);
        if self.faults.overload {
            self.set(names::TORQUE_ENABLE, 0);
        }
        WriteResult {
            goal,
            refused: None,
        }
    }

    /// Hold a write until ACTION.
    pub fn register_write(&mut self, address: u16, data: &[u8]) {
        self.registered = Some((address, data.to_vec()));
        self.set(REGISTERED, 1);
    }

    /// Apply the held write; `None` if there was none.
    pub fn action(&mut self) -> Option<WriteResult> {
        let (address, data) = self.registered.take()?;
        self.set(REGISTERED, 0);
        Some(self.write(address, &data))
    }

    fn ticks_per_rev(&self) -> f64 {
        f64::from(self.model.position.ticks_per_rev())
    }

    /// Speed limit of moves, ticks per second.
    fn speed_limit(&self) -> f64 {
        let max_rpm = f64::from(self.model.max_speed_rpm);
        let units = f64::from(self.get(names::GOAL_SPEED).unwrap_or(0).unsigned_abs());
        let rpm = if units == 0.0 {
            max_rpm
        } else {
            (units * f64::from(self.model.velocity_unit_rpm)).min(max_rpm)
        };
        rpm * self.ticks_per_rev() / 60.0
    }

    /// Acceleration limit of moves, ticks per second squared (0 in the register = unlimited).
    fn acceleration_limit(&self) -> f64 {
        let units = f64::from(self.get(names::GOAL_ACCELERATION).unwrap_or(0).max(0));
        if units == 0.0 {
            return f64::INFINITY;
        }
        match self.model.protocol {
            // 214.577 rev/min² per unit.
            Protocol::Dxl2 => units * 214.577 / 3600.0 * self.ticks_per_rev(),
            // 8.583 °/s² per unit (MX).
            Protocol::Dxl1 => units * 8.583 / f64::from(self.model.position.degrees_per_tick()),
            // 100 steps/s² per unit.
            Protocol::Sts | Protocol::Scs => units * 100.0,
        }
    }

    /// Advance the motor to time `now`.
    pub fn step(&mut self, now: Duration) {
        let dt_total = now.saturating_sub(self.last_step).as_secs_f64();
        let written_at = self.last_step;
        self.last_step = self.last_step.max(now);
        if dt_total <= 0.0 {
            return;
        }
        if !self.torque_on() || self.faults.overload || self.faults.stuck {
            self.velocity = 0.0;
            self.sync_feedback();
            return;
        }
        let written = f64::from(self.get(names::GOAL_POSITION).unwrap_or(0));
        let goal = self.lagged_goal(written, written_at, now);
        let vmax = self.speed_limit();
        let amax = self.acceleration_limit();
        let steps = (dt_total / 0.0005).ceil().clamp(1.0, 20_000.0);
        let dt = dt_total / steps;
        for _ in 0..steps as usize {
            let err = goal - self.position;
            if err.abs() < 1e-9 && self.velocity.abs() < 1e-9 {
                break;
            }
            let stop_speed = (2.0 * amax * err.abs()).sqrt();
            let wanted = err.signum() * vmax.min(stop_speed);
            let dv = (wanted - self.velocity).clamp(-amax * dt, amax * dt);
            self.velocity += dv;
            let next = self.position + self.velocity * dt;
            if (goal - next).signum() != err.signum() || (goal - next).abs() < 1e-6 {
                self.position = goal;
                self.velocity = 0.0;
            } else {
                self.position = next;
            }
        }
        self.sync_feedback();
    }

    /// The goal the motor follows at `now`: the one written [`Faults::lag`] earlier.
    /// `written` is the goal register, which changed (if it did) at `written_at`, the last
    /// step before the packet that wrote it.
    fn lagged_goal(&mut self, written: f64, written_at: Duration, now: Duration) -> f64 {
        if self.faults.lag.is_zero() {
            self.lagged.clear();
            return written;
        }
        if self.lagged.back().is_none_or(|&(_, g)| g != written) {
            self.lagged.push_back((written_at, written));
        }
        let due = now.saturating_sub(self.faults.lag);
        while self.lagged.len() > 1 && self.lagged[1].0 <= due {
            self.lagged.pop_front();
        }
        self.lagged[0].1
    }

    /// Write the motor state into the present-value registers.
    fn sync_feedback(&mut self) {
        let ticks = self.position.round() as i32;
        self.set(names::PRESENT_POSITION, ticks);
        let rpm = self.velocity * 60.0 / self.ticks_per_rev();
        let units = (rpm / f64::from(self.model.velocity_unit_rpm)).round() as i32;
        self.set(names::PRESENT_VELOCITY, units);
        let moving = (f64::from(self.get(names::GOAL_POSITION).unwrap_or(ticks)) - self.position)
            .abs()
            > 0.5;
        self.set(names::MOVING, i32::from(moving && self.torque_on()));
        let volts = match self.model.protocol {
            Protocol::Dxl2 | Protocol::Dxl1 => 120,
            Protocol::Sts | Protocol::Scs => 74,
        };
        self.set(
            names::PRESENT_VOLTAGE,
            self.faults.voltage_dv.unwrap_or(volts),
        );
        self.set(
            names::PRESENT_TEMPERATURE,
            self.faults.temperature_c.unwrap_or(32),
        );
        if self.faults.overload {
            self.set(names::HARDWARE_ERROR_STATUS, 0x20);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bridge::control_table::{AX_12A, STS3215, XM430_W350};

    fn goal_bytes(model: &ServoModel, v: i32) -> Vec<u8> {
        let r = model.register(names::GOAL_POSITION).expect("goal register");
        let mut b = vec![0; r.size as usize];
        r.encode(v, model.byte_order(), &mut b).expect("fits");
        b
    }

    #[test]
    fn follows_goal_at_model_speed() {
        let mut s = SimServo::new(ServoId(1), &XM430_W350);
        s.set(names::TORQUE_ENABLE, 1);
        let goal = s
            .model()
            .register(names::GOAL_POSITION)
            .expect("goal")
            .address;
        assert_eq!(s.write(goal, &goal_bytes(&XM430_W350, 3072)).refused, None);
        // 46 rpm = 3140 ticks/s: after 0.1 s about 314 ticks moved.
        s.step(Duration::from_millis(100));
        let moved = s.position() - 2048.0;
        assert!((300.0..330.0).contains(&moved), "moved {moved}");
        s.step(Duration::from_secs(2));
        assert_eq!(s.get(names::PRESENT_POSITION), Some(3072));
        assert_eq!(s.get(names::MOVING), Some(0));
    }

    #[test]
    fn a_lagging_servo_starts_toward_a_goal_only_its_lag_after_the_write() {
        let mut s = SimServo::new(ServoId(1), &XM430_W350);
        s.set(names::TORQUE_ENABLE, 1);
        s.faults.lag = Duration::from_millis(150);
        let goal = s
            .model()
            .register(names::GOAL_POSITION)
            .expect("goal")
            .address;
        let start = s.position();
        s.set(names::GOAL_POSITION, start as i32);
        s.step(Duration::from_millis(100));
        assert_eq!(s.write(goal, &goal_bytes(&XM430_W350, 3072)).refused, None);
        for ms in (110..=240).step_by(10) {
            s.step(Duration::from_millis(ms));
            assert_eq!(s.position(), start, "moved at {ms} ms");
        }
        s.step(Duration::from_millis(300));
        assert!(
            s.position() > start,
            "still at {} after the lag",
            s.position()
        );
    }

    #[test]
    fn refuses_goals_outside_limits_and_read_only_writes() {
        let mut s = SimServo::new(ServoId(1), &AX_12A);
        s.set(names::MAX_POSITION_LIMIT, 800);
        let goal = AX_12A.register(names::GOAL_POSITION).expect("goal").address;
        let r = s.write(goal, &goal_bytes(&AX_12A, 900));
        assert_eq!(r.refused, Some(WriteRefusal::Limit));
        assert_eq!(s.get(names::GOAL_POSITION), Some(512));
        let present = AX_12A
            .register(names::PRESENT_POSITION)
            .expect("present")
            .address;
        assert_eq!(
            s.write(present, &[0, 0]).refused,
            Some(WriteRefusal::Access)
        );
        assert_eq!(s.write(goal, &[0]).refused, Some(WriteRefusal::Length));
    }

    #[test]
    fn sign_magnitude_goals_on_sts() {
        let mut s = SimServo::new(ServoId(3), &STS3215);
        let goal = STS3215
            .register(names::GOAL_POSITION)
            .expect("goal")
            .address;
        assert_eq!(
            s.write(goal, &goal_bytes(&STS3215, 1000)).goal,
            Some(Ticks(1000))
        );
        assert_eq!(s.id(), ServoId(3));
    }
}
