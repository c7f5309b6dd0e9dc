//! The hardware node's end of a session over Zenoh.

use super::keys;
use super::liveness::Liveness;
use super::options::ZenohEndpoints;
use super::session::{loop_publisher, open, wait_matching, zerr};
use super::telemetry::{Telemetry, TelemetryOptions, TelemetrySummary};
use super::wire;
use crate::log::{CycleRecord, LogLayout};
use crate::transport::link::{HardwareLink, OpenError, TransportError};
use crate::transport::messages::{CommandMsg, EventMsg, StateMsg, HELLO};
use crate::transport::services::check_session_name_for;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Sample;
use zenoh::Wait;

/// Commands queued before the loop takes them; when full the oldest goes (as over iceoryx2):
/// the loop only wants the newest, and a flood from a foreign peer cannot hold up Zenoh.
const COMMAND_QUEUE: usize = 16;

/// A test hook: commands the hardware node's end throws away on arrival, as a lossy network
/// would, and reports lost so that lockstep counts the cycle as missed without waiting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandLoss {
    /// Every `n`th command (the ones answering cycles `n - 1`, `2n - 1`, ...).
    Every(u64),
    /// The commands answering cycles `from .. from + count`.
    Burst {
        /// First cycle whose command is lost.
        from: u64,
        /// Commands lost in a row.
        count: u64,
    },
}

impl CommandLoss {
    fn drops(&self, seq: u64) -> bool {
        match *self {
            Self::Every(n) => n > 0 && seq % n == n - 1,
            Self::Burst { from, count } => seq >= from && seq - from < count,
        }
    }
}

/// How the hardware node's end is set up.
#[derive(Clone, Debug, Default)]
pub struct ZenohHardwareOptions {
    /// Where it listens and connects.
    pub endpoints: ZenohEndpoints,
    /// How long the first state may wait for the controller's subscriber to be known.
    pub connect_timeout: Duration,
    /// Lockstep: every state waits for room on a congested link (the loop waits for its answer
    /// anyway); in real time a state that finds no room is dropped, a missed cycle.
    pub lockstep: bool,
    /// Telemetry (`upright/<robot>/<channel>`), or none.
    pub telemetry: Option<TelemetryOptions>,
    /// Test hook: commands lost on arrival.
    pub command_loss: Option<CommandLoss>,
}

/// The hardware node's end over Zenoh.
pub struct ZenohHardware {
    session_name: String,
    state: Publisher<'static>,
    /// The run's last state (`done`), which must arrive: it ends the controller cleanly.
    state_final: Publisher<'static>,
    command: Subscriber<RingChannelHandler<Sample>>,
    events: Publisher<'static>,
    controllers: Liveness,
    telemetry: Option<Telemetry>,
    connect_timeout: Duration,
    matched: bool,
    loss: Option<CommandLoss>,
    lost: Option<u64>,
    dropped: u64,
    malformed: u64,
    /// The controller the last state went to, once that state was the run's last (`done`).
    done_for: Option<u64>,
    _token: LivelinessToken,
    // Last: the ports above are undeclared before the session closes.
    session: zenoh::Session,
}

impl ZenohHardware {
    /// Opens `session` as its one hardware node; `layout` names the telemetry's channels.
    pub fn open(
        session: &str,
        options: &ZenohHardwareOptions,
        layout: &LogLayout,
    ) -> Result<Self, OpenError> {
        Self::open_until(session, options, layout, &AtomicBool::new(false))
    }

    /// [`ZenohHardware::open`], giving up on `stop` while it waits for telemetry watchers
    /// ([`TelemetryOptions::wait_for_watchers`]).
    pub fn open_until(
        session: &str,
        options: &ZenohHardwareOptions,
        layout: &LogLayout,
        stop: &AtomicBool,
    ) -> Result<Self, OpenError> {
        check_session_name_for("zenoh", session)?;
        let z = open(&options.endpoints)?;
        if hardware_present(&z, session)? {
            return Err(OpenError::SessionTaken(session.to_string()));
        }
        let command = z
            .declare_subscriber(keys::command(session))
            .with(RingChannel::new(COMMAND_QUEUE))
            .wait()
            .map_err(zerr("command subscriber"))?;
        let controllers = Liveness::watch(&z, keys::controller_tokens(session))?;
        let telemetry = match &options.telemetry {
            Some(t) => Some(Telemetry::start(&z, t, layout)?),
            None => None,
        };
        if options
            .telemetry
            .as_ref()
            .is_some_and(|t| t.wait_for_watchers)
        {
            // Before the hardware token: the controller waits for that token (its connect
            // timeout), not for states it would count as silence.
            wait_for_watchers(telemetry.as_ref(), options.connect_timeout, stop)?;
        }
        Ok(Self {
            session_name: session.to_string(),
            state: loop_publisher(
                &z,
                keys::state(session),
                "state publisher",
                Priority::RealTime,
                if options.lockstep {
                    CongestionControl::Block
                } else {
                    CongestionControl::Drop
                },
            )?,
            state_final: loop_publisher(
                &z,
                keys::state(session),
                "state publisher",
                Priority::RealTime,
                CongestionControl::Block,
            )?,
            // Below the loop's priority: a burst of events never takes the states' room.
            events: loop_publisher(
                &z,
                keys::events(session),
                "event publisher",
                Priority::DataHigh,
                CongestionControl::Drop,
            )?,
            command,
            controllers,
            telemetry,
            connect_timeout: options.connect_timeout,
            matched: false,
            loss: options.command_loss,
            lost: None,
            dropped: 0,
            malformed: 0,
            done_for: None,
            // Declared last: a controller that sees it finds everything else in place.
            _token: z
                .liveliness()
                .declare_token(keys::hardware_token(session))
                .wait()
                .map_err(zerr("liveliness token"))?,
            session: z,
        })
    }

