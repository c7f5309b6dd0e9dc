//! How a log's per-cycle messages are encoded in the file: protobuf with each channel's
//! `FileDescriptorSet` as its schema (the default: a double takes 9 bytes, not JSON's ~20
//! digits and key, and Foxglove and the official `mcap` readers decode it from the schema in
//! the file), or JSON with JSON schemas (upright's logs before, and a layout whose names are
//! not protobuf field names). The reader reads both.

use super::channels::{channel_schema, solver_json, RecordJson, TOPICS};
use super::layout::LogLayout;
use super::mcap_out::McapOut;
use super::proto_message::{solver_message, stats_message, RecordProto};
use super::proto_schema::{descriptor_set, schema_name, unfit_names};
use super::record::{CycleRecord, SolverSample};
use std::collections::BTreeMap;

/// The topic of the writer's closing counts.
pub(crate) const STATS_TOPIC: &str = "/log_stats";
/// The topic of an optimizing controller's per-cycle solve (only in logs of such runs).
pub const SOLVER_TOPIC: &str = "/solver";

/// A log's message encoding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MessageEncoding {
    /// Protobuf messages, schema encoding `protobuf` (a binary `FileDescriptorSet`).
    Protobuf,
    /// JSON messages, schema encoding `jsonschema`.
    Json,
}

impl MessageEncoding {
    /// Protobuf, unless a channel of `layout` has a field name protobuf cannot hold (a config
    /// name such as `wheel-left`, or two names giving one field): then JSON, which keeps it.
    pub fn for_layout(layout: &LogLayout) -> Self {
        let unfit = TOPICS
            .iter()
            .chain([&STATS_TOPIC])
            .any(|t| unfit_names(&layout.typed_fields(t)).is_some());
        if unfit {
            Self::Json
        } else {
            Self::Protobuf
        }
    }

    /// The MCAP message encoding.
    pub fn message_encoding(self) -> &'static str {
        match self {
            Self::Protobuf => "protobuf",
            Self::Json => "json",
        }
    }

    /// `topic`'s schema for `layout`: name (`upright.sensors`), schema encoding (`protobuf`:
    /// a binary `FileDescriptorSet`; `jsonschema`) and data, as the file carries it.
    pub fn schema(self, layout: &LogLayout, topic: &str) -> (String, &'static str, Vec<u8>) {
        match self {
            Self::Protobuf => (
                schema_name(topic),
                "protobuf",
                descriptor_set(topic, &layout.typed_fields(topic)),
            ),
            Self::Json => {
                let s = channel_schema(topic, &layout.fields(topic));
                (s.name, "jsonschema", s.text.into_bytes())
            }
        }
    }
}

/// Cycle records into message bytes, in the log's encoding.
#[derive(Clone, Debug)]
pub(crate) enum RecordEncoder {
    /// JSON text.
    Json(RecordJson),
    /// Protobuf.
    Protobuf(RecordProto),
}

impl RecordEncoder {
    /// An encoder of `layout`'s records in `encoding`.
    pub(crate) fn new(encoding: MessageEncoding, layout: &LogLayout) -> Self {
        match encoding {
            MessageEncoding::Json => Self::Json(RecordJson::new(layout.clone())),
            MessageEncoding::Protobuf => Self::Protobuf(RecordProto::new(layout.clone())),
        }
    }

    /// Calls `emit(index into TOPICS, message bytes)` for each message of `r`.
    pub(crate) fn encode<E>(
        &mut self,
        r: &CycleRecord,
        mut emit: impl FnMut(usize, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        match self {
            Self::Protobuf(p) => p.encode(r, emit),
            Self::Json(j) => j.encode(r, |topic, value| {
                // Serializing a `Value` cannot fail (its map keys are strings).
                let bytes = serde_json::to_vec(value).unwrap_or_default();
                emit(topic, &bytes)
            }),
        }
    }

    /// The `/solver` message of cycle `cycle` at `t_ns`.
    pub(crate) fn solver(&self, t_ns: u64, cycle: u64, s: &SolverSample) -> Vec<u8> {
        match self {
            Self::Protobuf(_) => solver_message(t_ns, cycle, s),
            Self::Json(_) => solver_json(t_ns, cycle, s).to_string().into_bytes(),
        }
    }

    /// The `/log_stats` message.
    pub(crate) fn stats(&self, t_ns: u64, records: u64, dropped: u64) -> Vec<u8> {
        match self {
            Self::Protobuf(_) => stats_message(t_ns, records, dropped),
            Self::Json(_) => serde_json::json!({
                "t": t_ns as f64 * 1e-9, "records": records, "dropped": dropped,
            })
            .to_string()
            .into_bytes(),
        }
    }
}

/// Adds `topic`'s schema and channel for `layout` in `encoding`; returns the channel id.
pub(crate) fn add_channel<W: std::io::Write>(
    writer: &mut McapOut<W>,
    encoding: MessageEncoding,
    layout: &LogLayout,
    topic: &str,
) -> Result<u16, mcap::McapError> {
    let (name, schema_encoding, data) = encoding.schema(layout, topic);
    let schema_id = writer.add_schema(&name, schema_encoding, &data)?;
    writer.add_channel(
        schema_id,
        topic,
        encoding.message_encoding(),
        &BTreeMap::new(),
    )
}
