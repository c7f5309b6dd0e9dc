//! Turning the records of a log's data section into channels, messages and metadata: schema,
//! channel, message and metadata records decoded through [`Fields`], chunks opened and their
//! records walked within the chunk, everything that cannot be right reported as [`Damage`].

use super::crc32::crc32;
use super::damage::Damage;
use super::fields::Fields;
use super::proto_message::decode_message;
use super::proto_schema::{parse_descriptor_set, ProtoField};
use super::reader::LogContents;
use super::walk::{End, RawRecord, Stop, Walker};
use serde_json::Value;
use std::collections::BTreeMap;

/// How a channel's messages are decoded.
#[derive(Clone, Debug)]
enum Decoding {
    /// JSON objects (upright's logs before protobuf, and ones whose names protobuf cannot hold).
    Json,
    /// Protobuf messages of the schema's fields.
    Protobuf(Vec<ProtoField>),
    /// An encoding upright does not read: the messages are skipped.
    Skip,
}

/// A channel as its record defined it.
struct ChannelInfo {
    topic: String,
    decoding: Decoding,
}

/// A schema as its record defined it.
#[derive(Clone, Default)]
struct SchemaInfo {
    /// Field names in schema order.
    fields: Vec<String>,
    /// The fields of a protobuf schema.
    proto: Option<Vec<ProtoField>>,
}

/// The decoded log so far.
#[derive(Default)]
pub(crate) struct Decoder {
    /// What the caller gets back.
    pub(crate) out: LogContents,
    /// Schemas by id.
    schemas: BTreeMap<u16, SchemaInfo>,
    channels: BTreeMap<u16, ChannelInfo>,
}

impl Decoder {
    /// Decodes one record of the data section (not the header or the data end record).
    pub(crate) fn top_level(&mut self, r: RawRecord<'_>) -> Result<(), Stop> {
        let damaged = |damage| Stop::Damaged {
            offset: r.offset,
            damage,
        };
        match r.opcode {
            0x01 => Err(damaged(Damage::OutOfPlace {
                opcode: r.opcode,
                place: "after the first record (a log has one header)",
            })),
            0x02 => Err(damaged(Damage::OutOfPlace {
                opcode: r.opcode,
                place: "inside the data section",
            })),
            0x06 => self.chunk(r),
            0x03 | 0x04 | 0x05 | 0x0C => self.content(r).map_err(damaged),
            // Indexes, statistics and attachments: nothing upright reads.
            _ => Ok(()),
        }
    }

    /// A chunk: its header checked, its records walked within it.
    fn chunk(&mut self, r: RawRecord<'_>) -> Result<(), Stop> {
        let damaged = |damage| Stop::Damaged {
            offset: r.offset,
            damage,
        };
        let mut f = Fields::new(r.opcode, r.body);
        f.u64("message_start_time").map_err(damaged)?;
        f.u64("message_end_time").map_err(damaged)?;
        let declared = f.u64("uncompressed_size").map_err(damaged)?;
        let stored = f.u32("uncompressed_crc").map_err(damaged)?;
        let compression = f.string("compression").map_err(damaged)?;
        let stored_records = f.bytes_u64("records").map_err(damaged)?;
        let inflated;
        let records = match compression {
            "" => stored_records,
            "zstd" => {
                inflated = inflate(stored_records, declared).map_err(damaged)?;
                &inflated[..]
            }
            other => {
                return Err(damaged(Damage::Compressed {
                    compression: shown(other),
                }))
            }
        };
        if declared != records.len() as u64 {
            return Err(damaged(Damage::ChunkSize {
                declared,
                actual: records.len() as u64,
            }));
        }
        if stored != 0 {
            let computed = crc32(records);
            if computed != stored {
                return Err(damaged(Damage::BadCrc {
                    what: "chunk",
                    stored,
                    computed,
                }));
            }
        }
        // Inner records of a compressed chunk have no file offset of their own: errors in them
        // point at the chunk.
        let base = if compression.is_empty() {
            r.offset + 9 + (r.body.len() - f.rest().len() - records.len()) as u64
        } else {
            r.offset
        };
        for inner in Walker::new(records, base, End::Bound("in its chunk")) {
            let inner = inner?;
            if !matches!(inner.opcode, 0x03..=0x05) {
                return Err(Stop::Damaged {
                    offset: inner.offset,
                    damage: Damage::OutOfPlace {
                        opcode: inner.opcode,
                        place:
                            "inside a chunk, which holds only schema, channel and message records",
                    },
                });
            }
            self.content(inner).map_err(|damage| Stop::Damaged {
                offset: inner.offset,
                damage,
            })?;
        }
        Ok(())
    }

