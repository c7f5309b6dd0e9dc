//! The live view (`upright run --live`): every logged channel served over the Foxglove
//! WebSocket protocol (`foxglove.websocket.v1`) while the loop runs, with the log's channel
//! names and JSON schemas, so a Foxglove layout made on a log works live.
//!
//! The loop never waits for it: the log hands each cycle record to a bounded lock-free queue
//! ([`tap::LiveTap`]) that a server thread drains. That thread encodes the channels' JSON and
//! offers each message to every subscribed client's own bounded queue; a full queue drops the
//! message for that client only. Each client's losses (offered minus written to its socket)
//! are in the run's summary line, as are the records the loop's queue dropped. The server is
//! read-only: clients subscribe and receive, nothing they send reaches the loop.

mod attach;
mod client;
mod options;
mod protocol;
mod server;
mod summary;
mod tap;
#[cfg(test)]
mod tests;

pub use attach::attach_live;
pub use options::{LiveOptions, DEFAULT_LIVE_ADDR, DEFAULT_LIVE_BACKLOG};
pub use server::{LiveError, LiveServer};
pub use summary::{ClientReport, LiveSummary};
pub use tap::LiveTap;
