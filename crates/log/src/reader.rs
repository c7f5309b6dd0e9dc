//! Reading upright's MCAP logs back, including files cut short by a crash (no footer).
//!
//! The reader walks the file's records itself (the `walk` module), checking every length against
//! the bytes that are there and every CRC the file stores, so no byte sequence makes it panic,
//! allocate beyond the file's size, or loop. A file the writer finished (footer and magic at its
//! end) must be intact: anything wrong is [`LogReadError::Corrupt`], with the byte offset. A
//! file without them was cut short: it is read up to the record the end cuts, and
//! [`LogContents::truncated`] says where and why.

use super::damage::{Cut, Damage, Truncation};
use super::decode::Decoder;
use super::file_end::{file_end, FileEnd, MAGIC};
use super::walk::{End, Stop, Walker};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// One channel's messages, decoded.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChannelData {
    /// Field names, in schema order (`t` first).
    pub fields: Vec<String>,
    /// One field map per message (JSON messages as they are; protobuf messages decoded, every
    /// schema field present, non-finite doubles as [`double_value`] spells them).
    pub messages: Vec<serde_json::Map<String, Value>>,
}

impl ChannelData {
    /// A numeric column (booleans as 0/1); `None` if the field does not exist.
    pub fn column(&self, field: &str) -> Option<Vec<f64>> {
        if !self.fields.iter().any(|f| f == field) {
            return None;
        }
        Some(
            self.messages
                .iter()
                .map(|m| match m.get(field) {
                    Some(Value::Bool(b)) => f64::from(u8::from(*b)),
                    Some(v) => number(v).unwrap_or(f64::NAN),
                    None => f64::NAN,
                })
                .collect(),
        )
    }
}

/// The field-map value of a double: a JSON number, or for NaN and the infinities, which JSON
/// numbers cannot hold, the text `"NaN"`, `"inf"` or `"-inf"` (what [`number`] reads back).
/// Protobuf logs keep non-finite values this way; JSON logs wrote them as `null`.
pub fn double_value(v: f64) -> Value {
    match serde_json::Number::from_f64(v) {
        Some(n) => Value::Number(n),
        None if v.is_nan() => Value::String("NaN".into()),
        None if v > 0.0 => Value::String("inf".into()),
        None => Value::String("-inf".into()),
    }
}

/// A field-map value as a number: a JSON number, a non-finite double as [`double_value`] spells
/// it, or `null` (how JSON logs wrote a non-finite double) as NaN; `None` for anything else.
pub fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::Null => Some(f64::NAN),
        Value::String(s) => match s.as_str() {
            "NaN" => Some(f64::NAN),
            "inf" => Some(f64::INFINITY),
            "-inf" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}

/// What a log file holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogContents {
    /// Channels by topic.
    pub channels: BTreeMap<String, ChannelData>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Where and why reading stopped early, if the writer did not finish the file.
    pub truncated: Option<Truncation>,
}

/// Why a log could not be read.
#[derive(Debug, thiserror::Error)]
pub enum LogReadError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A directory, a device or a pipe: not a log file.
    #[error("{path}: not a regular file")]
    NotAFile {
        /// The path.
        path: PathBuf,
    },
    /// Not an MCAP file.
    #[error("{path}: not an MCAP file ({message})")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// An MCAP file in which nothing was logged: no channel record.
    #[error(
        "{path}: empty log ({size} bytes): it holds no channel, so nothing was logged \
         (the writer stopped before the first chunk)"
    )]
    Empty {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: u64,
    },
    /// Corruption: bytes no writer would produce.
    #[error("{path}: corrupt log at byte {offset}: {damage}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Byte offset of the damaged record (or field).
        offset: u64,
        /// What is wrong.
        damage: Damage,
    },
}

/// Reads every message of `path`.
pub fn read_log(path: &Path) -> Result<LogContents, LogReadError> {
    let io = |source| LogReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    // A device or a pipe could be endless (`/dev/zero`): only regular files are read.
    if !file.metadata().map_err(io)?.is_file() {
        return Err(LogReadError::NotAFile {
            path: path.to_path_buf(),
        });
    }
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes).map_err(io)?;
    parse_log(path, &bytes)
}

