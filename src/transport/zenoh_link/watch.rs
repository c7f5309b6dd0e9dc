//! A watcher of one robot's telemetry (`upright monitor --transport zenoh`): finds the robot by
//! its telemetry token (`upright/<robot>/telemetry/<every>`), subscribes to its channels
//! (`upright/<robot>/*`), and tells when the run ended (the token undeclared).

use super::keys;
use super::liveness::Liveness;
use super::options::ZenohEndpoints;
use super::session::{open, zerr};
use crate::transport::link::TransportError;
use std::time::{Duration, Instant};
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

/// Messages queued before the watcher takes them; when full the oldest goes (a view that
/// cannot keep up loses messages, and counts them; Zenoh's receiving thread never waits).
const QUEUE: usize = 1 << 16;
/// How long after the robot's token went messages may still come in (they travel at a lower
/// priority than the token's undeclaration): the stream ends after this much silence.
pub const END_GRACE: Duration = Duration::from_secs(1);

/// Why no robot could be watched.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    /// Zenoh refused the session or a declaration.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// No robot published telemetry where the watcher connected.
    #[error(
        "no robot's telemetry reached {connect:?} within {waited:.0} s (is a hardware node \
         with --transport zenoh and its telemetry on listening there?)"
    )]
    NoRobot {
        /// Where the watcher connected.
        connect: Vec<String>,
        /// How long it waited (s).
        waited: f64,
    },
    /// Only other robots publish there.
    #[error("{connect:?} has the telemetry of {found:?}, not `{wanted}` (--robot)")]
    OtherRobot {
        /// Where the watcher connected.
        connect: Vec<String>,
        /// The robots found.
        found: Vec<String>,
        /// The robot asked for.
        wanted: String,
    },
}

/// What [`TelemetryWatcher::next`] got.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Watched {
    /// One message: its log channel (`/timing`) and its JSON bytes.
    Message {
        /// The log channel, with its slash.
        topic: String,
        /// The message's JSON.
        payload: Vec<u8>,
    },
    /// Nothing within the wait.
    Nothing,
    /// The robot's telemetry ended and nothing more came within [`END_GRACE`].
    Ended,
}

/// A subscription to one robot's telemetry.
pub struct TelemetryWatcher {
    robot: String,
    every: u64,
    token: String,
    tokens: Liveness,
    samples: Subscriber<RingChannelHandler<Sample>>,
    ended: bool,
    // Last: the subscriptions above are undeclared before the session closes.
    _session: zenoh::Session,
}

impl TelemetryWatcher {
    /// Connects where `endpoints` say and waits, at most `patience`, for the telemetry token of
    /// `robot` (of any robot without: the first one found, by name).
    pub fn connect(
        endpoints: &ZenohEndpoints,
        robot: Option<&str>,
        patience: Duration,
    ) -> Result<Self, WatchError> {
        if let Some(r) = robot {
            crate::transport::services::check_session_name_for("zenoh", r)?;
        }
        let session = open(endpoints)?;
        let mut tokens = Liveness::watch(&session, keys::telemetry_tokens("*"))?;
        let until = Instant::now() + patience;
        let (robot, every, token) = loop {
            let declared = tokens.declared();
            let found: Vec<(String, u64, String)> = declared
                .iter()
                .filter_map(|k| {
                    let (r, every) = keys::parse_telemetry_token(k)?;
                    Some((r.to_string(), every, k.clone()))
                })
                .collect();
            if let Some(pick) = found
                .iter()
                .find(|(r, _, _)| robot.is_none_or(|want| want == r))
            {
                break pick.clone();
            }
            if Instant::now() >= until {
                let connect = endpoints.connect.clone();
                return Err(match robot {
                    Some(wanted) if !found.is_empty() => WatchError::OtherRobot {
                        connect,
                        found: found.into_iter().map(|f| f.0).collect(),
                        wanted: wanted.to_string(),
                    },
                    _ => WatchError::NoRobot {
                        connect,
                        waited: patience.as_secs_f64(),
                    },
                });
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let samples = zenoh::Wait::wait(
            session
                .declare_subscriber(keys::telemetry(&robot, "*"))
                .with(RingChannel::new(QUEUE)),
        )
        .map_err(zerr("telemetry subscriber"))?;
        Ok(Self {
            robot,
            every,
            token,
            tokens,
            samples,
            ended: false,
            _session: session,
        })
    }

    /// The robot watched.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// Cycles between two published records (the robot's `--zenoh-telemetry-every`).
    pub fn every(&self) -> u64 {
        self.every
    }

    /// The next message, waiting at most `wait` (at most [`END_GRACE`] once the run ended).
    pub fn next(&mut self, wait: Duration) -> Result<Watched, TransportError> {
        if !self.ended && self.tokens.state(&self.token) == Some(false) {
            self.ended = true;
        }
        let wait = if self.ended { END_GRACE } else { wait };
        let sample = self
            .samples
            .recv_deadline(Instant::now() + wait)
            .map_err(zerr("receive telemetry"))?;
        Ok(match sample {
            Some(s) => {
                let channel = s.key_expr().as_str().rsplit('/').next().unwrap_or_default();
                Watched::Message {
                    topic: format!("/{channel}"),
                    payload: s.payload().to_bytes().into_owned(),
                }
            }
            None if self.ended => Watched::Ended,
            None => Watched::Nothing,
        })
    }
}
