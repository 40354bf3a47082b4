//! Firmware in the loop on the host: the real firmware core (`pamd-firmware`) built for the
//! host, wired to simulated peripherals on one virtual microsecond clock.
//!
//! - the host link is an in-memory byte pipe (the Pico's USB CDC port is far faster than
//!   the servo bus, so it takes no wire time here);
//! - the servo UART feeds a [`SimBus`] byte for byte, taking each packet's wire time at the
//!   bus baud, and counts any byte written while the direction pin is released or any
//!   release before the transmission completed;
//! - [`FilPort`] is the host's [`LinkPort`]: while the host waits for bytes it runs the
//!   firmware's `poll` and jumps the clock to the firmware's next tick.
//!
#![allow(dead_code)]

use bridge::link::{FrameDecoder, HostMessage};
use firmware::{Firmware, HalfDuplex, Micros, Monotonic, SetBaud, UnsupportedBaud};
use pamd::bus::link::{LinkBus, LinkPort};
use pamd::bus::sim::{Reply, SimBus};
use pamd::bus::transport::{Transport, wire_time};
use pamd::playback::LoopClock;
use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::convert::Infallible;
use std::io;
use std::rc::Rc;
use std::time::Duration;

/// CPU time one read of the firmware's timer stands for, µs (keeps busy-wait loops finite).
pub const TIMER_READ_US: u64 = 1;

/// The shared virtual clock, µs.
#[derive(Debug, Clone, Default)]
pub struct VirtualTime(Rc<Cell<u64>>);

impl VirtualTime {
    /// Now.
    pub fn now(&self) -> Duration {
        Duration::from_micros(self.0.get())
    }

    fn us(&self) -> u64 {
        self.0.get()
    }

    /// Move to `us` unless time is already past it.
    pub fn set_us(&self, us: u64) {
        self.0.set(self.0.get().max(us));
    }
}

/// The firmware's clock: the virtual clock seen through a crystal `ppm` fast (negative:
/// slow), as an MCU's drifts from the host's.
#[derive(Debug)]
pub struct SimTimer {
    /// The host's time.
    pub time: VirtualTime,
    /// How fast the MCU's clock runs against the host's, parts per million.
    pub ppm: f64,
}

/// The MCU's reading at host time `host_us` on a crystal `ppm` fast.
fn device_us(host_us: u64, ppm: f64) -> u64 {
    (host_us as f64 * (1.0 + ppm * 1e-6)) as u64
}

/// The host time at which an MCU `ppm` fast reads `device_us`.
fn host_us(device_us: u64, ppm: f64) -> u64 {
    (device_us as f64 / (1.0 + ppm * 1e-6)).ceil() as u64
}

impl Monotonic for SimTimer {
    fn now(&mut self) -> Micros {
        let t = self.time.us() + TIMER_READ_US;
        self.time.set_us(t);
        Micros(device_us(t, self.ppm))
    }
}

/// The servo wire: a simulated bus, bytes in flight and the direction pin.
#[derive(Debug)]
pub struct Wire {
    /// The simulated servos.
    pub bus: SimBus,
    time: VirtualTime,
    tx: Vec<u8>,
    in_flight: VecDeque<Reply>,
    rx: VecDeque<u8>,
    transmitting: bool,
    /// Bytes written while the direction pin was released (they never reach the wire).
    pub bytes_without_direction: usize,
    /// Times the pin was released before the written bytes were flushed.
    pub released_early: usize,
    /// Bytes of replies on the wire while the firmware transmitted (collisions).
    pub collided_bytes: usize,
    /// Packets transmitted.
    pub packets: usize,
}

impl Wire {
    fn deliver_due(&mut self) {
        let now = self.time.now();
        while let Some(r) = self.in_flight.front() {
            if r.ready_at > now {
                break;
            }
            let r = self.in_flight.pop_front().expect("front exists");
            if self.transmitting {
                self.collided_bytes += r.bytes.len();
            } else {
                self.rx.extend(r.bytes);
            }
        }
    }
}

/// The servo UART the firmware drives.
#[derive(Debug, Clone)]
pub struct SimServoUart(pub Rc<RefCell<Wire>>);

/// The transceiver's direction pin.
#[derive(Debug, Clone)]
pub struct SimDirection(pub Rc<RefCell<Wire>>);