    /// A schema, channel, message or metadata record.
    fn content(&mut self, r: RawRecord<'_>) -> Result<(), Damage> {
        let mut f = Fields::new(r.opcode, r.body);
        match r.opcode {
            0x03 => self.schema(&mut f),
            0x04 => self.channel(&mut f),
            0x05 => self.message(&mut f),
            _ => {
                let name = f.string("name")?.to_string();
                let entries = f.map("metadata")?;
                self.out.metadata.insert(name, entries);
                Ok(())
            }
        }
    }

    fn schema(&mut self, f: &mut Fields<'_>) -> Result<(), Damage> {
        let id = f.u16("id")?;
        let name = f.string("name")?;
        let encoding = f.string("encoding")?;
        let data = f.bytes_u32("data")?;
        let info = match encoding {
            "jsonschema" => SchemaInfo {
                fields: schema_fields(data).map_err(|error| Damage::BadJson {
                    what: format!("schema `{}`", shown(name)),
                    error,
                })?,
                proto: None,
            },
            "protobuf" => {
                let proto =
                    parse_descriptor_set(data, name).map_err(|error| Damage::BadProtobuf {
                        what: format!("schema `{}`", shown(name)),
                        expected: "FileDescriptorSet",
                        error,
                    })?;
                SchemaInfo {
                    fields: proto.iter().map(|f| f.name.clone()).collect(),
                    proto: Some(proto),
                }
            }
            _ => SchemaInfo::default(),
        };
        self.schemas.insert(id, info);
        Ok(())
    }

    fn channel(&mut self, f: &mut Fields<'_>) -> Result<(), Damage> {
        let id = f.u16("id")?;
        let schema_id = f.u16("schema_id")?;
        let topic = f.string("topic")?.to_string();
        let encoding = f.string("message_encoding")?;
        f.map("metadata")?;
        let schema = match self.schemas.get(&schema_id) {
            Some(schema) => schema.clone(),
            None if schema_id == 0 => SchemaInfo::default(),
            None => {
                return Err(Damage::UnknownSchema {
                    topic: shown(&topic),
                    schema_id,
                })
            }
        };
        let decoding = match (encoding, schema.proto) {
            ("json", _) => Decoding::Json,
            ("protobuf", Some(fields)) => Decoding::Protobuf(fields),
            _ => Decoding::Skip,
        };
        self.out.channels.entry(topic.clone()).or_default().fields = schema.fields;
        self.channels.insert(id, ChannelInfo { topic, decoding });
        Ok(())
    }

    fn message(&mut self, f: &mut Fields<'_>) -> Result<(), Damage> {
        let channel_id = f.u16("channel_id")?;
        f.u32("sequence")?;
        f.u64("log_time")?;
        f.u64("publish_time")?;
        let channel = self
            .channels
            .get(&channel_id)
            .ok_or(Damage::UnknownChannel { channel_id })?;
        let message = match &channel.decoding {
            Decoding::Skip => return Ok(()),
            Decoding::Json => match serde_json::from_slice::<Value>(f.rest()) {
                Ok(Value::Object(m)) => m,
                Ok(_) => return Err(bad_message(&channel.topic, "not an object".into())),
                Err(e) => return Err(bad_message(&channel.topic, e.to_string())),
            },
            Decoding::Protobuf(fields) => {
                decode_message(fields, f.rest()).map_err(|error| Damage::BadProtobuf {
                    what: format!("a message on `{}`", shown(&channel.topic)),
                    expected: "message of its schema",
                    error,
                })?
            }
        };
        if let Some(ch) = self.out.channels.get_mut(&channel.topic) {
            ch.messages.push(message);
        }
        Ok(())
    }
}

