//! The live view (`upright run --live`): every logged channel served over the Foxglove
//! WebSocket protocol (`foxglove.websocket.v1`) while the loop runs, with the log's channel
//! names and JSON schemas, so a Foxglove layout made on a log works live.
//!
//! The loop never waits for it: the log hands each cycle record to a bounded lock-free queue
//! ([`tap::LiveTap`]) that a server thread drains. That thread encodes the channels' JSON and
//! offers each message to every subscribed client's own bounded queue; a full queue drops the
//! message for that client only. Each client's losses (offered minus written to its socket)
//! are in the run's summary line, as are the records the loop's queue dropped.
//!
//! Parameters (the `parameters` capability, unless `--live-read-only`): the LQR weights, the
//! safety limits and a `stop` latch, named as their config keys and range-checked as there. The
//! server thread checks a request, re-designs the gain if a weight changed, and queues the
//! change; [`LiveTuned`] applies it before the next cycle and logs it on `/parameters`.

mod attach;
mod client;
mod design;
mod options;
mod parameter_service;
mod parameters;
mod protocol;
mod server;
mod summary;
mod tap;
#[cfg(test)]
mod tests;
mod tune_targets;
mod tuning;

pub use attach::{attach_live, attach_live_tuned};
pub use design::lqr_designer;
pub use options::{LiveOptions, DEFAULT_LIVE_ADDR, DEFAULT_LIVE_BACKLOG};
pub use server::{LiveError, LiveServer};
pub use summary::{ClientReport, LiveSummary};
pub use tap::LiveTap;
pub use tuning::{Change, Designer, Inbox, LiveTuned, Tunables, TuneTarget, Tuner, Update};
