//! Cycle records as protobuf messages, and protobuf messages back into the reader's field maps.
//!
//! The writer's messages follow [`LogLayout::typed_fields`] (field `k` of the list is field
//! number `k + 1`): doubles as fixed64 (every bit kept), counts as varints, flags as varint
//! 0/1, the trip reason as a string. As proto3 allows, a field at its default (+0.0 exactly, 0,
//! false, empty) is left out: every reader fills it back in.

use super::layout::LogLayout;
use super::proto_schema::{ProtoField, ProtoKind};
use super::proto_wire::{put_bytes, put_double, put_uint, WireReader, WireValue};
use super::reader::double_value;
use super::record::{trip_name, CycleRecord, SolverSample};
use serde_json::{Map, Value};

/// One message being built, its fields numbered in the order they are added.
struct Message<'a> {
    out: &'a mut Vec<u8>,
    next: u32,
}

impl<'a> Message<'a> {
    fn new(out: &'a mut Vec<u8>) -> Self {
        out.clear();
        Self { out, next: 1 }
    }

    fn number(&mut self) -> u32 {
        let n = self.next;
        self.next += 1;
        n
    }

    fn double(&mut self, v: f64) -> &mut Self {
        let n = self.number();
        // -0.0 and every NaN are written: only the all-zero bit pattern is the default.
        if v.to_bits() != 0 {
            put_double(self.out, n, v);
        }
        self
    }

    fn uint(&mut self, v: u64) -> &mut Self {
        let n = self.number();
        if v != 0 {
            put_uint(self.out, n, v);
        }
        self
    }

    fn flag(&mut self, v: bool) -> &mut Self {
        self.uint(u64::from(v))
    }

    fn doubles(&mut self, vs: &[f64]) -> &mut Self {
        for &v in vs {
            self.double(v);
        }
        self
    }

    fn flags(&mut self, vs: &[bool]) -> &mut Self {
        for &v in vs {
            self.flag(v);
        }
        self
    }

    fn text(&mut self, v: &str) -> &mut Self {
        let n = self.number();
        if !v.is_empty() {
            put_bytes(self.out, n, v.as_bytes());
        }
        self
    }
}

/// Turns cycle records into their channels' protobuf messages; `/safety` on the first record
/// and on every change of the safety state, as [`super::RecordJson`] does.
#[derive(Clone, Debug)]
pub(crate) struct RecordProto {
    layout: LogLayout,
    last_trip: Option<Option<String>>,
    buf: Vec<u8>,
}

impl RecordProto {
    /// An encoder for records of `layout`.
    pub(crate) fn new(layout: LogLayout) -> Self {
        Self {
            layout,
            last_trip: None,
            buf: Vec::with_capacity(512),
        }
    }

