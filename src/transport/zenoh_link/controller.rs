//! The controller node's end of a session over Zenoh.

use super::keys;
use super::liveness::Liveness;
use super::options::ZenohEndpoints;
use super::session::{loop_publisher, open, zerr};
use super::wire;
use crate::transport::link::{ControllerLink, TransportError};
use crate::transport::messages::{CommandMsg, StateMsg};
use crate::transport::services::check_session_name_for;
use std::time::Instant;
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Sample;
use zenoh::Wait;

/// States queued before the controller takes them; when full the oldest goes: the controller
/// answers only the newest anyway.
const STATE_QUEUE: usize = 4;

/// The controller node's end over Zenoh.
pub struct ZenohController {
    session_name: String,
    id: u64,
    identity: u128,
    state: Subscriber<RingChannelHandler<Sample>>,
    command: Publisher<'static>,
    hardware: Liveness,
    malformed: u64,
    _token: LivelinessToken,
    // Last: the ports above are undeclared before the session closes.
    _session: zenoh::Session,
}

impl ZenohController {
    /// Opens `session` as its controller with identity `id` (the hello's `controller_id`).
    pub fn open(
        session: &str,
        id: u64,
        endpoints: &ZenohEndpoints,
    ) -> Result<Self, TransportError> {
        check_session_name_for("zenoh", session)?;
        let z = open(endpoints)?;
        Self::declare(session, id, z)
    }

    /// Opens `session` as its controller with an identity taken from its Zenoh session's id,
    /// random and unique on the network (a process id is unique only on its host).
    pub fn open_unique(session: &str, endpoints: &ZenohEndpoints) -> Result<Self, TransportError> {
        check_session_name_for("zenoh", session)?;
        let z = open(endpoints)?;
        let zid = u128::from_le_bytes(z.zid().to_le_bytes());
        Self::declare(session, (zid as u64) ^ ((zid >> 64) as u64), z)
    }

    /// This controller's identity (its hello's `controller_id`).
    pub fn id(&self) -> u64 {
        self.id
    }

    fn declare(session: &str, id: u64, z: zenoh::Session) -> Result<Self, TransportError> {
        let state = z
            .declare_subscriber(keys::state(session))
            .with(RingChannel::new(STATE_QUEUE))
            .wait()
            .map_err(zerr("state subscriber"))?;
        let command = loop_publisher(
            &z,
            keys::command(session),
            "command publisher",
            Priority::RealTime,
            CongestionControl::Drop,
        )?;
        let hardware = Liveness::watch(&z, keys::hardware_token(session))?;
        let token = z
            .liveliness()
            .declare_token(keys::controller_token(session, id))
            .wait()
            .map_err(zerr("liveliness token"))?;
        Ok(Self {
            session_name: session.to_string(),
            id,
            identity: u128::from_le_bytes(z.zid().to_le_bytes()),
            state,
            command,
            hardware,
            malformed: 0,
            _token: token,
            _session: z,
        })
    }

    /// Payloads on the state key that were not a state (wrong length), ignored.
    pub fn malformed_states(&self) -> u64 {
        self.malformed
    }
}

impl ControllerLink for ZenohController {
    fn session(&self) -> &str {
        &self.session_name
    }

    fn identity(&self) -> u128 {
        self.identity
    }

    fn next_state(&mut self, until: Instant) -> Result<Option<StateMsg>, TransportError> {
        loop {
            let sample = if until > Instant::now() {
                self.state.recv_deadline(until)
            } else {
                self.state.try_recv()
            };
            let Some(sample) = sample.map_err(zerr("receive state"))? else {
                return Ok(None);
            };
            match wire::decode_state(&sample.payload().to_bytes()) {
                Some(msg) => return Ok(Some(msg)),
                None => self.malformed += 1,
            }
        }
    }

    fn send_command(&mut self, msg: &CommandMsg) -> Result<(), TransportError> {
        self.command
            .put(wire::encode_command(msg))
            .wait()
            .map_err(zerr("send command"))
    }

    fn hardware_alive(&mut self) -> bool {
        let key = keys::hardware_token(&self.session_name);
        self.hardware.state(&key) == Some(true)
    }
}
