//! What can be wrong inside an MCAP log, and where a crash-truncated one stops: the reader's two
//! verdicts on a file that does not read to its end. A [`Damage`] is corruption (the bytes say
//! something impossible); a [`Truncation`] is a file the writer did not finish.

/// The name of an MCAP record opcode, for messages.
pub(crate) fn record_name(opcode: u8) -> &'static str {
    match opcode {
        0x01 => "header",
        0x02 => "footer",
        0x03 => "schema",
        0x04 => "channel",
        0x05 => "message",
        0x06 => "chunk",
        0x07 => "message index",
        0x08 => "chunk index",
        0x09 => "attachment",
        0x0A => "attachment index",
        0x0B => "statistics",
        0x0C => "metadata",
        0x0D => "metadata index",
        0x0E => "summary offset",
        0x0F => "data end",
        _ => "unknown",
    }
}

/// Corruption found in a log (the byte offset is carried beside it).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Damage {
    /// A record's length field reaches past the bytes that can hold it.
    #[error(
        "the {} record (opcode 0x{opcode:02x}) claims {length} bytes, only {available} remain {within}",
        record_name(*opcode)
    )]
    LengthPastEnd {
        /// The record's opcode.
        opcode: u8,
        /// Its length field.
        length: u64,
        /// Bytes left for its body.
        available: u64,
        /// What bounds it ("in the file", "before the summary section", "in its chunk").
        within: &'static str,
    },
    /// Fewer than the 9 bytes of a record header are left where a record must be.
    #[error("a record header needs 9 bytes, only {available} remain {within}")]
    HeaderCut {
        /// Bytes left.
        available: u64,
        /// What bounds it.
        within: &'static str,
    },
    /// An opcode MCAP does not define (upright writes only 0x01 to 0x0f).
    #[error("unknown record opcode 0x{opcode:02x}")]
    UnknownOpcode {
        /// The opcode.
        opcode: u8,
    },
    /// The first record after the magic is not a header.
    #[error(
        "the first record is a {} record (opcode 0x{opcode:02x}), not the header",
        record_name(*opcode)
    )]
    NoHeader {
        /// Its opcode.
        opcode: u8,
    },
    /// A record where MCAP does not allow it.
    #[error("a {} record {place}", record_name(*opcode))]
    OutOfPlace {
        /// Its opcode.
        opcode: u8,
        /// Where it is ("inside a chunk, which holds only schemas, channels and messages").
        place: &'static str,
    },
    /// A field of a record does not fit in the record.
    #[error("{} record: its field `{field}` runs past the end of the record", record_name(*opcode))]
    Field {
        /// The record's opcode.
        opcode: u8,
        /// The field.
        field: &'static str,
    },
    /// A text field of a record is not UTF-8.
    #[error("{} record: its field `{field}` is not UTF-8 text", record_name(*opcode))]
    NotUtf8 {
        /// The record's opcode.
        opcode: u8,
        /// The field.
        field: &'static str,
    },
    /// A stored CRC does not match the bytes it covers.
    #[error("{what} CRC mismatch: stored {stored:08x}, computed {computed:08x}")]
    BadCrc {
        /// "chunk", "data section", "summary section".
        what: &'static str,
        /// The CRC in the file.
        stored: u32,
        /// The CRC of the bytes.
        computed: u32,
    },
    /// A chunk compressed with something other than zstd (upright writes zstd, reads zstd and
    /// uncompressed chunks).
    #[error(
        "the chunk is compressed with `{compression}`; upright reads zstd and uncompressed chunks"
    )]
    Compressed {
        /// The compression named in the chunk (escaped, at most 32 characters).
        compression: String,
    },
    /// A zstd chunk that does not inflate to the size it declares.
    #[error("the zstd chunk does not inflate to its declared {declared} bytes: {reason}")]
    Inflate {
        /// Its `uncompressed_size`.
        declared: u64,
        /// What went wrong (the decoder's message, or the size it did inflate to).
        reason: String,
    },
    /// A compressed chunk declaring more than upright inflates (a bound against a corrupted
    /// size asking for terabytes).
    #[error(
        "the chunk declares {declared} uncompressed bytes, more than the {limit} upright inflates"
    )]
    ChunkTooLarge {
        /// Its `uncompressed_size`.
        declared: u64,
        /// The bound.
        limit: u64,
    },
    /// An uncompressed chunk whose two sizes disagree.
    #[error("the chunk declares {declared} bytes of records but holds {actual}")]
    ChunkSize {
        /// Its `uncompressed_size`.
        declared: u64,
        /// Its records' length.
        actual: u64,
    },
    /// A message on a channel no channel record defined.
    #[error("a message on channel id {channel_id}, which no channel record defines")]
    UnknownChannel {
        /// The channel id.
        channel_id: u16,
    },
    /// A channel whose schema no schema record defined.
    #[error("channel `{topic}` names schema id {schema_id}, which no schema record defines")]
    UnknownSchema {
        /// The channel's topic.
        topic: String,
        /// The schema id.
        schema_id: u16,
    },
    /// A JSON message or schema that does not parse as a JSON object.
    #[error("{what} is not a JSON object ({error})")]
    BadJson {
        /// "a message on /timing", "schema upright.timing".
        what: String,
        /// What the JSON parser said.
        error: String,
    },
    /// A protobuf schema or message that does not decode.
    #[error("{what} is not a protobuf {expected} upright reads ({error})")]
    BadProtobuf {
        /// "a message on `/timing`", "schema `upright.timing`".
        what: String,
        /// "message of its schema", "FileDescriptorSet".
        expected: &'static str,
        /// What is wrong.
        error: String,
    },
    /// A finished file whose data section has no data end record.
    #[error("the data section ends without a data end record")]
    NoDataEnd,
    /// Bytes between the data end record and the summary section.
    #[error("{bytes} stray bytes after the data end record")]
    TrailingData {
        /// How many.
        bytes: u64,
    },
    /// The file ends with the MCAP magic but its footer is damaged.
    #[error("the footer {why}")]
    BadFooter {
        /// What is wrong with it.
        why: String,
    },
}

/// Why a log that the writer did not finish stops where it does (the byte offset is carried
/// beside it). What comes before it is intact.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Cut {
    /// The file ends inside a record.
    #[error(
        "the file ends inside a {} record (it claims {length} bytes, {available} were written)",
        record_name(*opcode)
    )]
    InRecord {
        /// The record's opcode.
        opcode: u8,
        /// Its length field.
        length: u64,
        /// Bytes of its body in the file.
        available: u64,
    },
    /// The file ends inside a record header.
    #[error("the file ends inside a record header ({available} of its 9 bytes were written)")]
    InHeader {
        /// Bytes of it in the file.
        available: u64,
    },
    /// The file ends between two records, before the data end record.
    #[error("the file ends between two records, before the data end record")]
    BetweenRecords,
    /// The rest of the file is zeros: space the file system allocated, never written.
    #[error("the rest of the file ({bytes} bytes) is zeros, never written")]
    ZeroTail {
        /// How many zero bytes.
        bytes: u64,
    },
    /// The data section is complete; the summary or the footer is not.
    #[error("the data section is complete but the summary and footer after it are not")]
    NoFooter,
}

/// Where and why a log the writer did not finish stops.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("at byte {offset}: {cut}")]
pub struct Truncation {
    /// Byte offset of the first byte not read.
    pub offset: u64,
    /// Why it stops there.
    pub cut: Cut,
}
