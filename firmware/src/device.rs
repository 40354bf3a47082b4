//! The firmware's main loop body: host frames in, keyframes buffered, one interpolated and
//! limit-checked goal write per bus tick, the watchdog, and telemetry back.
//!
//! The board calls [`Firmware::poll`] as often as it can; nothing in it blocks longer than
//! one servo reply timeout.

use crate::clock::{Micros, Monotonic};
use crate::half_duplex::{HalfDuplex, SetBaud};
use crate::host_clock::HostClock;
use crate::keyframes::{KeyframeBuffer, Sample};
use crate::limits::limit;
use crate::servo_bus::{BusMaster, ReadFault};
use bridge::link::message::ConfigRejection;
use bridge::link::{
    DeviceMessage, DeviceState, FrameDecoder, HostMessage, LinkStats, MAX_FAULTS, MAX_FRAME,
    MAX_SERVOS, RobotConfig, ServoFault, ServoFaultKind, Telemetry, VERSION,
};
use embedded_hal::digital::OutputPin;
use embedded_io::{Read, ReadReady, Write};
use heapless::Vec;

/// Keyframes the buffer holds: 0.64 s at the host's 100 Hz, far above any jitter margin.
pub const BUFFER_CAPACITY: usize = 64;

/// The easing the watchdog is doing.
#[derive(Debug, Clone)]
struct Ease {
    start: Micros,
    from: Vec<i32, MAX_SERVOS>,
}

/// The MCU side of the link, generic over its host UART `H`, servo UART `U`, the servo
/// UART's direction pin `D` and its clock `C`.
#[derive(Debug)]
pub struct Firmware<H, U, D, C> {
    host: H,
    bus: HalfDuplex<U, D>,
    clock: C,
    decoder: FrameDecoder,
    config: Option<RobotConfig>,
    master: Option<BusMaster>,
    ids: Vec<u8, MAX_SERVOS>,
    buffer: KeyframeBuffer<BUFFER_CAPACITY>,
    state: DeviceState,
    /// Goals last sent, configuration order.
    goals: Vec<i32, MAX_SERVOS>,
    positions: Vec<i32, MAX_SERVOS>,
    faults: Vec<ServoFault, MAX_FAULTS>,
    /// The host's clock, from the times its keyframes and heartbeats carry.
    host_clock: HostClock,
    last_host_frame: Micros,
    next_tick: Micros,
    ticks: u32,
    ease: Option<Ease>,
    stats: LinkStats,
    tx: [u8; MAX_FRAME],
}