impl firmware::embedded_io::ErrorType for SimServoUart {
    type Error = Infallible;
}

impl firmware::embedded_io::Write for SimServoUart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        let mut w = self.0.borrow_mut();
        if w.transmitting {
            w.tx.extend_from_slice(buf);
        } else {
            w.bytes_without_direction += buf.len();
        }
        Ok(buf.len())
    }

    /// Transmission complete: the packet has taken its wire time and reached the servos.
    fn flush(&mut self) -> Result<(), Infallible> {
        let mut w = self.0.borrow_mut();
        if w.tx.is_empty() {
            return Ok(());
        }
        let bytes = std::mem::take(&mut w.tx);
        let start = w.time.now();
        let end = start + wire_time(bytes.len(), w.bus.baud());
        // A reply still on the wire while this packet goes out collides with it.
        let baud = w.bus.baud();
        let collided: usize = w
            .in_flight
            .iter()
            .filter(|r| r.ready_at > start && r.ready_at - wire_time(r.bytes.len(), baud) < end)
            .map(|r| r.bytes.len())
            .sum();
        w.collided_bytes += collided;
        w.time.set_us(end.as_micros() as u64);
        let replies = w.bus.receive(&bytes, end);
        w.in_flight.extend(replies);
        w.packets += 1;
        Ok(())
    }
}

impl firmware::embedded_io::ReadReady for SimServoUart {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        let mut w = self.0.borrow_mut();
        w.deliver_due();
        Ok(!w.rx.is_empty())
    }
}

impl firmware::embedded_io::Read for SimServoUart {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let mut w = self.0.borrow_mut();
        w.deliver_due();
        let n = buf.len().min(w.rx.len());
        for (slot, b) in buf.iter_mut().zip(w.rx.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }
}

impl SetBaud for SimServoUart {
    /// The simulated servos run at one baud: any other is a configuration error.
    fn set_baud(&mut self, bits_per_s: u32) -> Result<(), UnsupportedBaud> {
        if bits_per_s == self.0.borrow().bus.baud() {
            Ok(())
        } else {
            Err(UnsupportedBaud)
        }
    }
}

impl firmware::embedded_hal::digital::ErrorType for SimDirection {
    type Error = Infallible;
}

impl firmware::embedded_hal::digital::OutputPin for SimDirection {
    fn set_low(&mut self) -> Result<(), Infallible> {
        let mut w = self.0.borrow_mut();
        if !w.tx.is_empty() {
            w.released_early += 1;
            w.tx.clear();
        }
        w.transmitting = false;
        Ok(())
    }

    fn set_high(&mut self) -> Result<(), Infallible> {
        let mut w = self.0.borrow_mut();
        w.deliver_due();
        w.transmitting = true;
        Ok(())
    }
}

/// The host link: bytes each way.
#[derive(Debug, Default)]
pub struct Pipe {
    to_device: VecDeque<u8>,
    to_host: VecDeque<u8>,
}

/// The firmware's end of the host link.
#[derive(Debug, Clone)]
pub struct DeviceEnd(pub Rc<RefCell<Pipe>>);

impl firmware::embedded_io::ErrorType for DeviceEnd {
    type Error = Infallible;
}

impl firmware::embedded_io::ReadReady for DeviceEnd {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        Ok(!self.0.borrow().to_device.is_empty())
    }
}

impl firmware::embedded_io::Read for DeviceEnd {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let mut p = self.0.borrow_mut();
        let n = buf.len().min(p.to_device.len());
        for (slot, b) in buf.iter_mut().zip(p.to_device.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }
}

