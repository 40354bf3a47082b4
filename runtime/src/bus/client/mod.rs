//! [`ProtocolBus`]: the [`ServoBus`] for Dynamixel 1.0/2.0 and Feetech servos over any
//! [`Transport`], with timeouts and retries. Packet layouts live in [`requests`].

mod requests;

use super::error::{BusError, ServoError};
use super::transport::{Transport, wire_time};
use super::wire::WireDecoder;
use super::{Goal, PingInfo, Reading, ServoBus};
use bridge::control_table::{self, Register, ServoModel, names};
use bridge::{Protocol, ServoId, Ticks, dxl2};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// How often and how long to wait for a reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetryPolicy {
    /// Tries per request (1 = no retry).
    pub attempts: u32,
    /// Wait for a reply beyond its wire time.
    pub timeout: Duration,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        RetryPolicy {
            attempts: 3,
            timeout: Duration::from_millis(20),
        }
    }
}

/// How [`ServoBus::read_positions`] reads many servos.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReadMode {
    /// SYNC_READ (Protocol 2.0, Feetech): one request, one reply per servo.
    #[default]
    Sync,
    /// FAST_SYNC_READ (Protocol 2.0, recent firmware): one request, one combined reply.
    FastSync,
    /// One READ per servo (the only way on Dynamixel Protocol 1.0).
    Individual,
}

/// Settings of a [`ProtocolBus`].
#[derive(Debug, Clone, Copy)]
pub struct BusConfig {
    /// The protocol on the wire.
    pub protocol: Protocol,
    /// Timeouts and retries.
    pub retry: RetryPolicy,
    /// How positions are read.
    pub read_mode: ReadMode,
    /// Model assumed for servos that were neither pinged nor added.
    pub default_model: Option<&'static ServoModel>,
}

impl BusConfig {
    /// Defaults for `protocol`.
    pub fn new(protocol: Protocol) -> Self {
        BusConfig {
            protocol,
            retry: RetryPolicy::default(),
            read_mode: if protocol == Protocol::Dxl1 {
                ReadMode::Individual
            } else {
                ReadMode::Sync
            },
            default_model: None,
        }
    }
}

/// Counters of a bus's traffic.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BusStats {
    /// Requests sent (retries included).
    pub requests: u64,
    /// Retries after a timeout or a corrupted reply.
    pub retries: u64,
    /// Goals clamped into a servo's limits before sending.
    pub clamped_goals: u64,
    /// Replies carrying the Protocol 2.0 hardware alert (read `hardware_error_status`).
    pub alerts: u64,
}

#[derive(Debug, Clone, Copy)]
struct ServoEntry {
    model: &'static ServoModel,
    min: Ticks,
    max: Ticks,
}

impl ServoEntry {
    fn new(model: &'static ServoModel) -> Self {
        ServoEntry {
            model,
            min: Ticks(model.position.min_tick),
            max: Ticks(model.position.max_tick),
        }
    }
}

/// A status packet's parameters, copied out of the decoder: the error byte, then the data.
#[derive(Debug, Default)]
struct Reply {
    raw: Vec<u8>,
}

impl Reply {
    fn error(&self) -> u8 {
        self.raw.first().copied().unwrap_or(0)
    }

    fn data(&self) -> &[u8] {
        self.raw.get(1..).unwrap_or(&[])
    }
}

/// A servo bus speaking one protocol over a transport.
#[derive(Debug)]
pub struct ProtocolBus<T> {
    transport: T,
    config: BusConfig,
    servos: BTreeMap<ServoId, ServoEntry>,
    decoder: WireDecoder,
    tx: Vec<u8>,
    rx: Vec<u8>,
    reply: Reply,
    stats: BusStats,
}

/// Upper bound of one request packet.
const TX_CAPACITY: usize = 2048;

