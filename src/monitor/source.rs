//! Where the monitor's samples come from: one message of one channel at a time.

use serde_json::Value;
use std::time::Duration;

/// One message of a logged channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The channel (`/timing`, `/command`...).
    pub topic: String,
    /// The message, as the log's JSON.
    pub message: Value,
}

/// Why the monitor stopped reading.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// Nothing listens there, or the handshake failed.
    #[error("cannot connect to {addr}: {message}")]
    Connect {
        /// Where it tried.
        addr: String,
        /// What failed.
        message: String,
    },
    /// The stream is another robot's.
    #[error("{addr} serves `{found}`, not `{wanted}` (--robot)")]
    OtherRobot {
        /// Where.
        addr: String,
        /// The robot it serves.
        found: String,
        /// The robot asked for.
        wanted: String,
    },
    /// The server sent something that is not the Foxglove WebSocket protocol.
    #[error("{0}")]
    Protocol(String),
    /// The run ended (the server closed the stream).
    #[error("the run ended")]
    Ended,
    /// `--once`: the run ended before enough arrived for a line.
    #[error("the run ended after {got} cycles were seen; --once needs {wanted}")]
    TooShort {
        /// `/timing` messages seen.
        got: u64,
        /// Needed.
        wanted: u64,
    },
}

impl SourceError {
    /// The exit status: 1 (a bad flag is clap's 2).
    pub fn exit_code(&self) -> u8 {
        1
    }
}

/// A stream of a running robot's channels.
pub trait TelemetrySource {
    /// The robot the stream is of.
    fn robot(&self) -> String;
    /// Cycles between two `/timing` messages when none is lost (a decimated stream's `N`).
    fn stride(&self) -> u64 {
        1
    }
    /// The next sample, or `None` when none came within `wait`; [`SourceError::Ended`] when the
    /// run is over.
    fn next_sample(&mut self, wait: Duration) -> Result<Option<Sample>, SourceError>;
}