    /// Calls `emit(index into TOPICS, message)` for each message of `r`, in topic order.
    pub(crate) fn encode<E>(
        &mut self,
        r: &CycleRecord,
        mut emit: impl FnMut(usize, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        let t = r.t_ns as f64 * 1e-9;
        let (ns, na, nx) = (
            self.layout.sensors.len(),
            self.layout.actuators.len(),
            self.layout.states.len(),
        );
        Message::new(&mut self.buf)
            .double(t)
            .doubles(&r.sensors[..ns])
            .flags(&r.fresh[..ns]);
        emit(0, &self.buf)?;
        Message::new(&mut self.buf)
            .double(t)
            .doubles(&r.estimate[..nx]);
        emit(1, &self.buf)?;
        Message::new(&mut self.buf)
            .double(t)
            .doubles(&r.requested[..na])
            .doubles(&r.applied[..na])
            .flag(r.enabled);
        emit(2, &self.buf)?;
        Message::new(&mut self.buf)
            .double(t)
            .uint(r.cycle)
            .uint(r.period_ns)
            .uint(r.compute_ns)
            .flag(r.overrun)
            .uint(u64::from(r.rejected))
            .uint(u64::from(r.readmitted));
        emit(3, &self.buf)?;
        let trip = r.trip.as_ref().map(trip_name);
        if self.last_trip.as_ref() != Some(&trip) {
            Message::new(&mut self.buf)
                .double(t)
                .uint(r.cycle)
                .flag(trip.is_some())
                .text(trip.as_deref().unwrap_or_default());
            emit(4, &self.buf)?;
            self.last_trip = Some(trip);
        }
        Ok(())
    }
}

/// The `/log_stats` message: the time of the last record, records written, records dropped.
pub(crate) fn stats_message(t_ns: u64, records: u64, dropped: u64) -> Vec<u8> {
    let mut out = Vec::new();
    Message::new(&mut out)
        .double(t_ns as f64 * 1e-9)
        .uint(records)
        .uint(dropped);
    out
}

/// The `/solver` message of cycle `cycle` at `t_ns` (fields as [`LogLayout::typed_fields`]).
pub(crate) fn solver_message(t_ns: u64, cycle: u64, s: &SolverSample) -> Vec<u8> {
    let mut out = Vec::new();
    Message::new(&mut out)
        .double(t_ns as f64 * 1e-9)
        .uint(cycle)
        .uint(u64::from(s.iterations))
        .double(s.primal_residual)
        .double(s.dual_residual)
        .flag(s.fallback);
    out
}

/// The field map of a protobuf message with `fields`: every field of the schema (at its
/// default when absent), in schema order; fields the schema does not name are skipped.
pub(crate) fn decode_message(
    fields: &[ProtoField],
    bytes: &[u8],
) -> Result<Map<String, Value>, String> {
    let mut out: Map<String, Value> = fields
        .iter()
        .map(|f| (f.name.clone(), default_value(f.kind)))
        .collect();
    let mut r = WireReader::new(bytes);
    while let Some((number, value)) = r.next_field().map_err(|e| e.to_string())? {
        let Some(field) = fields.iter().find(|f| f.number == number) else {
            continue;
        };
        let decoded = match (field.kind, value) {
            (ProtoKind::Double, WireValue::Fixed64(bits)) => double_value(f64::from_bits(bits)),
            (ProtoKind::Float, WireValue::Fixed32(bits)) => {
                double_value(f64::from(f32::from_bits(bits)))
            }
            (ProtoKind::UInt, WireValue::Varint(v)) => Value::from(v),
            // Two's complement: an int32/int64 varint of a negative number is its u64 bits.
            (ProtoKind::Int, WireValue::Varint(v)) => Value::from(v as i64),
            (ProtoKind::Bool, WireValue::Varint(v)) => Value::Bool(v != 0),
            (ProtoKind::Text, WireValue::Len(b)) => match std::str::from_utf8(b) {
                Ok(s) => Value::String(s.to_string()),
                Err(_) => return Err(format!("its string field `{}` is not UTF-8", field.name)),
            },
            (kind, other) => {
                return Err(format!(
                    "field `{}` (number {number}) is {kind:?} in the schema but has wire type {}",
                    field.name,
                    other.wire_type() as u8
                ))
            }
        };
        out.insert(field.name.clone(), decoded);
    }
    Ok(out)
}

fn default_value(kind: ProtoKind) -> Value {
    match kind {
        ProtoKind::Double | ProtoKind::Float => Value::from(0.0),
        ProtoKind::UInt | ProtoKind::Int => Value::from(0u64),
        ProtoKind::Bool => Value::Bool(false),
        ProtoKind::Text => Value::String(String::new()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto_schema::{descriptor_set, parse_descriptor_set, schema_name};
    use crate::TOPICS;

    #[test]
    fn every_channel_decodes_to_the_json_encoders_fields_and_values() {
        let layout = LogLayout {
            robot: "r".into(),
            sensors: vec!["a".into(), "b".into()],
            states: vec!["x".into()],
            actuators: vec!["u".into()],
        };
        let mut r = CycleRecord {
            cycle: 7,
            t_ns: 7_000_000,
            period_ns: 1_000_123,
            enabled: true,
            trip: Some(upright_core::TripReason::EStop),
            ..CycleRecord::default()
        };
        r.sensors[..2].copy_from_slice(&[0.1 + 0.2, -0.0]);
        r.fresh[1] = true;
        r.estimate[0] = 1e-300;
        r.applied[0] = -3.5;
        let mut json = Vec::new();
        let _ = crate::RecordJson::new(layout.clone()).encode(&r, |i, v| -> Result<(), ()> {
            json.push((i, v.clone()));
            Ok(())
        });
        let mut proto = Vec::new();
        let _ = RecordProto::new(layout.clone()).encode(&r, |i, b| -> Result<(), ()> {
            proto.push((i, b.to_vec()));
            Ok(())
        });
        assert_eq!(proto.len(), 5);
        for ((i, want), (j, bytes)) in json.iter().zip(&proto) {
            assert_eq!(i, j);
            let topic = TOPICS[*i];
            let set = descriptor_set(topic, &layout.typed_fields(topic));
            let fields = parse_descriptor_set(&set, &schema_name(topic)).unwrap();
            let got = decode_message(&fields, bytes).unwrap();
            assert_eq!(&Value::Object(got.clone()), want, "{topic}");
            for (name, value) in &got {
                // JSON compares -0.0 equal to 0.0: the sign is checked on its own.
                if let (Some(a), Some(b)) = (value.as_f64(), want[name].as_f64()) {
                    assert_eq!(a.to_bits(), b.to_bits(), "{topic}.{name}");
                }
            }
        }
    }

    #[test]
    fn a_field_with_the_wrong_wire_type_or_a_cut_is_an_error() {
        let fields = parse_descriptor_set(
            &descriptor_set("/timing", &LogLayout::default().typed_fields("/timing")),
            "upright.timing",
        )
        .unwrap();
        let message = stats_message(1_000_000, 5, 0);
        // Field 2 (`cycle`, a varint) sent as a double.
        let mut wrong = Vec::new();
        put_double(&mut wrong, 2, 1.0);
        let e = decode_message(&fields, &wrong).unwrap_err();
        assert!(e.contains("`cycle`"), "{e}");
        assert!(decode_message(&fields, &message[..message.len() - 1]).is_err());
    }
}