impl<T: Transport> ProtocolBus<T> {
    /// A bus over `transport` with `config`.
    pub fn new(transport: T, config: BusConfig) -> Self {
        ProtocolBus {
            transport,
            config,
            servos: BTreeMap::new(),
            decoder: WireDecoder::new(config.protocol),
            tx: vec![0; TX_CAPACITY],
            rx: vec![0; 1024],
            reply: Reply {
                raw: Vec::with_capacity(2048),
            },
            stats: BusStats::default(),
        }
    }

    /// Declare a servo's model without pinging it (from a robot file).
    pub fn add_servo(&mut self, id: ServoId, model: &'static ServoModel) {
        self.servos.insert(id, ServoEntry::new(model));
    }

    /// Narrow the goals a servo may be sent; every goal is clamped into `min..=max`.
    pub fn set_goal_limits(&mut self, id: ServoId, min: Ticks, max: Ticks) -> Result<(), BusError> {
        let entry = self.entry(id)?;
        let (lo, hi) = (
            Ticks(entry.model.position.min_tick),
            Ticks(entry.model.position.max_tick),
        );
        let entry = self.servos.entry(id).or_insert(entry);
        entry.min = min.clamp(lo, hi);
        entry.max = max.clamp(entry.min, hi);
        Ok(())
    }

    /// Change timeouts and retries.
    pub fn set_retry(&mut self, retry: RetryPolicy) {
        self.config.retry = retry;
    }

    /// Change how positions are read.
    pub fn set_read_mode(&mut self, mode: ReadMode) {
        self.config.read_mode = mode;
    }

    /// Traffic counters.
    pub fn stats(&self) -> BusStats {
        self.stats
    }

    /// The configuration.
    pub fn config(&self) -> &BusConfig {
        &self.config
    }