impl<H, U, D, C> Firmware<H, U, D, C>
where
    H: Read + ReadReady + Write,
    U: Read + ReadReady + Write + SetBaud,
    D: OutputPin,
    C: Monotonic,
{
    /// Firmware over these peripherals, waiting for a configuration.
    pub fn new(host: H, bus: HalfDuplex<U, D>, mut clock: C) -> Self {
        let now = clock.now();
        Firmware {
            host,
            bus,
            clock,
            decoder: FrameDecoder::new(),
            config: None,
            master: None,
            ids: Vec::new(),
            buffer: KeyframeBuffer::default(),
            state: DeviceState::Unconfigured,
            goals: Vec::new(),
            positions: Vec::new(),
            faults: Vec::new(),
            host_clock: HostClock::new(),
            last_host_frame: now,
            next_tick: now,
            ticks: 0,
            ease: None,
            stats: LinkStats::default(),
            tx: [0; MAX_FRAME],
        }
    }

    /// What it is doing.
    pub fn state(&self) -> DeviceState {
        self.state
    }

    /// Counters since the last configuration.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// Goals last sent to the servos, configuration order.
    pub fn goals(&self) -> &[i32] {
        &self.goals
    }

    /// Keyframes buffered.
    pub fn buffer_level(&self) -> usize {
        self.buffer.len()
    }

    /// When the next bus tick is due (for a caller that can sleep until then).
    pub fn next_tick(&self) -> Micros {
        self.next_tick
    }

    /// Handle waiting host bytes, then run the bus tick if it is due.
    pub fn poll(&mut self) {
        self.read_host();
        let now = self.clock.now();
        let Some(period) = self.period_us() else {
            return;
        };
        if now >= self.next_tick {
            self.tick(now, period);
            self.next_tick = self.next_tick.plus(period);
            if self.next_tick <= now {
                // Fell more than a tick behind (a long servo timeout): restart the grid.
                self.next_tick = now.plus(period);
            }
        }
    }

    fn period_us(&self) -> Option<u64> {
        let rate = self.config.as_ref()?.bus_rate_hz;
        Some(1_000_000 / u64::from(rate.max(1)))
    }

    fn read_host(&mut self) {
        let mut chunk = [0u8; 64];
        loop {
            match self.host.read_ready() {
                Ok(true) => {}
                _ => return,
            }
            let n = match self.host.read(&mut chunk) {
                Ok(0) | Err(_) => return,
                Ok(n) => n,
            };
            for &b in &chunk[..n] {
                match self.decoder.push::<HostMessage>(b) {
                    None => {}
                    Some(Ok(msg)) => {
                        self.stats.frames_ok += 1;
                        self.handle(msg);
                    }
                    Some(Err(bridge::link::FrameError::Crc { .. })) => self.stats.crc_errors += 1,
                    Some(Err(_)) => self.stats.malformed += 1,
                }
            }
        }
    }

    fn handle(&mut self, msg: HostMessage) {
        let now = self.clock.now();
        self.last_host_frame = now;
        match msg {
            HostMessage::Hello { .. } => {
                self.send(&DeviceMessage::Hello {
                    version: VERSION,
                    buffer_capacity: BUFFER_CAPACITY as u8,
                    max_servos: MAX_SERVOS as u8,
                });
            }
            HostMessage::Config(config) => match validate(&config) {
                Ok(()) => self.configure(config),
                Err(why) => self.send(&DeviceMessage::ConfigRejected(why)),
            },
            HostMessage::Keyframe(kf) => {
                let playing = matches!(self.state, DeviceState::Holding | DeviceState::Playing);
                if !playing || kf.goals_ticks.len() != self.ids.len() {
                    self.stats.keyframes_dropped += 1;
                    return;
                }
                // Every keyframe re-anchors the host's clock, so drift never eats the margin.
                self.host_clock.observe(now, kf.host_time_us);
                if self.buffer.push(kf).is_err() {
                    self.stats.keyframes_dropped += 1;
                } else {
                    self.state = DeviceState::Playing;
                }
            }
            HostMessage::Torque { on } => self.torque(on),
            HostMessage::Heartbeat { host_time_us } => {
                if matches!(self.state, DeviceState::Playing) {
                    self.host_clock.observe(now, host_time_us);
                }
            }
        }
    }

    fn configure(&mut self, config: RobotConfig) {
        if self.bus.set_baud(config.baud).is_err() {
            self.send(&DeviceMessage::ConfigRejected(
                ConfigRejection::UnsupportedBaud { baud: config.baud },
            ));
            return;
        }
        let mut master = BusMaster::new(
            config.protocol,
            config.baud,
            config.goal_position,
            config.present_position,
            config.torque_enable,
        );
        self.ids = config.servos.iter().map(|s| s.id).collect();
        self.stats = LinkStats::default();
        self.buffer.clear();
        self.host_clock.reset();
        self.ease = None;
        if master.set_torque(&mut self.bus, &self.ids, false).is_err() {
            self.stats.bus_io_errors += 1;
        }
        // Start from where the servos are, so the speed limit applies from the first goal.
        self.positions = config.servos.iter().map(|s| s.safe_ticks).collect();
        self.faults.clear();
        let faults = &mut self.faults;
        let stats = &mut self.stats;
        master.read_positions(
            &mut self.bus,
            &mut self.clock,
            &self.ids,
            &mut self.positions,
            |id, f| note_fault(faults, stats, id, f),
        );
        self.goals = self.positions.clone();
        self.state = DeviceState::TorqueOff;
        self.next_tick = self.clock.now();
        let servos = config.servos.len() as u8;
        self.master = Some(master);
        self.config = Some(config);
        self.send(&DeviceMessage::ConfigAccepted { servos });
    }

    fn torque(&mut self, on: bool) {
        let Some(master) = self.master.as_mut() else {
            return;
        };
        self.buffer.clear();
        self.host_clock.reset();
        self.ease = None;
        if on {
            // Hold where the servos are now, not at goals from before torque went off.
            let faults = &mut self.faults;
            let stats = &mut self.stats;
            faults.clear();
            master.read_positions(
                &mut self.bus,
                &mut self.clock,
                &self.ids,
                &mut self.positions,
                |id, f| note_fault(faults, stats, id, f),
            );
            self.goals = self.positions.clone();
            if master
                .write_goals(&mut self.bus, &self.ids, &self.goals)
                .is_err()
            {
                self.stats.bus_io_errors += 1;
            }
        }
        if master.set_torque(&mut self.bus, &self.ids, on).is_err() {
            self.stats.bus_io_errors += 1;
        }
        self.state = if on {
            DeviceState::Holding
        } else {
            DeviceState::TorqueOff
        };
    }

    fn tick(&mut self, now: Micros, period: u64) {
        let Some(config) = self.config.as_ref() else {
            return;
        };
        let silent = now.since(self.last_host_frame);
        if matches!(self.state, DeviceState::Holding | DeviceState::Playing)
            && silent > u64::from(config.watchdog_ms) * 1000
        {
            self.state = DeviceState::Easing;
            self.buffer.clear();
            self.host_clock.reset();
            self.ease = Some(Ease {
                start: now,
                from: self.goals.clone(),
            });
        }
        let mut targets = [0i32; MAX_SERVOS];
        let n = self.goals.len();
        targets[..n].copy_from_slice(&self.goals);
        let mut ease_done = false;
        let write = match self.state {
            DeviceState::Playing => {
                let offset = self.host_clock.offset_us().unwrap_or(0);
                let t_host = now.0 as i64 - offset - i64::from(config.jitter_margin_us);
                if t_host >= 0 {
                    match self.buffer.sample(t_host as u64, &mut targets[..n]) {
                        Sample::Held => self.stats.underruns += 1,
                        Sample::Pending | Sample::Interpolated => {}
                    }
                }
                true
            }
            DeviceState::Easing => {
                let Some(ease) = self.ease.as_ref() else {
                    return;
                };
                let ease_us = u64::from(config.ease_ms) * 1000;
                // Count this tick in, so the first eased goal already moves.
                let into = (now.since(ease.start) + period).min(ease_us);
                for ((t, &from), servo) in targets.iter_mut().zip(&ease.from).zip(&config.servos) {
                    let d = i64::from(servo.safe_ticks) - i64::from(from);
                    let frac = if ease_us == 0 {
                        d
                    } else {
                        d * into as i64 / ease_us as i64
                    };
                    *t = (i64::from(from) + frac) as i32;
                }
                ease_done = into >= ease_us;
                true
            }
            _ => false,
        };
        if write {
            let mut limited = 0;
            for ((goal, &target), servo) in self.goals.iter_mut().zip(&targets).zip(&config.servos)
            {
                let (g, changed) = limit(servo, *goal, target, period);
                limited += u32::from(changed);
                *goal = g;
            }
            if self.state == DeviceState::Playing {
                self.stats.goals_limited += limited;
            }
            let at_safe = self
                .goals
                .iter()
                .zip(&config.servos)
                .all(|(&g, s)| g == s.safe_ticks.clamp(s.min_ticks, s.max_ticks));
            if let Some(master) = self.master.as_mut() {
                if master
                    .write_goals(&mut self.bus, &self.ids, &self.goals)
                    .is_err()
                {
                    self.stats.bus_io_errors += 1;
                }
                if self.state == DeviceState::Easing && ease_done && at_safe {
                    if master.set_torque(&mut self.bus, &self.ids, false).is_err() {
                        self.stats.bus_io_errors += 1;
                    }
                    self.state = DeviceState::Safe;
                    self.ease = None;
                }
            }
        }
        self.ticks = self.ticks.wrapping_add(1);
        let divider = u32::from(config.telemetry_divider.max(1));
        if self.ticks.is_multiple_of(divider) {
            self.report();
        }
    }

    fn report(&mut self) {
        let Some(master) = self.master.as_mut() else {
            return;
        };
        self.faults.clear();
        let faults = &mut self.faults;
        let stats = &mut self.stats;
        master.read_positions(
            &mut self.bus,
            &mut self.clock,
            &self.ids,
            &mut self.positions,
            |id, f| note_fault(faults, stats, id, f),
        );
        let telemetry = Telemetry {
            device_time_us: self.clock.now().0,
            state: self.state,
            positions_ticks: self.positions.clone(),
            faults: self.faults.clone(),
            buffer_level: self.buffer.len() as u8,
            buffer_capacity: BUFFER_CAPACITY as u8,
            stats: self.stats,
        };
        self.send(&DeviceMessage::Telemetry(telemetry));
    }

    fn send(&mut self, msg: &DeviceMessage) {
        // A message that does not fit cannot happen with MAX_SERVOS and MAX_FAULTS; a host
        // UART error only loses this frame, and the host sees the gap.
        if let Ok(n) = bridge::link::encode(msg, &mut self.tx) {
            let _ = self.host.write_all(&self.tx[..n]);
            let _ = self.host.flush();
        }
    }
}