    /// Commands the [`CommandLoss`] hook threw away.
    pub fn commands_dropped(&self) -> u64 {
        self.dropped
    }

    /// Payloads on the command key that were not a command (wrong length), ignored.
    pub fn malformed_commands(&self) -> u64 {
        self.malformed
    }

    /// Whether telemetry is on and every channel has a subscriber somewhere on the network (a
    /// caller may wait for its watchers before the loop starts).
    pub fn telemetry_watched(&self) -> bool {
        self.telemetry.as_ref().is_some_and(Telemetry::watched)
    }

    /// Ends the telemetry (sending what is queued) and says what it did.
    pub fn finish_telemetry(&mut self) -> Option<TelemetrySummary> {
        self.telemetry.take().map(Telemetry::finish)
    }

    /// The Zenoh session, for a caller that watches the same network (tests, tools).
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// The session name.
    pub fn session_name(&self) -> &str {
        &self.session_name
    }
}

/// How long a hardware node that sent its last state waits for its controller to leave.
const FAREWELL: Duration = Duration::from_secs(2);

impl Drop for ZenohHardware {
    /// After the run's last state, waits (at most [`FAREWELL`]) until the controller has left:
    /// closing at once could end the session before that state is on the wire, and the
    /// controller would take a finished run for a lost hardware node.
    fn drop(&mut self) {
        let Some(id) = self.done_for else { return };
        let key = keys::controller_token(&self.session_name, id);
        let until = Instant::now() + FAREWELL;
        while self.controllers.state(&key) == Some(true) && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// Waits until every telemetry channel has a subscriber, at most `timeout` (or until `stop`).
fn wait_for_watchers(
    telemetry: Option<&Telemetry>,
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<(), TransportError> {
    let until = Instant::now() + timeout;
    while !telemetry.is_some_and(Telemetry::watched) {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            return Err(TransportError {
                engine: "zenoh",
                what: "telemetry watchers",
                message: "stopped while waiting for a subscriber".into(),
            });
        }
        if Instant::now() >= until {
            return Err(TransportError {
                engine: "zenoh",
                what: "telemetry watchers",
                message: format!(
                    "no subscriber to every telemetry channel within {:.0} s (the connect \
                     timeout)",
                    timeout.as_secs_f64()
                ),
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// Whether a hardware node of `session` already declared its token where `z` can see.
fn hardware_present(z: &zenoh::Session, session: &str) -> Result<bool, TransportError> {
    let replies = z
        .liveliness()
        .get(keys::hardware_token(session))
        .timeout(Duration::from_secs(2))
        .wait()
        .map_err(zerr("liveliness query"))?;
    // The query ends when every connected peer answered (at once when there is none).
    Ok(replies.iter().any(|r| r.result().is_ok()))
}

impl HardwareLink for ZenohHardware {
    fn send_state(&mut self, msg: &StateMsg) -> Result<(), TransportError> {
        if !self.matched {
            // The controller's hello came; its state subscriber may still be on the way.
            self.matched =
                wait_matching(&self.state, self.connect_timeout, &AtomicBool::new(false))?;
        }
        let publisher = if msg.done != 0 {
            self.done_for = Some(msg.controller_id);
            &self.state_final
        } else {
            &self.state
        };
        publisher
            .put(wire::encode_state(msg))
            .wait()
            .map_err(zerr("send state"))
    }

    fn next_command(&mut self, until: Instant) -> Result<Option<CommandMsg>, TransportError> {
        loop {
            let now = Instant::now();
            let sample = if until > now {
                self.command.recv_deadline(until)
            } else {
                self.command.try_recv()
            };
            let Some(sample) = sample.map_err(zerr("receive command"))? else {
                return Ok(None);
            };
            let Some(msg) = wire::decode_command(&sample.payload().to_bytes()) else {
                self.malformed += 1;
                continue;
            };
            if msg.seq != HELLO && self.loss.is_some_and(|l| l.drops(msg.seq)) {
                self.dropped += 1;
                self.lost = Some(msg.seq);
                return Ok(None);
            }
            return Ok(Some(msg));
        }
    }

    fn send_event(&mut self, msg: &EventMsg) {
        let _ = self.events.put(wire::encode_event(msg)).wait();
    }

    fn controller_alive(&mut self, hello: &CommandMsg) -> bool {
        let key = keys::controller_token(&self.session_name, hello.controller_id);
        self.controllers.state(&key) != Some(false)
    }

    fn command_lost(&mut self, cycle: u64) -> bool {
        self.lost == Some(cycle)
    }

    fn wants_telemetry(&self) -> bool {
        self.telemetry.is_some()
    }

    fn telemetry(&mut self, record: &CycleRecord) {
        if let Some(t) = self.telemetry.as_mut() {
            t.offer(record);
        }
    }
}
