//! A channel's protobuf schema as the file carries it: a `FileDescriptorSet` (what Foxglove and
//! the official protobuf readers build a decoder from), written from the channel's typed fields
//! and read back into them. One proto3 file per channel, package `upright`, one message named
//! after the topic (`/sensors` is `upright.sensors`), fields numbered from 1 in message order.

use super::layout::FieldKind;
use super::proto_wire::{put_bytes, put_uint, WireReader, WireValue};

/// The protobuf package of every upright message.
const PACKAGE: &str = "upright";

// `google.protobuf.FieldDescriptorProto.Type` values upright writes or reads.
const TYPE_DOUBLE: u64 = 1;
const TYPE_FLOAT: u64 = 2;
const TYPE_INT64: u64 = 3;
const TYPE_UINT64: u64 = 4;
const TYPE_INT32: u64 = 5;
const TYPE_BOOL: u64 = 8;
const TYPE_STRING: u64 = 9;
const TYPE_UINT32: u64 = 13;
/// `LABEL_OPTIONAL`, the label of a proto3 singular field.
const LABEL_OPTIONAL: u64 = 1;
/// `LABEL_REPEATED`.
const LABEL_REPEATED: u64 = 3;

/// A field of a decoded schema.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct ProtoField {
    /// Its field number.
    pub number: u32,
    /// Its name.
    pub name: String,
    /// What it holds.
    pub kind: ProtoKind,
}

/// A field's protobuf type, as far as upright reads it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ProtoKind {
    /// `double`.
    Double,
    /// `float` (read as a double).
    Float,
    /// `uint64` or `uint32`.
    UInt,
    /// `int64` or `int32` (two's complement varint).
    Int,
    /// `bool`.
    Bool,
    /// `string`.
    Text,
}

/// The schema name of `topic`'s messages: `upright.sensors` for `/sensors`.
pub(crate) fn schema_name(topic: &str) -> String {
    format!("{PACKAGE}{}", topic.replace('/', "."))
}

/// Whether `name` may be a protobuf field name: a letter or `_`, then letters, digits, `_`.
fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Why `fields` cannot be a protobuf message: a name that is not an identifier, or one given
/// twice (a config's names are free text; such a log is written as JSON instead).
pub(crate) fn unfit_names(fields: &[(String, FieldKind)]) -> Option<String> {
    for (i, (name, _)) in fields.iter().enumerate() {
        if !is_identifier(name) {
            return Some(format!("`{name}` is not a protobuf field name"));
        }
        if fields[..i].iter().any(|(n, _)| n == name) {
            return Some(format!("`{name}` is a field name twice"));
        }
    }
    None
}

/// The `FileDescriptorSet` of `topic`'s message with `fields` (numbered from 1).
pub(crate) fn descriptor_set(topic: &str, fields: &[(String, FieldKind)]) -> Vec<u8> {
    let message_name = topic.trim_start_matches('/').replace('/', "_");
    let mut message = Vec::new();
    put_bytes(&mut message, 1, message_name.as_bytes());
    for (i, (name, kind)) in fields.iter().enumerate() {
        let mut field = Vec::new();
        put_bytes(&mut field, 1, name.as_bytes());
        put_uint(&mut field, 3, i as u64 + 1);
        put_uint(&mut field, 4, LABEL_OPTIONAL);
        let ty = match kind {
            FieldKind::Double => TYPE_DOUBLE,
            FieldKind::UInt => TYPE_UINT64,
            FieldKind::Bool => TYPE_BOOL,
            FieldKind::Text => TYPE_STRING,
        };
        put_uint(&mut field, 5, ty);
        put_bytes(&mut message, 2, &field);
    }
    let mut file = Vec::new();
    put_bytes(
        &mut file,
        1,
        format!("{PACKAGE}/{message_name}.proto").as_bytes(),
    );
    put_bytes(&mut file, 2, PACKAGE.as_bytes());
    put_bytes(&mut file, 4, &message);
    put_bytes(&mut file, 12, b"proto3");
    let mut set = Vec::new();
    put_bytes(&mut set, 1, &file);
    set
}

/// The fields of message `full_name` (`package.Message`) in the `FileDescriptorSet` `data`.
pub(crate) fn parse_descriptor_set(
    data: &[u8],
    full_name: &str,
) -> Result<Vec<ProtoField>, String> {
    let mut set = WireReader::new(data);
    while let Some((number, value)) = set.next_field().map_err(|e| e.to_string())? {
        let (1, WireValue::Len(file)) = (number, value) else {
            continue;
        };
        if let Some(fields) = find_in_file(file, full_name)? {
            return Ok(fields);
        }
    }
    Err(format!("it does not define the message `{full_name}`"))
}