fn note_fault(
    faults: &mut Vec<ServoFault, MAX_FAULTS>,
    stats: &mut LinkStats,
    id: u8,
    fault: ReadFault,
) {
    let kind = match fault {
        ReadFault::Servo(kind) => kind,
        ReadFault::Io(_) => {
            stats.bus_io_errors += 1;
            ServoFaultKind::Timeout
        }
    };
    let _ = faults.push(ServoFault { id, kind });
}

/// Check a configuration before driving anything with it.
pub fn validate(config: &RobotConfig) -> Result<(), ConfigRejection> {
    if config.servos.is_empty() {
        return Err(ConfigRejection::NoServos);
    }
    if config.bus_rate_hz == 0 || config.telemetry_divider == 0 {
        return Err(ConfigRejection::ZeroRate);
    }
    for span in [
        config.goal_position,
        config.present_position,
        config.torque_enable,
    ] {
        if !matches!(span.size, 1 | 2 | 4) {
            return Err(ConfigRejection::BadRegister);
        }
    }
    for (i, s) in config.servos.iter().enumerate() {
        if s.max_speed_ticks_per_s == 0 {
            return Err(ConfigRejection::ZeroRate);
        }
        if s.min_ticks > s.max_ticks || !(s.min_ticks..=s.max_ticks).contains(&s.safe_ticks) {
            return Err(ConfigRejection::BadLimits { id: s.id });
        }
        if config.servos[..i].iter().any(|o| o.id == s.id) {
            return Err(ConfigRejection::DuplicateId { id: s.id });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use bridge::link::{LinkProtocol, RegisterSpan, ServoConfig};

    fn config() -> RobotConfig {
        RobotConfig {
            protocol: LinkProtocol::Dxl2,
            baud: 1_000_000,
            bus_rate_hz: 200,
            telemetry_divider: 4,
            jitter_margin_us: 30_000,
            watchdog_ms: 200,
            ease_ms: 500,
            goal_position: RegisterSpan {
                address: 116,
                size: 4,
            },
            present_position: RegisterSpan {
                address: 132,
                size: 4,
            },
            torque_enable: RegisterSpan {
                address: 64,
                size: 1,
            },
            servos: [1u8, 2]
                .iter()
                .map(|&id| ServoConfig {
                    id,
                    min_ticks: 1000,
                    max_ticks: 3000,
                    max_speed_ticks_per_s: 4000,
                    safe_ticks: 2048,
                })
                .collect(),
        }
    }

    #[test]
    fn a_sound_config_passes() {
        assert_eq!(validate(&config()), Ok(()));
    }

    #[test]
    fn bad_configs_are_refused_with_the_reason() {
        let mut c = config();
        c.servos[1].id = 1;
        assert_eq!(validate(&c), Err(ConfigRejection::DuplicateId { id: 1 }));
        let mut c = config();
        c.servos[0].safe_ticks = 3001;
        assert_eq!(validate(&c), Err(ConfigRejection::BadLimits { id: 1 }));
        let mut c = config();
        c.bus_rate_hz = 0;
        assert_eq!(validate(&c), Err(ConfigRejection::ZeroRate));
        let mut c = config();
        c.goal_position.size = 3;
        assert_eq!(validate(&c), Err(ConfigRejection::BadRegister));
        let mut c = config();
        c.servos.clear();
        assert_eq!(validate(&c), Err(ConfigRejection::NoServos));
    }
}
