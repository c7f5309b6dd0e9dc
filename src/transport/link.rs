//! What the two nodes need of a transport, whatever carries the messages: the hardware node's
//! end ([`HardwareLink`]) and the controller node's end ([`ControllerLink`]). The nodes' loops
//! are written once against these traits; iceoryx2 (`shm_link`) and Zenoh (`zenoh_link`) are
//! two implementations.
//!
//! Every wait is bounded by an instant the caller gives, so the loops keep deciding when a
//! peer is late, lost or gone: a transport only moves messages and answers "is the peer still
//! there".

use super::messages::{CommandMsg, EventMsg, StateMsg};
use crate::log::CycleRecord;
use std::time::Instant;

/// Why a transport could not be set up or used.
#[derive(Debug, thiserror::Error)]
#[error("{engine} {what}: {message}")]
pub struct TransportError {
    /// The transport (`iceoryx2`, `zenoh`).
    pub engine: &'static str,
    /// What was being done.
    pub what: &'static str,
    /// What went wrong, in words.
    pub message: String,
}

/// Why a node could not open its end of a session.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// Another hardware node already serves the session.
    #[error(
        "session `{0}` already has a hardware node: stop it, or give this one another --session"
    )]
    SessionTaken(String),
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
}

/// The hardware node's end of a session.
pub trait HardwareLink {
    /// Publishes the state of one cycle; never waits for the controller.
    fn send_state(&mut self, msg: &StateMsg) -> Result<(), TransportError>;

    /// The next command received, waiting until `until` at most (an instant already past: only
    /// what has arrived).
    fn next_command(&mut self, until: Instant) -> Result<Option<CommandMsg>, TransportError>;

    /// Publishes a safety event. Events are advisory: a failure is ignored.
    fn send_event(&mut self, msg: &EventMsg);

    /// Whether the controller whose hello carried `hello` is still there: `false` only when the
    /// transport knows it is gone (its process ended, its session closed), never on silence.
    fn controller_alive(&mut self, hello: &CommandMsg) -> bool;

    /// Whether the command answering `cycle` is known never to come (a test hook that drops
    /// commands says so, so that lockstep counts the cycle as missed instead of waiting).
    fn command_lost(&mut self, _cycle: u64) -> bool {
        false
    }

    /// Whether [`HardwareLink::telemetry`] wants the cycle records.
    fn wants_telemetry(&self) -> bool {
        false
    }

    /// Offers one cycle's record to the transport's telemetry; never waits.
    fn telemetry(&mut self, _record: &CycleRecord) {}
}

/// The controller node's end of a session.
pub trait ControllerLink {
    /// The session's name, for messages.
    fn session(&self) -> &str;

    /// This end's transport identity, sent in the hello so that the hardware node can ask the
    /// transport whether this controller is still there.
    fn identity(&self) -> u128;

    /// The next state received, waiting until `until` at most (an instant already past: only
    /// what has arrived).
    fn next_state(&mut self, until: Instant) -> Result<Option<StateMsg>, TransportError>;

    /// Sends a command (or the hello).
    fn send_command(&mut self, msg: &CommandMsg) -> Result<(), TransportError>;

    /// Whether the session has a hardware node: `false` once the transport knows it is gone.
    fn hardware_alive(&mut self) -> bool;
}

/// Busy-waits on `poll` until it gives a message or `until` passes. Yields the CPU now and then
/// only after [`super::YIELD_AFTER`] of waiting: a yield on a loaded core can cost a whole
/// scheduler slice, more than a real-time cycle, so within a cycle it only spins.
pub(crate) fn spin_until<T>(
    until: Instant,
    mut poll: impl FnMut() -> Result<Option<T>, TransportError>,
) -> Result<Option<T>, TransportError> {
    let waiting = Instant::now();
    let mut spins = 0u32;
    loop {
        if let Some(msg) = poll()? {
            return Ok(Some(msg));
        }
        if Instant::now() >= until {
            return Ok(None);
        }
        spins = spins.wrapping_add(1);
        if spins % 1024 == 0 && waiting.elapsed() > super::YIELD_AFTER {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}
