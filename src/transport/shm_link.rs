//! The two ends of a session over iceoryx2 shared memory (one machine).
//!
//! A message is the `#[repr(C)]` struct itself, copied into shared memory. A peer is gone when
//! iceoryx2 no longer lists its publisher (dead processes' ports removed first: iceoryx2 tells
//! a dead node by its monitoring token, which the OS releases when the process ends).

use super::link::{spin_until, ControllerLink, HardwareLink, OpenError, TransportError};
use super::messages::{CommandMsg, EventMsg, StateMsg};
use super::services::{err, join_id, Pub, Session, Sub};
use std::time::Instant;

/// The hardware node's end over iceoryx2.
pub struct ShmHardware {
    session: Session,
    state: Pub<StateMsg>,
    command: Sub<CommandMsg>,
    events: Pub<EventMsg>,
}

impl ShmHardware {
    /// Opens `session`'s services as its one hardware node.
    pub fn open(session: &str) -> Result<Self, OpenError> {
        let s = Session::open(session)?;
        // A hardware node killed earlier in this session left its publisher behind; a live one
        // is refused by the state service's limit of one publisher.
        s.remove_dead_nodes();
        let state = match s.state.publisher_builder().create() {
            Ok(p) => p,
            Err(_) if s.state_publishers() > 0 => {
                return Err(OpenError::SessionTaken(session.to_string()))
            }
            Err(e) => return Err(err("state publisher")(&e).into()),
        };
        let command = s
            .command
            .subscriber_builder()
            .create()
            .map_err(|e| err("command subscriber")(&e))?;
        let events = s
            .events
            .publisher_builder()
            .create()
            .map_err(|e| err("event publisher")(&e))?;
        Ok(Self {
            session: s,
            state,
            command,
            events,
        })
    }
}

impl HardwareLink for ShmHardware {
    fn send_state(&mut self, msg: &StateMsg) -> Result<(), TransportError> {
        self.state
            .send_copy(*msg)
            .map(|_| ())
            .map_err(|e| err("send state")(&e))
    }

    fn next_command(&mut self, until: Instant) -> Result<Option<CommandMsg>, TransportError> {
        let command = &self.command;
        spin_until(until, || {
            Ok(command
                .receive()
                .map_err(|e| err("receive")(&e))?
                .map(|s| *s))
        })
    }

    fn send_event(&mut self, msg: &EventMsg) {
        let _ = self.events.send_copy(*msg);
    }

    fn controller_alive(&mut self, hello: &CommandMsg) -> bool {
        self.session
            .command_publisher_alive(join_id(hello.publisher))
    }
}

/// The controller node's end over iceoryx2.
pub struct ShmController {
    session: Session,
    state: Sub<StateMsg>,
    command: Pub<CommandMsg>,
}

impl ShmController {
    /// Opens `session`'s services as a controller.
    pub fn open(session: &str) -> Result<Self, TransportError> {
        let s = Session::open(session)?;
        let state = s
            .state
            .subscriber_builder()
            .create()
            .map_err(|e| err("state subscriber")(&e))?;
        let command = s
            .command
            .publisher_builder()
            .create()
            .map_err(|e| err("command publisher")(&e))?;
        Ok(Self {
            session: s,
            state,
            command,
        })
    }
}

impl ControllerLink for ShmController {
    fn session(&self) -> &str {
        &self.session.name
    }

    fn identity(&self) -> u128 {
        self.command.id().value()
    }

    fn next_state(&mut self, until: Instant) -> Result<Option<StateMsg>, TransportError> {
        let state = &self.state;
        spin_until(until, || {
            Ok(state
                .receive()
                .map_err(|e| err("receive state")(&e))?
                .map(|s| *s))
        })
    }

    fn send_command(&mut self, msg: &CommandMsg) -> Result<(), TransportError> {
        self.command
            .send_copy(*msg)
            .map(|_| ())
            .map_err(|e| err("send command")(&e))
    }

    fn hardware_alive(&mut self) -> bool {
        self.session.hardware_alive()
    }
}