fn bad_message(topic: &str, error: String) -> Damage {
    Damage::BadJson {
        what: format!("a message on `{}`", shown(topic)),
        error,
    }
}

/// Field names of a JSON Schema, in the writer's order (serde_json keeps insertion order here:
/// the `preserve_order` feature).
fn schema_fields(data: &[u8]) -> Result<Vec<String>, String> {
    match serde_json::from_slice::<Value>(data) {
        Ok(Value::Object(schema)) => Ok(match schema.get("properties") {
            Some(Value::Object(props)) => props.keys().cloned().collect(),
            _ => Vec::new(),
        }),
        Ok(_) => Err("not an object".into()),
        Err(e) => Err(e.to_string()),
    }
}

/// Text from the file as it may be shown in a message: escaped, at most 32 characters.
/// Largest uncompressed chunk inflated (upright writes ~120 KiB chunks; other writers a few MB).
const MAX_INFLATED: u64 = 256 * 1024 * 1024;

/// The records of a zstd chunk, inflated to exactly `declared` bytes.
fn inflate(compressed: &[u8], declared: u64) -> Result<Vec<u8>, Damage> {
    if declared > MAX_INFLATED {
        return Err(Damage::ChunkTooLarge {
            declared,
            limit: MAX_INFLATED,
        });
    }
    // The decoder never writes past `declared` bytes: a larger frame is an error, not a bigger
    // allocation.
    let out =
        zstd::bulk::decompress(compressed, declared as usize).map_err(|e| Damage::Inflate {
            declared,
            reason: e.to_string(),
        })?;
    if out.len() as u64 != declared {
        return Err(Damage::Inflate {
            declared,
            reason: format!("it inflates to {} bytes", out.len()),
        });
    }
    Ok(out)
}

fn shown(text: &str) -> String {
    let mut out: String = text
        .chars()
        .take(32)
        .flat_map(char::escape_default)
        .collect();
    if text.chars().count() > 32 {
        out.push('…');
    }
    out
}

#[cfg(test)]
mod inflate_tests {
    use super::{inflate, Damage, MAX_INFLATED};

    #[test]
    fn a_zstd_chunk_inflates_to_exactly_its_declared_size_or_is_damage() {
        let records = b"upright records ".repeat(100);
        let packed = zstd::bulk::compress(&records, 9).unwrap();
        assert_eq!(inflate(&packed, records.len() as u64).unwrap(), records);
        // A size claim the frame does not fill, or one it overflows: damage, never a panic.
        let short = inflate(&packed, records.len() as u64 + 1).unwrap_err();
        assert!(matches!(short, Damage::Inflate { .. }), "{short}");
        let long = inflate(&packed, records.len() as u64 - 1).unwrap_err();
        assert!(matches!(long, Damage::Inflate { .. }), "{long}");
        // A corrupted frame is an error or other bytes (which the chunk's CRC then refuses).
        let mut bad = packed.clone();
        bad[packed.len() / 2] ^= 0xFF;
        assert!(inflate(&bad, records.len() as u64).map_or(true, |out| out != records));
        // A claim of terabytes is refused before any allocation.
        let huge = inflate(&packed, u64::MAX).unwrap_err();
        assert!(
            matches!(
                huge,
                Damage::ChunkTooLarge {
                    limit: MAX_INFLATED,
                    ..
                }
            ),
            "{huge}"
        );
    }
}
