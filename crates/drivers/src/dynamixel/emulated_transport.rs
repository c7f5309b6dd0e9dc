//! An in-memory transport to an [`EmulatedBus`]: what the master writes is executed at once,
//! and the replies wait to be read. No pseudo-terminal, no thread, no timing (Return Delay
//! Times are not waited), so a test or a lockstep simulation can drive the master
//! deterministically. With a [`BusHook`] ([`EmulatedTransport::with_hook`]) the bus runs it
//! after every packet, as a [`super::PtyServer`] does: a simulation stepped by the host's
//! commands, served in the host's own thread.

use std::collections::VecDeque;
use std::time::Instant;

use super::device::{BusHook, EmulatedBus};
use super::error::Error;
use super::transport::Transport;

/// A [`Transport`] straight into an [`EmulatedBus`], running `H` after every packet.
#[derive(Debug, Clone, Default)]
pub struct EmulatedTransport<H = ()> {
    bus: EmulatedBus,
    pending: VecDeque<u8>,
    hook: H,
}

impl EmulatedTransport {
    /// A transport to `bus`.
    pub fn new(bus: EmulatedBus) -> Self {
        Self::with_hook(bus, ())
    }
}

impl<H: BusHook> EmulatedTransport<H> {
    /// A transport to `bus` that runs `hook` after every instruction packet the bus executes.
    /// The transport keeps no time: a hook that does not ([`BusHook::keeps_time`]) leaves the
    /// servos' clocks stopped.
    pub fn with_hook(bus: EmulatedBus, hook: H) -> Self {
        Self {
            bus,
            pending: VecDeque::new(),
            hook,
        }
    }

    /// The hook (the simulation behind the bus).
    pub fn hook(&self) -> &H {
        &self.hook
    }

    /// The hook, mutably.
    pub fn hook_mut(&mut self) -> &mut H {
        &mut self.hook
    }

    /// The bus and the hook, mutably at once (to publish a simulation's state into the bus).
    pub fn parts_mut(&mut self) -> (&mut EmulatedBus, &mut H) {
        (&mut self.bus, &mut self.hook)
    }

    /// The bus, to inspect goals and registers.
    pub fn bus(&self) -> &EmulatedBus {
        &self.bus
    }

    /// The bus, to feed present values or let time pass.
    pub fn bus_mut(&mut self) -> &mut EmulatedBus {
        &mut self.bus
    }

    /// Gives the bus back.
    pub fn into_bus(self) -> EmulatedBus {
        self.bus
    }

    /// Reply bytes not read yet.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }
}

impl<H: BusHook> Transport for EmulatedTransport<H> {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), Error> {
        for reply in self.bus.receive_with(bytes, &mut self.hook) {
            self.pending.extend(reply.bytes);
        }
        Ok(())
    }

    /// Returns what the bus answered; `Ok(0)` at once when it answered nothing (nothing more
    /// would come by any deadline).
    fn read_until(&mut self, buf: &mut [u8], _deadline: Instant) -> Result<usize, Error> {
        let n = buf.len().min(self.pending.len());
        for (slot, byte) in buf.iter_mut().zip(self.pending.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }

    fn discard_input(&mut self) -> Result<(), Error> {
        self.pending.clear();
        Ok(())
    }
}