/// The fields of `full_name` if the `FileDescriptorProto` `file` defines it (top level only).
fn find_in_file(file: &[u8], full_name: &str) -> Result<Option<Vec<ProtoField>>, String> {
    let mut package = "";
    let mut messages = Vec::new();
    let mut r = WireReader::new(file);
    while let Some((number, value)) = r.next_field().map_err(|e| e.to_string())? {
        match (number, value) {
            (2, WireValue::Len(p)) => package = text(p, "package")?,
            (4, WireValue::Len(m)) => messages.push(m),
            _ => {}
        }
    }
    for message in messages {
        let (name, fields) = parse_message(message)?;
        let full = if package.is_empty() {
            name.to_string()
        } else {
            format!("{package}.{name}")
        };
        if full == full_name {
            return fields.map(Some);
        }
    }
    Ok(None)
}

/// A `DescriptorProto`: its name, and its fields (or why upright cannot read them).
type MessageFields<'a> = (&'a str, Result<Vec<ProtoField>, String>);

fn parse_message(message: &[u8]) -> Result<MessageFields<'_>, String> {
    let mut name = "";
    let mut fields = Vec::new();
    let mut r = WireReader::new(message);
    while let Some((number, value)) = r.next_field().map_err(|e| e.to_string())? {
        match (number, value) {
            (1, WireValue::Len(n)) => name = text(n, "message name")?,
            (2, WireValue::Len(f)) => fields.push(f),
            _ => {}
        }
    }
    let parsed = fields
        .into_iter()
        .map(parse_field)
        .collect::<Result<Vec<_>, _>>();
    let checked = parsed.and_then(|fields| {
        for (i, f) in fields.iter().enumerate() {
            if fields[..i]
                .iter()
                .any(|g| g.number == f.number || g.name == f.name)
            {
                return Err(format!(
                    "field `{}` (number {}) is defined twice",
                    f.name, f.number
                ));
            }
        }
        Ok(fields)
    });
    Ok((name, checked))
}

/// A `FieldDescriptorProto`: name, number and a scalar type.
fn parse_field(field: &[u8]) -> Result<ProtoField, String> {
    let (mut name, mut number, mut label, mut ty) = ("", 0u64, LABEL_OPTIONAL, 0u64);
    let mut r = WireReader::new(field);
    while let Some((n, value)) = r.next_field().map_err(|e| e.to_string())? {
        match (n, value) {
            (1, WireValue::Len(v)) => name = text(v, "field name")?,
            (3, WireValue::Varint(v)) => number = v,
            (4, WireValue::Varint(v)) => label = v,
            (5, WireValue::Varint(v)) => ty = v,
            _ => {}
        }
    }
    let number = u32::try_from(number)
        .ok()
        .filter(|n| (1..1 << 29).contains(n))
        .ok_or_else(|| format!("field `{name}` has number {number}, outside 1..=536870911"))?;
    if label == LABEL_REPEATED {
        return Err(format!(
            "field `{name}` is repeated; upright reads singular fields"
        ));
    }
    let kind = match ty {
        TYPE_DOUBLE => ProtoKind::Double,
        TYPE_FLOAT => ProtoKind::Float,
        TYPE_UINT64 | TYPE_UINT32 => ProtoKind::UInt,
        TYPE_INT64 | TYPE_INT32 => ProtoKind::Int,
        TYPE_BOOL => ProtoKind::Bool,
        TYPE_STRING => ProtoKind::Text,
        other => {
            return Err(format!(
                "field `{name}` has protobuf type {other}; upright reads double, float, \
                 (u)int32/64, bool and string"
            ))
        }
    };
    Ok(ProtoField {
        number,
        name: name.to_string(),
        kind,
    })
}

fn text<'a>(bytes: &'a [u8], what: &str) -> Result<&'a str, String> {
    std::str::from_utf8(bytes).map_err(|_| format!("its {what} is not UTF-8"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fields() -> Vec<(String, FieldKind)> {
        [
            ("t", FieldKind::Double),
            ("cycle", FieldKind::UInt),
            ("tripped", FieldKind::Bool),
            ("reason", FieldKind::Text),
        ]
        .map(|(n, k)| (n.to_string(), k))
        .to_vec()
    }

    #[test]
    fn a_written_descriptor_reads_back_field_for_field() {
        let set = descriptor_set("/safety", &fields());
        let got = parse_descriptor_set(&set, &schema_name("/safety")).unwrap();
        let names: Vec<_> = got
            .iter()
            .map(|f| (f.number, f.name.as_str(), f.kind))
            .collect();
        assert_eq!(
            names,
            [
                (1, "t", ProtoKind::Double),
                (2, "cycle", ProtoKind::UInt),
                (3, "tripped", ProtoKind::Bool),
                (4, "reason", ProtoKind::Text),
            ]
        );
        let missing = parse_descriptor_set(&set, "upright.sensors").unwrap_err();
        assert!(missing.contains("upright.sensors"), "{missing}");
    }

    #[test]
    fn names_protobuf_cannot_hold_are_told() {
        assert_eq!(unfit_names(&fields()), None);
        let mut bad = fields();
        bad.push(("wheel-left".into(), FieldKind::Double));
        assert!(unfit_names(&bad).unwrap().contains("wheel-left"));
        let mut twice = fields();
        twice.push(("t".into(), FieldKind::Double));
        assert!(unfit_names(&twice).unwrap().contains("twice"));
        assert!(!is_identifier("1st") && !is_identifier("") && is_identifier("_a1"));
    }
}
