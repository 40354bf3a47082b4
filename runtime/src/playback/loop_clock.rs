//! The output loop's sense of time: the wall clock on a real bus, the simulator's virtual
//! clock in tests, so deadline logic runs the same way in both.

use crate::bus::ProtocolBus;
use crate::bus::sim::{SimBus, SimTransport};
use std::time::{Duration, Instant};

/// Time for the output loop that drives bus `B`: on a simulated bus it may be the
/// simulator's own time, which moves only as the loop waits.
pub trait LoopClock<B> {
    /// Time since the clock started.
    fn now(&mut self, bus: &mut B) -> Duration;
    /// Block until `deadline` (no-op if it has passed).
    fn wait_until(&mut self, bus: &mut B, deadline: Duration);
}

/// The wall clock: sleeps to about 1 ms before a deadline, then spins, for sub-millisecond
/// wake-ups without burning a core the rest of the time.
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    start: Instant,
}

impl WallClock {
    /// Start counting now.
    pub fn start() -> Self {
        WallClock {
            start: Instant::now(),
        }
    }
}

impl<B> LoopClock<B> for WallClock {
    fn now(&mut self, _bus: &mut B) -> Duration {
        self.start.elapsed()
    }

    fn wait_until(&mut self, _bus: &mut B, deadline: Duration) {
        const SPIN: Duration = Duration::from_millis(1);
        loop {
            let now = self.start.elapsed();
            if now >= deadline {
                return;
            }
            let left = deadline - now;
            if left > SPIN {
                std::thread::sleep(left - SPIN);
            } else {
                std::hint::spin_loop();
            }
        }
    }
}

/// The in-process simulator's virtual clock: waiting advances simulated time, so an hour
/// of dance plays in seconds and every run is the same.
#[derive(Debug, Clone, Copy, Default)]
pub struct VirtualClock;

impl LoopClock<ProtocolBus<SimTransport>> for VirtualClock {
    fn now(&mut self, bus: &mut ProtocolBus<SimTransport>) -> Duration {
        bus.transport_mut().now()
    }

    fn wait_until(&mut self, bus: &mut ProtocolBus<SimTransport>, deadline: Duration) {
        let now = bus.transport_mut().now();
        if deadline > now {
            bus.transport_mut().advance(deadline - now);
        }
    }
}

/// The simulator's virtual clock with a change to the simulated servos scheduled at a loop
/// time (a fault switched on mid-dance): applied once, the first time the loop waits past
/// it. Fault-injection runs drive the output loop with it.
pub struct FaultAt<F> {
    at: Duration,
    inject: Option<F>,
}

impl<F: FnMut(&mut SimBus)> FaultAt<F> {
    /// Apply `inject` at simulated time `at` (`Duration::MAX`: never).
    pub fn new(at: Duration, inject: F) -> Self {
        FaultAt {
            at,
            inject: Some(inject),
        }
    }

    /// Whether the change has been applied.
    pub fn applied(&self) -> bool {
        self.inject.is_none()
    }
}

impl<F> std::fmt::Debug for FaultAt<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaultAt")
            .field("at", &self.at)
            .field("applied", &self.inject.is_none())
            .finish()
    }
}

impl<F: FnMut(&mut SimBus)> LoopClock<ProtocolBus<SimTransport>> for FaultAt<F> {
    fn now(&mut self, bus: &mut ProtocolBus<SimTransport>) -> Duration {
        VirtualClock.now(bus)
    }

    fn wait_until(&mut self, bus: &mut ProtocolBus<SimTransport>, deadline: Duration) {
        VirtualClock.wait_until(bus, deadline);
        if bus.transport_mut().now() >= self.at
            && let Some(mut inject) = self.inject.take()
        {
            inject(bus.transport_mut().bus_mut());
        }
    }
}

/// The wall clock for the in-process simulator: sleeps like [`WallClock`] and moves the
/// simulated servos' time along with it, so `--sim` plays (and sounds) in real time.
#[derive(Debug, Clone, Copy)]
pub struct SimWallClock {
    wall: WallClock,
}

impl SimWallClock {
    /// Start counting now.
    pub fn start() -> Self {
        SimWallClock {
            wall: WallClock::start(),
        }
    }
}

impl LoopClock<ProtocolBus<SimTransport>> for SimWallClock {
    fn now(&mut self, bus: &mut ProtocolBus<SimTransport>) -> Duration {
        let now = LoopClock::<()>::now(&mut self.wall, &mut ());
        let sim = bus.transport_mut().now();
        if now > sim {
            bus.transport_mut().advance(now - sim);
        }
        bus.transport_mut().now()
    }

    fn wait_until(&mut self, bus: &mut ProtocolBus<SimTransport>, deadline: Duration) {
        LoopClock::<()>::wait_until(&mut self.wall, &mut (), deadline);
        self.now(bus);
    }
}