    /// The transport underneath.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    fn entry(&self, id: ServoId) -> Result<ServoEntry, BusError> {
        self.servos
            .get(&id)
            .copied()
            .or(self.config.default_model.map(ServoEntry::new))
            .ok_or(BusError::UnknownModel { id })
    }

    fn register(
        &self,
        id: ServoId,
        name: &'static str,
    ) -> Result<(ServoEntry, &'static Register), BusError> {
        let entry = self.entry(id)?;
        let reg = entry
            .model
            .register(name)
            .ok_or_else(|| BusError::Unexpected {
                id,
                reason: format!("{} has no {name} register", entry.model.name),
            })?;
        Ok((entry, reg))
    }

    fn timeout_for(&self, tx: usize, rx: usize, servos: usize) -> Duration {
        // Each replying servo may wait its return delay (up to 508 µs) before answering.
        self.config.retry.timeout
            + wire_time(tx + rx, self.transport.baud())
            + Duration::from_micros(508) * servos as u32
    }

    fn send(&mut self, len: usize) -> Result<(), BusError> {
        self.transport.discard_input()?;
        self.decoder.clear();
        self.stats.requests += 1;
        self.transport.send(&self.tx[..len])?;
        Ok(())
    }

    /// Wait for the next status packet from `id` until `deadline`.
    fn receive(
        &mut self,
        id: ServoId,
        deadline: Instant,
        timeout: Duration,
    ) -> Result<(), BusError> {
        loop {
            if self.decode_one(id)? {
                return Ok(());
            }
            let now = Instant::now();
            let remaining = deadline.saturating_duration_since(now);
            if remaining.is_zero() {
                return Err(BusError::Timeout { id, timeout });
            }
            let n = self.transport.recv(&mut self.rx, remaining)?;
            if n == 0 {
                return Err(BusError::Timeout { id, timeout });
            }
            let mut off = 0;
            while off < n {
                off += self.decoder.push(&self.rx[off..n]);
                // A full decoder makes room by decoding; a complete reply may already be there.
                if off < n && self.decode_one(id)? {
                    return Ok(());
                }
            }
        }
    }

    /// Decode buffered bytes; true once a status packet from `id` is in `self.reply`.
    fn decode_one(&mut self, id: ServoId) -> Result<bool, BusError> {
        loop {
            match self.next_status() {
                None => return Ok(false),
                Some(Err(source)) => return Err(BusError::Corrupt { id, source }),
                Some(Ok(from)) if from == id.0 || id.is_broadcast() => return Ok(true),
                Some(Ok(_)) => {}
            }
        }
    }

    /// Decode the next buffered status packet into `self.reply` and give its sender's id;
    /// `None` until more bytes come.
    fn next_status(&mut self) -> Option<Result<u8, bridge::DecodeError>> {
        let v2 = self.config.protocol == Protocol::Dxl2;
        loop {
            let f = match self.decoder.next_frame()? {
                Err(source) => return Some(Err(source)),
                Ok(f) => f,
            };
            // Protocol 2.0 instruction packets are our own echo on adapters that loop TX back.
            if v2 && (f.code != dxl2::instruction::code::STATUS || f.params.is_empty()) {
                continue;
            }
            // Keep the error byte first: Protocol 2.0 carries it in the parameters,
            // Protocol 1.0 in the code position.
            let raw = &mut self.reply.raw;
            raw.clear();
            if !v2 {
                raw.push(f.code);
            }
            raw.extend_from_slice(f.params);
            return Some(Ok(f.id));
        }
    }

    /// The last reply as a position reading of register `reg`.
    fn reading(&self, reg: &Register) -> Reading {
        let byte = self.reply.error();
        let error = (byte != 0).then(|| ServoError::from_byte(self.config.protocol, byte));
        reading_of(reg, self.config.protocol, self.reply.data(), error)
    }

    /// Move the buffered replies from servos in `ids` into `out` (first reply per servo);
    /// returns how many were filled. A damaged reply leaves its servo missing.
    fn take_readings(&mut self, reg: &Register, ids: &[ServoId], out: &mut [Reading]) -> usize {
        let mut filled = 0;
        while let Some(next) = self.next_status() {
            let Ok(from) = next else { continue };
            if let Some(i) = ids.iter().position(|id| id.0 == from)
                && out[i] == Reading::Missing
            {
                self.note_alert();
                out[i] = self.reading(reg);
                filled += 1;
            }
        }
        filled
    }

    /// Send one (FAST_)SYNC_READ of `reg` from `ids`; how long its replies may take.
    fn send_sync_read(
        &mut self,
        reg: &Register,
        ids: &[ServoId],
        fast: bool,
    ) -> Result<Duration, BusError> {
        let size = reg.size as usize;
        let len = requests::sync_read(
            self.config.protocol,
            &mut self.tx,
            reg.address,
            size,
            ids,
            fast,
        )?;
        self.send(len)?;
        Ok(self.timeout_for(len, ids.len() * (size + 12), ids.len()))
    }

    /// One SYNC_READ of `reg`, collecting whichever servos answer before the deadline.
    fn sync_read_each(
        &mut self,
        reg: &Register,
        ids: &[ServoId],
        out: &mut [Reading],
    ) -> Result<(), BusError> {
        let timeout = self.send_sync_read(reg, ids, false)?;
        let deadline = Instant::now() + timeout;
        let mut waiting = ids.len();
        loop {
            waiting -= self.take_readings(reg, ids, out);
            if waiting == 0 {
                return Ok(());
            }
            // Past the deadline this still takes what has already arrived.
            let remaining = deadline.saturating_duration_since(Instant::now());
            let n = self.transport.recv(&mut self.rx, remaining)?;
            if n == 0 {
                return Ok(());
            }
            let mut off = 0;
            while off < n {
                off += self.decoder.push(&self.rx[off..n]);
                // A full decoder makes room by decoding.
                if off < n {
                    waiting -= self.take_readings(reg, ids, out);
                }
            }
        }
    }

    /// One FAST_SYNC_READ of `reg`: one combined reply, so a lost one loses every servo.
    fn fast_sync_read_each(
        &mut self,
        reg: &Register,
        ids: &[ServoId],
        out: &mut [Reading],
    ) -> Result<(), BusError> {
        let size = reg.size as usize;
        let timeout = self.send_sync_read(reg, ids, true)?;
        match self.receive(ServoId::BROADCAST, Instant::now() + timeout, timeout) {
            Ok(()) => {}
            Err(e) if e.is_retryable() => return Ok(()),
            Err(e) => return Err(e),
        }
        let frame = dxl2::Frame {
            id: ServoId::BROADCAST.0,
            instruction: dxl2::instruction::code::STATUS,
            params: &self.reply.raw,
        };
        let Ok(reply) = dxl2::FastSyncReply::parse(&frame, size as u16) else {
            return Ok(());
        };
        for (id, error, data) in reply.entries() {
            let Some(i) = ids.iter().position(|&x| x == id) else {
                continue;
            };
            if error.alert() {
                self.stats.alerts += 1;
            }
            let error = (!error.is_ok()).then_some(ServoError::Dxl2(error));
            out[i] = reading_of(reg, self.config.protocol, data, error);
        }
        Ok(())
    }

    /// One READ of `reg` from one servo (Protocol 1.0 has no sync read).
    fn read_reading(&mut self, reg: &Register, id: ServoId) -> Result<Reading, BusError> {
        let size = reg.size as usize;
        let len = requests::read(self.config.protocol, &mut self.tx, id, reg.address, size)?;
        self.send(len)?;
        let timeout = self.timeout_for(len, size + 12, 1);
        match self.receive(id, Instant::now() + timeout, timeout) {
            Ok(()) => {
                self.note_alert();
                Ok(self.reading(reg))
            }
            Err(e) if e.is_retryable() => Ok(Reading::Missing),
            Err(e) => Err(e),
        }
    }

    /// The servo error in the last reply, if it is more than a hardware alert.
    fn check_reply_error(&self, id: ServoId) -> Result<(), BusError> {
        if self.reply.error() == 0 {
            return Ok(());
        }
        let error = ServoError::from_byte(self.config.protocol, self.reply.error());
        if error.is_alert_only() {
            return Ok(());
        }
        Err(BusError::Servo { id, error })
    }

    fn note_alert(&mut self) {
        if self.config.protocol == Protocol::Dxl2
            && self.reply.error() & dxl2::StatusError::ALERT != 0
        {
            self.stats.alerts += 1;
        }
    }

    fn with_retry<R>(
        &mut self,
        mut op: impl FnMut(&mut Self) -> Result<R, BusError>,
    ) -> Result<R, BusError> {
        let mut attempt = 1;
        loop {
            match op(self) {
                Err(e) if e.is_retryable() && attempt < self.config.retry.attempts => {
                    attempt += 1;
                    self.stats.retries += 1;
                }
                other => return other,
            }
        }
    }

    /// Send the request in `tx[..len]` and wait for `id`'s status packet.
    fn request(&mut self, len: usize, id: ServoId, expect_data: usize) -> Result<(), BusError> {
        self.send(len)?;
        let timeout = self.timeout_for(len, expect_data + 12, 1);
        self.receive(id, Instant::now() + timeout, timeout)?;
        self.note_alert();
        self.check_reply_error(id)
    }

    fn read_once(&mut self, id: ServoId, address: u16, out: &mut [u8]) -> Result<(), BusError> {
        let len = requests::read(self.config.protocol, &mut self.tx, id, address, out.len())?;
        self.request(len, id, out.len())?;
        if self.reply.data().len() != out.len() {
            return Err(BusError::Unexpected {
                id,
                reason: format!(
                    "asked for {} bytes, got {}",
                    out.len(),
                    self.reply.data().len()
                ),
            });
        }
        out.copy_from_slice(self.reply.data());
        Ok(())
    }

    /// SYNC_READ (or FAST_SYNC_READ) `length` bytes at `address` from `ids`, into `out` (ids x length).
    pub fn sync_read(
        &mut self,
        address: u16,
        length: usize,
        ids: &[ServoId],
        out: &mut [u8],
        fast: bool,
    ) -> Result<(), BusError> {
        if out.len() != ids.len() * length {
            return Err(BusError::Encode(format!(
                "sync read of {} servos x {length} bytes needs {} bytes of output, got {}",
                ids.len(),
                ids.len() * length,
                out.len()
            )));
        }
        if ids.is_empty() {
            return Ok(());
        }
        self.with_retry(|bus| bus.sync_read_once(address, length, ids, out, fast))
    }

    fn sync_read_once(
        &mut self,
        address: u16,
        length: usize,
        ids: &[ServoId],
        out: &mut [u8],
        fast: bool,
    ) -> Result<(), BusError> {
        let protocol = self.config.protocol;
        let len = requests::sync_read(protocol, &mut self.tx, address, length, ids, fast)?;
        self.send(len)?;
        let timeout = self.timeout_for(len, ids.len() * (length + 12), ids.len());
        let deadline = Instant::now() + timeout;
        if fast {
            self.receive(ServoId::BROADCAST, deadline, timeout)?;
            return self.unpack_fast_sync(length, ids, out);
        }
        for (i, &id) in ids.iter().enumerate() {
            self.receive(id, deadline, timeout)?;
            self.note_alert();
            self.check_reply_error(id)?;
            if self.reply.data().len() != length {
                return Err(BusError::Unexpected {
                    id,
                    reason: format!(
                        "sync read asked for {length} bytes, got {}",
                        self.reply.data().len()
                    ),
                });
            }
            out[i * length..(i + 1) * length].copy_from_slice(self.reply.data());
        }
        Ok(())
    }

    fn unpack_fast_sync(
        &mut self,
        length: usize,
        ids: &[ServoId],
        out: &mut [u8],
    ) -> Result<(), BusError> {
        let frame = dxl2::Frame {
            id: ServoId::BROADCAST.0,
            instruction: dxl2::instruction::code::STATUS,
            params: &self.reply.raw,
        };
        let reply = dxl2::FastSyncReply::parse(&frame, length as u16).map_err(|e| {
            BusError::Unexpected {
                id: ServoId::BROADCAST,
                reason: format!("fast sync read reply: {e}"),
            }
        })?;
        let mut seen = 0;
        for (slot, (id, error, data)) in reply.entries().enumerate() {
            let Some(&want) = ids.get(slot) else { break };
            if id != want {
                return Err(BusError::Unexpected {
                    id: want,
                    reason: format!("fast sync read slot {slot} holds servo {id}"),
                });
            }
            let err = ServoError::Dxl2(error);
            if error.alert() {
                self.stats.alerts += 1;
            }
            if !error.is_ok() && !err.is_alert_only() {
                return Err(BusError::Servo { id, error: err });
            }
            out[slot * length..(slot + 1) * length].copy_from_slice(data);
            seen += 1;
        }
        if seen != ids.len() {
            let missing = ids[seen];
            return Err(BusError::Timeout {
                id: missing,
                timeout: self.config.retry.timeout,
            });
        }
        Ok(())
    }

    /// SYNC_WRITE the same register block of many servos (no replies).
    pub fn sync_write(
        &mut self,
        address: u16,
        length: usize,
        entries: &[(ServoId, &[u8])],
    ) -> Result<(), BusError> {
        if entries.is_empty() {
            return Ok(());
        }
        let len = requests::sync_write(
            self.config.protocol,
            &mut self.tx,
            address,
            length,
            entries.iter().copied(),
        )?;
        self.send(len)
    }

    /// Write without waiting for a reply (broadcast, or servos whose status return level is 0).
    pub fn write_no_reply(
        &mut self,
        id: ServoId,
        address: u16,
        data: &[u8],
    ) -> Result<(), BusError> {
        let len = requests::write(self.config.protocol, &mut self.tx, id, address, data)?;
        self.send(len)
    }

    fn ping_once(&mut self, id: ServoId) -> Result<PingInfo, BusError> {
        let protocol = self.config.protocol;
        let len = requests::ping(protocol, &mut self.tx, id)?;
        self.request(len, id, 3)?;
        if protocol == Protocol::Dxl2 {
            let d = self.reply.data();
            if d.len() != 3 {
                return Err(BusError::Unexpected {
                    id,
                    reason: format!("ping reply carries {} bytes, expected 3", d.len()),
                });
            }
            let model_number = u16::from_le_bytes([d[0], d[1]]);
            return Ok(PingInfo {
                id,
                model_number,
                firmware: Some(d[2]),
                model: control_table::model_by_number(protocol, model_number),
            });
        }
        // Protocol 1.0 and Feetech: PING carries nothing, the model is in the control table.
        let (address, size, fw_at, model_at) = match protocol {
            Protocol::Dxl1 => (0u16, 3usize, 2usize, 0usize),
            _ => (0, 5, 0, 3),
        };
        let mut buf = [0u8; 5];
        self.read_once(id, address, &mut buf[..size])?;
        let pair = [buf[model_at], buf[model_at + 1]];
        let model_number = match protocol.byte_order() {
            bridge::ByteOrder::Little => u16::from_le_bytes(pair),
            bridge::ByteOrder::Big => u16::from_be_bytes(pair),
        };
        Ok(PingInfo {
            id,
            model_number,
            firmware: Some(buf[fw_at]),
            model: control_table::model_by_number(protocol, model_number),
        })
    }
}