impl firmware::embedded_io::Write for DeviceEnd {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        self.0.borrow_mut().to_host.extend(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

/// The firmware core on simulated peripherals.
pub type SimFirmware = Firmware<DeviceEnd, SimServoUart, SimDirection, SimTimer>;

/// A keyframe as the host sent it: host time of sending, and the message.
#[derive(Debug, Clone)]
pub struct SentFrame {
    /// Virtual time it was sent.
    pub at: Duration,
    /// What was sent.
    pub message: HostMessage,
}

/// The host's port to the firmware in the loop.
#[derive(Debug)]
pub struct FilPort {
    /// The firmware.
    pub firmware: SimFirmware,
    /// The servo wire, to inspect.
    pub wire: Rc<RefCell<Wire>>,
    pipe: Rc<RefCell<Pipe>>,
    time: VirtualTime,
    ppm: f64,
    spy: FrameDecoder,
    /// Every message the host sent, decoded back.
    pub sent: Vec<SentFrame>,
    /// Bytes the host sent.
    pub bytes_sent: usize,
}

impl Wire {
    /// A wire to `bus` whose packets take their wire time on `time`.
    pub fn new(bus: SimBus, time: VirtualTime) -> Rc<RefCell<Wire>> {
        Rc::new(RefCell::new(Wire {
            bus,
            time,
            tx: Vec::new(),
            in_flight: VecDeque::new(),
            rx: VecDeque::new(),
            transmitting: false,
            bytes_without_direction: 0,
            released_early: 0,
            collided_bytes: 0,
            packets: 0,
        }))
    }
}

impl FilPort {
    /// Firmware driving `bus`, the clock at zero.
    pub fn new(bus: SimBus) -> Self {
        Self::drifting(bus, 0.0)
    }

    /// [`FilPort::new`] with the MCU's clock `ppm` fast against the host's.
    pub fn drifting(bus: SimBus, ppm: f64) -> Self {
        let time = VirtualTime::default();
        let wire = Wire::new(bus, time.clone());
        let pipe = Rc::new(RefCell::new(Pipe::default()));
        let firmware = Firmware::new(
            DeviceEnd(Rc::clone(&pipe)),
            HalfDuplex::new(
                SimServoUart(Rc::clone(&wire)),
                SimDirection(Rc::clone(&wire)),
            ),
            SimTimer {
                time: time.clone(),
                ppm,
            },
        );
        FilPort {
            firmware,
            wire,
            pipe,
            time,
            ppm,
            spy: FrameDecoder::new(),
            sent: Vec::new(),
            bytes_sent: 0,
        }
    }

    /// Virtual time now.
    pub fn time(&self) -> Duration {
        self.time.now()
    }

    /// Run the firmware until virtual time `until`, or until it has bytes for the host if
    /// `stop_on_reply`.
    pub fn run_until(&mut self, until: Duration, stop_on_reply: bool) {
        let until_us = until.as_micros() as u64;
        loop {
            self.firmware.poll();
            if stop_on_reply && !self.pipe.borrow().to_host.is_empty() {
                return;
            }
            let now = self.time.us();
            if now >= until_us {
                return;
            }
            let next = host_us(self.firmware.next_tick().0, self.ppm).max(now + 1);
            // Wake at the next tick or sooner when host bytes are waiting.
            let wake = if self.pipe.borrow().to_device.is_empty() {
                next.min(until_us)
            } else {
                now
            };
            self.time.set_us(wake);
        }
    }
}

impl Transport for FilPort {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.bytes_sent += bytes.len();
        let at = self.time.now();
        for &b in bytes {
            if let Some(Ok(message)) = self.spy.push::<HostMessage>(b) {
                self.sent.push(SentFrame { at, message });
            }
        }
        self.pipe.borrow_mut().to_device.extend(bytes);
        Ok(())
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let deadline = self.time.now() + timeout;
        if self.pipe.borrow().to_host.is_empty() {
            self.run_until(deadline, true);
        }
        let mut p = self.pipe.borrow_mut();
        let n = buf.len().min(p.to_host.len());
        for (slot, b) in buf.iter_mut().zip(p.to_host.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }

    fn discard_input(&mut self) -> io::Result<()> {
        self.pipe.borrow_mut().to_host.clear();
        Ok(())
    }

    fn baud(&self) -> u32 {
        pamd::bus::link::port::LINK_BAUD
    }
}

impl LinkPort for FilPort {
    fn now(&mut self) -> Duration {
        self.time.now()
    }
}

/// The player's clock on the firmware-in-the-loop: waiting runs the firmware.
#[derive(Debug, Clone, Copy, Default)]
pub struct FilClock;

impl LoopClock<LinkBus<FilPort>> for FilClock {
    fn now(&mut self, bus: &mut LinkBus<FilPort>) -> Duration {
        bus.port_mut().time()
    }

    fn wait_until(&mut self, bus: &mut LinkBus<FilPort>, deadline: Duration) {
        bus.port_mut().run_until(deadline, false);
    }
}
