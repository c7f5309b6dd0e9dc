//! The two ends of a session over Zenoh (`--transport zenoh`), so the controller and the
//! hardware node can run on two hosts with the same loop, watchdog and exit codes as over
//! shared memory: the nodes' loops are the same code ([`crate::transport::link`]); only how
//! messages move and how a peer is known to be gone differ.
//!
//! # Sessions
//!
//! Each node opens a Zenoh session in peer mode on explicit endpoints only: multicast and
//! gossip scouting are off, so it talks to the endpoints it was given and nothing it discovers.
//! The hardware node listens (default `tcp/127.0.0.1:7447`, this machine only; any other
//! address needs `--zenoh-open-network`); the controller connects (default the same address),
//! retrying until the hardware node is up.
//!
//! # Keys (session `S`, robot `R`)
//!
//! | key                              | from → to          | payload                              |
//! |----------------------------------|--------------------|--------------------------------------|
//! | `upright/S/loop/state`           | hardware → ctrl    | [`wire`] state, 176 bytes             |
//! | `upright/S/loop/command`         | ctrl → hardware    | [`wire`] command (or hello), 264 bytes|
//! | `upright/S/loop/events`          | hardware → anyone  | [`wire`] safety event, 20 bytes       |
//! | `upright/S/loop/hardware`        | liveliness token   | the hardware node is up               |
//! | `upright/S/loop/controller/<id>` | liveliness token   | controller `<id>` (its hello's) is up |
//! | `upright/R/<channel>`            | hardware → anyone  | telemetry JSON, see below             |
//! | `upright/R/telemetry/<N>`        | liveliness token   | R's telemetry is on, every Nth cycle  |
//!
//! The loop's messages have the encoding `zenoh/bytes`: their fields little-endian in
//! declaration order ([`wire`] has the table).
//!
//! # QoS
//!
//! State, command and event messages: priority `RealTime`, express (sent at once, never held
//! for batching), congestion control `Drop` (the loop never waits on the network). Over TCP
//! delivery is reliable and in order; a message dropped under congestion is a missed cycle,
//! handled as a silent controller is: the hardware node holds the last screened command for
//! two cycles and trips on the third ([`crate::transport::WATCHDOG_CYCLES`]). Commands queue
//! at most 16 deep and states 4 deep on arrival, the oldest dropped first.
//!
//! A peer is gone when its liveliness token is undeclared: at once when its process ends (the
//! TCP connection closes), or after Zenoh's lease (10 s by default) when the network goes
//! silent. In lockstep the hardware node waits for every command of a live controller and stops
//! waiting as soon as its token goes; in real time the command window ends the wait whatever
//! the network does. The hardware node's first state waits until the controller's state
//! subscriber is known (Zenoh's matching status), so no cycle is sent to no one.
//!
//! # Telemetry
//!
//! With telemetry on, the hardware node publishes the log's per-cycle channels under
//! `upright/<robot>/<channel>`: `sensors`, `estimate`, `command`, `timing` and `safety`
//! ([`crate::log::TOPICS`] without the slash). Each message is one JSON object, encoding
//! `application/json`, with the fields of that log channel: the JSON the live view serves, from
//! the same encoder ([`crate::log::channels`], with its JSON schemas): `t` (s), then per channel
//!
//! - `sensors`: each sensor's value and `<name>_fresh` (bool);
//! - `estimate`: each state's estimate;
//! - `command`: `requested_<actuator>`, `applied_<actuator>`, `enabled` (bool);
//! - `timing`: `cycle`, `period_ns`, `compute_ns`, `overrun` (bool), `rejected`, `readmitted`;
//! - `safety`: `cycle`, `tripped` (bool), `reason` (string, empty when not tripped), sent on the
//!   first published cycle and on every change only;
//! - `solver` (only a run whose controller solves, the MPC: the controller node's solve, carried
//!   in its command): `cycle`, `iterations`, `primal_residual`, `dual_residual`, `fallback`
//!   (bool).
//!
//! Every `every`th cycle is published (`--zenoh-telemetry-every`, default 10), and every cycle
//! whose safety state changed. Priority `DataLow`, congestion control `Drop`: a watcher that
//! cannot keep up loses messages, the loop does not wait. Subscribe to `upright/*/*` for every
//! robot's channels, `upright/R/*` for one robot's.
//!
//! While it publishes, the hardware node holds the liveliness token `upright/R/telemetry/<N>`
//! (`N` the decimation); it is undeclared after the last message was put, so a watcher
//! ([`TelemetryWatcher`], `upright monitor --transport zenoh`) finds the robots up, knows how
//! many cycles lie between two records, and sees the run end. With
//! `--zenoh-telemetry-wait` the hardware node holds its loop (before its own token, so the
//! controller waits as for any hardware node, up to its connect timeout) until every channel
//! has a subscriber: a watcher then sees the run from its first cycle.

mod controller;
mod hardware;
pub mod keys;
mod liveness;
mod options;
mod session;
mod telemetry;
mod watch;
pub mod wire;

pub use controller::ZenohController;
pub use hardware::{CommandLoss, ZenohHardware, ZenohHardwareOptions};
pub use options::{ZenohEndpoints, DEFAULT_CONNECT, DEFAULT_LISTEN};
pub use telemetry::{TelemetryOptions, TelemetrySummary, MAX_EVERY};
pub use watch::{TelemetryWatcher, WatchError, Watched, END_GRACE};
