//! upright's MCAP logs of every cycle: the writer a control loop hands records to, the reader
//! that reads them back (damaged files included), and logs as identification data sets.
//!
//! The crate knows no robot and no runtime: what a log holds is named by plain data, a
//! [`LogLayout`] of sensor, state and actuator names that become the messages' field names.
//!
//! The loop hands a fixed-size [`CycleRecord`] to a bounded lock-free SPSC queue and never waits;
//! a writer thread turns records into protobuf messages (each channel's schema a
//! `FileDescriptorSet` in the file, which Foxglove and the official `mcap` readers decode; JSON
//! with JSON schemas when a name cannot be a protobuf field, see [`MessageEncoding`]) in zstd
//! chunks, on the channels `/sensors`, `/estimate`, `/command`, `/timing` and, on every change
//! of the safety state, `/safety`; runs of an optimizing controller (the MPC) add `/solver`, each
//! cycle's iterations, residuals and whether it fell back. The reader reads both encodings (older logs are JSON). The
//! robot config and the simulation's effects are stored as metadata. A full queue drops the
//! record and counts it: the count is in the summary and in the file (`/log_stats` and the
//! `upright.summary` metadata), never silent.
//!
//! Crash safety: the writer closes the current chunk every [`FLUSH_INTERVAL`], so after
//! `kill -9` the file is readable up to its last closed chunk: at most that interval of data
//! (plus what was still queued) is lost. [`reader`] reads such a file without its footer, and
//! tells it apart from a corrupted one (which is an error naming the byte offset);
//! [`warnings`] holds the messages against the writer's counts and says what is missing.
//! [`log_dataset`] turns a log's `channel.field` columns into an [`upright_sysid::Dataset`].
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod channels;
mod completeness;
mod crc32;
mod damage;
mod dataset;
mod decode;
mod encoding;
mod fields;
mod file_end;
mod layout;
mod mcap_out;
pub mod parameter_note;
mod proto_message;
mod proto_schema;
mod proto_wire;
pub mod reader;
pub mod record;
pub mod summary;
mod walk;
mod writer;

pub use channels::{channel_schema, solver_json, ChannelSchema, RecordJson, TOPICS};
pub use completeness::{warnings, LogWarning};
pub use damage::{Cut, Damage, Truncation};
pub use dataset::{channel_list, is_mcap, log_dataset, DatasetError};
pub use encoding::{MessageEncoding, SOLVER_TOPIC};
pub use layout::{FieldKind, LayoutError, LogLayout};
pub use parameter_note::{ParameterNote, PARAMETERS_TOPIC};
pub use reader::{parse_log, read_log, LogContents, LogReadError};
pub use record::{CycleRecord, SolverSample, MAX_ACTUATORS, MAX_CHANNELS};
pub use writer::{LogHandle, LogSummary, LogWriterError, NoteSender, RecordTee};

/// How often the writer closes a chunk (the most a hard kill can lose, plus the queue).
pub const FLUSH_INTERVAL: std::time::Duration = std::time::Duration::from_millis(100);