/// Reads every message of `bytes`, the contents of the log file `path` (named in errors).
/// Any byte sequence gives contents or an error, in time linear in its length.
pub fn parse_log(path: &Path, bytes: &[u8]) -> Result<LogContents, LogReadError> {
    let size = bytes.len() as u64;
    let empty = || LogReadError::Empty {
        path: path.to_path_buf(),
        size,
    };
    if bytes.len() <= MAGIC.len() && MAGIC.starts_with(bytes) {
        return Err(empty());
    }
    if !bytes.starts_with(MAGIC) {
        return Err(LogReadError::NotMcap {
            path: path.to_path_buf(),
            message: "it does not start with the MCAP magic bytes".into(),
        });
    }
    let corrupt = |stop: Stop| match stop {
        Stop::Damaged { offset, damage } => LogReadError::Corrupt {
            path: path.to_path_buf(),
            offset,
            damage,
        },
        // Only a walk of the data section stops at a cut, and that is handled there.
        Stop::Cut(t) => LogReadError::Corrupt {
            path: path.to_path_buf(),
            offset: t.offset,
            damage: Damage::NoDataEnd,
        },
    };
    let contents = data_section(bytes).map_err(corrupt)?;
    if contents.channels.is_empty() {
        return Err(empty());
    }
    Ok(contents)
}

/// Decodes the data section: from the header to the data end record, whose CRC covers it.
fn data_section(bytes: &[u8]) -> Result<LogContents, Stop> {
    let (data_end, end) = match file_end(bytes)? {
        FileEnd::Finished { data_end } => (data_end, End::Bound("before the summary section")),
        FileEnd::Unfinished => (bytes.len(), End::FileCut),
    };
    let mut walker = Walker::new(&bytes[MAGIC.len()..data_end], MAGIC.len() as u64, end);
    let mut decoder = Decoder::default();
    let mut first = true;
    let mut finished_data = false;
    while let Some(record) = walker.next() {
        let r = match record {
            Ok(r) => r,
            Err(Stop::Cut(t)) => {
                decoder.out.truncated = Some(t);
                break;
            }
            Err(damaged) => return Err(damaged),
        };
        if std::mem::take(&mut first) {
            if r.opcode != 0x01 {
                return Err(damaged(r.offset, Damage::NoHeader { opcode: r.opcode }));
            }
        } else if r.opcode == 0x0F {
            data_end_crc(bytes, r.offset, r.body)?;
            let stray = data_end as u64 - walker.offset();
            if matches!(end, End::Bound(_)) && stray > 0 {
                return Err(damaged(
                    walker.offset(),
                    Damage::TrailingData { bytes: stray },
                ));
            }
            finished_data = true;
            break;
        } else {
            decoder.top_level(r)?;
        }
    }
    let stop = walker.offset();
    match (finished_data, end) {
        (true, End::FileCut) => {
            let cut = Cut::NoFooter;
            decoder.out.truncated = Some(Truncation { offset: stop, cut });
        }
        (false, End::Bound(_)) => return Err(damaged(stop, Damage::NoDataEnd)),
        (false, End::FileCut) if decoder.out.truncated.is_none() => {
            let cut = Cut::BetweenRecords;
            decoder.out.truncated = Some(Truncation { offset: stop, cut });
        }
        _ => {}
    }
    Ok(decoder.out)
}

/// Checks the data end record's CRC of everything before it (zero: not stored).
fn data_end_crc(bytes: &[u8], offset: u64, body: &[u8]) -> Result<(), Stop> {
    let stored = super::fields::Fields::new(0x0F, body)
        .u32("data_section_crc")
        .map_err(|damage| damaged(offset, damage))?;
    if stored == 0 {
        return Ok(());
    }
    // `offset` is inside `bytes`: the walker found the record there.
    let computed = super::crc32::crc32(&bytes[..offset as usize]);
    if computed != stored {
        return Err(damaged(
            offset,
            Damage::BadCrc {
                what: "data section",
                stored,
                computed,
            },
        ));
    }
    Ok(())
}

fn damaged(offset: u64, damage: Damage) -> Stop {
    Stop::Damaged { offset, damage }
}