/// A reply's `data` and error bits as a position reading of register `reg`: a position
/// where the data decodes, else the error bits, else nothing.
fn reading_of(
    reg: &Register,
    protocol: Protocol,
    data: &[u8],
    error: Option<ServoError>,
) -> Reading {
    match reg.decode(data, protocol.byte_order()) {
        Ok(v) if data.len() == reg.size as usize => Reading::Position {
            ticks: Ticks(v),
            error,
        },
        _ => error.map_or(Reading::Missing, Reading::Refused),
    }
}

impl<T: Transport> ServoBus for ProtocolBus<T> {
    fn protocol(&self) -> Protocol {
        self.config.protocol
    }

    fn ping(&mut self, id: ServoId) -> Result<PingInfo, BusError> {
        let info = self.with_retry(|bus| bus.ping_once(id))?;
        if let Some(model) = info.model {
            let entry = self.servos.entry(id).or_insert(ServoEntry::new(model));
            if entry.model.model_number != model.model_number {
                *entry = ServoEntry::new(model);
            }
        }
        Ok(info)
    }

    fn model(&self, id: ServoId) -> Option<&'static ServoModel> {
        self.entry(id).ok().map(|e| e.model)
    }

    fn read(&mut self, id: ServoId, address: u16, out: &mut [u8]) -> Result<(), BusError> {
        self.with_retry(|bus| bus.read_once(id, address, out))
    }

    fn write(&mut self, id: ServoId, address: u16, data: &[u8]) -> Result<(), BusError> {
        if id.is_broadcast() {
            return self.write_no_reply(id, address, data);
        }
        self.with_retry(|bus| {
            let len = requests::write(bus.config.protocol, &mut bus.tx, id, address, data)?;
            bus.request(len, id, 0)
        })
    }

    fn write_goals(&mut self, goals: &[Goal]) -> Result<(), BusError> {
        let Some(first) = goals.first() else {
            return Ok(());
        };
        let (_, reg) = self.register(first.id, names::GOAL_POSITION)?;
        let order = self.config.protocol.byte_order();
        let size = reg.size as usize;
        // Entries are laid out in a fixed stack buffer: no allocation on the real-time path.
        let mut values = [0u8; 253 * 4];
        if goals.len() > 253 {
            return Err(BusError::Encode(format!(
                "{} goals exceed one sync write",
                goals.len()
            )));
        }
        for (i, goal) in goals.iter().enumerate() {
            let (entry, r) = self.register(goal.id, names::GOAL_POSITION)?;
            if r.address != reg.address || r.size != reg.size {
                return Err(BusError::Encode(format!(
                    "servo {} keeps goal_position at {}/{} bytes, servo {} at {}/{}: one sync write cannot mix them",
                    goal.id, r.address, r.size, first.id, reg.address, reg.size
                )));
            }
            let safe = goal.position.clamp(entry.min, entry.max);
            if safe != goal.position {
                self.stats.clamped_goals += 1;
            }
            r.encode(safe.0, order, &mut values[i * size..(i + 1) * size])
                .map_err(|e| BusError::Encode(format!("goal for servo {}: {e}", goal.id)))?;
        }
        let entries = goals
            .iter()
            .zip(values.chunks_exact(size))
            .map(|(g, v)| (g.id, v));
        let len = requests::sync_write(
            self.config.protocol,
            &mut self.tx,
            reg.address,
            size,
            entries,
        )?;
        self.send(len)
    }

    fn read_positions(&mut self, ids: &[ServoId], out: &mut [Ticks]) -> Result<(), BusError> {
        if ids.len() != out.len() {
            return Err(BusError::Encode(format!(
                "{} ids but {} outputs",
                ids.len(),
                out.len()
            )));
        }
        let Some(&first) = ids.first() else {
            return Ok(());
        };
        let (_, reg) = self.register(first, names::PRESENT_POSITION)?;
        let size = reg.size as usize;
        let order = self.config.protocol.byte_order();
        let mut raw = [0u8; 253 * 4];
        if ids.len() > 253 {
            return Err(BusError::Encode(format!(
                "{} servos exceed one sync read",
                ids.len()
            )));
        }
        let raw = &mut raw[..ids.len() * size];
        match (self.config.read_mode, self.config.protocol) {
            (ReadMode::FastSync, Protocol::Dxl2) => {
                self.sync_read(reg.address, size, ids, raw, true)?
            }
            (
                ReadMode::FastSync | ReadMode::Sync,
                Protocol::Dxl2 | Protocol::Sts | Protocol::Scs,
            ) => self.sync_read(reg.address, size, ids, raw, false)?,
            _ => {
                for (i, &id) in ids.iter().enumerate() {
                    self.read(id, reg.address, &mut raw[i * size..(i + 1) * size])?;
                }
            }
        }
        for (i, slot) in out.iter_mut().enumerate() {
            let v = reg
                .decode(&raw[i * size..(i + 1) * size], order)
                .map_err(|e| BusError::Encode(e.to_string()))?;
            *slot = Ticks(v);
        }
        Ok(())
    }

    fn read_each(&mut self, ids: &[ServoId], out: &mut [Reading]) -> Result<(), BusError> {
        if ids.len() != out.len() {
            return Err(BusError::Encode(format!(
                "{} ids but {} outputs",
                ids.len(),
                out.len()
            )));
        }
        out.fill(Reading::Missing);
        let Some(&first) = ids.first() else {
            return Ok(());
        };
        if ids.len() > 253 {
            return Err(BusError::Encode(format!(
                "{} servos exceed one sync read",
                ids.len()
            )));
        }
        let (_, reg) = self.register(first, names::PRESENT_POSITION)?;
        match (self.config.read_mode, self.config.protocol) {
            (ReadMode::FastSync, Protocol::Dxl2) => self.fast_sync_read_each(reg, ids, out),
            (
                ReadMode::FastSync | ReadMode::Sync,
                Protocol::Dxl2 | Protocol::Sts | Protocol::Scs,
            ) => self.sync_read_each(reg, ids, out),
            _ => {
                for (slot, &id) in out.iter_mut().zip(ids) {
                    *slot = self.read_reading(reg, id)?;
                }
                Ok(())
            }
        }
    }

    fn set_torque(&mut self, ids: &[ServoId], on: bool) -> Result<(), BusError> {
        let Some(&first) = ids.first() else {
            return Ok(());
        };
        let (_, reg) = self.register(first, names::TORQUE_ENABLE)?;
        let value = [u8::from(on)];
        let entries: Vec<(ServoId, &[u8])> = ids.iter().map(|&id| (id, &value[..])).collect();
        self.sync_write(reg.address, 1, &entries)
    }
}
