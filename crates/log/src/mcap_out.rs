//! upright's MCAP file writer: header, metadata, zstd chunks of schema, channel and message
//! records, the data end record, and a summary section (schemas, channels, statistics, metadata
//! and chunk indexes, summary offsets) with the footer, every CRC stored.
//!
//! Why not the `mcap` crate's writer: it compresses a chunk as a stream of unknown size, and
//! zstd then picks the parameters (and tables) for large inputs, which at the levels that pay
//! off on doubles cost a third of a core at 1 kHz. Compressing each closed chunk in one call
//! tells zstd its size: level 14 on chunks under 128 KiB takes about 2 % of a core at 1 kHz and
//! gives ~12 % fewer bytes than level 9 (BENCHMARKS.md, "Log size"). It also keeps compression
//! on the writer thread (the crate's writer starts zstd worker threads beside the control loop).
//! Message index records are not written: readers find messages through the chunk indexes.

use super::crc32::{crc32, Crc32};
use super::file_end::MAGIC;
use mcap::records::{MessageHeader, Metadata};
use mcap::McapError;
use std::collections::BTreeMap;
use std::io::Write;

/// The chunk's records are compressed once this many bytes are waiting. Under 128 KiB, with
/// room for the message that crosses it: zstd's parameters for inputs up to 128 KiB pack
/// upright's records 10 % tighter at level 14 than its parameters for larger ones.
pub(crate) const CHUNK_SIZE: usize = 120 * 1024;

// Record opcodes (MCAP specification).
const OP_HEADER: u8 = 0x01;
const OP_FOOTER: u8 = 0x02;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_CHUNK_INDEX: u8 = 0x08;
const OP_STATISTICS: u8 = 0x0B;
const OP_METADATA: u8 = 0x0C;
const OP_METADATA_INDEX: u8 = 0x0D;
const OP_SUMMARY_OFFSET: u8 = 0x0E;
const OP_DATA_END: u8 = 0x0F;

/// Little-endian record fields appended to a body.
trait Put {
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    fn string(&mut self, s: &str);
    fn bytes32(&mut self, b: &[u8]);
}

impl Put for Vec<u8> {
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.bytes32(s.as_bytes());
    }
    fn bytes32(&mut self, b: &[u8]) {
        // Every field upright writes is far below 4 GiB (a chunk holds ~120 KiB).
        self.u32(b.len() as u32);
        self.extend_from_slice(b);
    }
}

/// `opcode`, the body's u64 length, the body.
fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut r = Vec::with_capacity(9 + body.len());
    r.push(opcode);
    r.u64(body.len() as u64);
    r.extend_from_slice(body);
    r
}

/// A map field: its u32 byte length, then the entries `put` appends.
fn map(entries: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut inner = Vec::new();
    entries(&mut inner);
    let mut out = Vec::with_capacity(4 + inner.len());
    out.bytes32(&inner);
    out
}

/// The records of the chunk being filled.
struct OpenChunk {
    records: Vec<u8>,
    /// First and last log time of its messages.
    times: Option<(u64, u64)>,
}

/// What the summary's chunk index says of a written chunk.
struct ChunkIndex {
    times: (u64, u64),
    offset: u64,
    length: u64,
    compressed: u64,
    uncompressed: u64,
}

/// An MCAP file being written to `W`.
pub(crate) struct McapOut<W: Write> {
    out: W,
    /// Bytes written so far (the next record's offset).
    pos: u64,
    /// CRC of everything written so far (the data section's, until the data end record).
    crc: Crc32,
    chunk: OpenChunk,
    compressor: zstd::bulk::Compressor<'static>,
    /// Schema records' bodies, by id (repeated in the summary).
    schemas: Vec<Vec<u8>>,
    /// Channel records' bodies, by id - 1.
    channels: Vec<Vec<u8>>,
    chunk_indexes: Vec<ChunkIndex>,
    /// Metadata records: offset, length, name.
    metadata: Vec<(u64, u64, String)>,
    message_counts: BTreeMap<u16, u64>,
    times: Option<(u64, u64)>,
}

impl<W: Write> McapOut<W> {
    /// Writes the magic and the header (`profile`) to `out`; chunks compress at zstd `level`.
    pub(crate) fn new(out: W, profile: &str, level: i32) -> Result<Self, McapError> {
        let mut file = Self {
            out,
            pos: 0,
            crc: Crc32::new(),
            chunk: OpenChunk {
                records: Vec::with_capacity(CHUNK_SIZE + 4096),
                times: None,
            },
            compressor: zstd::bulk::Compressor::new(level)?,
            schemas: Vec::new(),
            channels: Vec::new(),
            chunk_indexes: Vec::new(),
            metadata: Vec::new(),
            message_counts: BTreeMap::new(),
            times: None,
        };
        file.emit(MAGIC)?;
        let mut header = Vec::new();
        header.string(profile);
        header.string(concat!("upright-log ", env!("CARGO_PKG_VERSION")));
        file.emit(&record(OP_HEADER, &header))?;
        Ok(file)
    }

    /// Writes `bytes` to the file, counting them into the position and the CRC.
    fn emit(&mut self, bytes: &[u8]) -> Result<(), McapError> {
        self.out.write_all(bytes)?;
        self.pos += bytes.len() as u64;
        self.crc.update(bytes);
        Ok(())
    }

    /// Adds a schema (in the open chunk and the summary); returns its id, from 1.
    pub(crate) fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> Result<u16, McapError> {
        let id = u16::try_from(self.schemas.len() + 1).map_err(|_| McapError::TooManySchemas)?;
        let mut body = Vec::new();
        body.u16(id);
        body.string(name);
        body.string(encoding);
        body.bytes32(data);
        self.chunk.records.extend(record(OP_SCHEMA, &body));
        self.schemas.push(body);
        Ok(id)
    }

    /// Adds a channel of schema `schema_id` (in the open chunk and the summary); returns its id,
    /// from 1.
    pub(crate) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<u16, McapError> {
        let id = u16::try_from(self.channels.len() + 1).map_err(|_| McapError::TooManyChannels)?;
        let mut body = Vec::new();
        body.u16(id);
        body.u16(schema_id);
        body.string(topic);
        body.string(message_encoding);
        body.extend(map(|m| {
            for (k, v) in metadata {
                m.string(k);
                m.string(v);
            }
        }));
        self.chunk.records.extend(record(OP_CHANNEL, &body));
        self.channels.push(body);
        Ok(id)
    }

    /// Adds a message on a channel added before; the chunk is written once it is full.
    pub(crate) fn write_to_known_channel(
        &mut self,
        header: &MessageHeader,
        data: &[u8],
    ) -> Result<(), McapError> {
        if usize::from(header.channel_id).wrapping_sub(1) >= self.channels.len() {
            return Err(McapError::UnknownChannel(
                header.sequence,
                header.channel_id,
            ));
        }
        let records = &mut self.chunk.records;
        records.push(OP_MESSAGE);
        records.u64(22 + data.len() as u64);
        records.u16(header.channel_id);
        records.u32(header.sequence);
        records.u64(header.log_time);
        records.u64(header.publish_time);
        records.extend_from_slice(data);
        let t = header.log_time;
        for times in [&mut self.chunk.times, &mut self.times] {
            *times = Some(times.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        }
        *self.message_counts.entry(header.channel_id).or_insert(0) += 1;
        if self.chunk.records.len() >= CHUNK_SIZE {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Writes a metadata record (after the open chunk, which is closed first).
    pub(crate) fn write_metadata(&mut self, metadata: &Metadata) -> Result<(), McapError> {
        self.close_chunk()?;
        let mut body = Vec::new();
        body.string(&metadata.name);
        body.extend(map(|m| {
            for (k, v) in &metadata.metadata {
                m.string(k);
                m.string(v);
            }
        }));
        let r = record(OP_METADATA, &body);
        self.metadata
            .push((self.pos, r.len() as u64, metadata.name.clone()));
        self.emit(&r)
    }

    /// Compresses and writes the open chunk, if it holds anything.
    fn close_chunk(&mut self) -> Result<(), McapError> {
        if self.chunk.records.is_empty() {
            return Ok(());
        }
        let records = &self.chunk.records;
        let compressed = self.compressor.compress(records)?;
        let (start, end) = self.chunk.times.unwrap_or((0, 0));
        let mut body = Vec::with_capacity(compressed.len() + 48);
        body.u64(start);
        body.u64(end);
        body.u64(records.len() as u64);
        body.u32(crc32(records));
        body.string("zstd");
        body.u64(compressed.len() as u64);
        body.extend_from_slice(&compressed);
        let index = ChunkIndex {
            times: (start, end),
            offset: self.pos,
            length: 9 + body.len() as u64,
            compressed: compressed.len() as u64,
            uncompressed: records.len() as u64,
        };
        self.emit(&record(OP_CHUNK, &body))?;
        self.chunk_indexes.push(index);
        self.chunk.records.clear();
        self.chunk.times = None;
        Ok(())
    }

    /// Closes the open chunk and hands the file's bytes to the OS: after a crash, the file
    /// reads up to here.
    pub(crate) fn flush(&mut self) -> Result<(), McapError> {
        self.close_chunk()?;
        self.out.flush()?;
        Ok(())
    }

    /// Writes the last chunk, the data end record, the summary section, the footer and the
    /// closing magic, and flushes the file; nothing may be written after.
    pub(crate) fn finish(&mut self) -> Result<(), McapError> {
        self.close_chunk()?;
        let data_crc = self.crc.value();
        let mut end = Vec::new();
        end.u32(data_crc);
        self.emit(&record(OP_DATA_END, &end))?;
        let summary_start = self.pos;
        self.crc = Crc32::new();
        let groups = self.summary_groups();
        let mut offsets = Vec::new();
        for (opcode, records) in &groups {
            if records.is_empty() {
                continue;
            }
            let start = self.pos;
            for r in records {
                self.emit(r)?;
            }
            offsets.push((*opcode, start, self.pos - start));
        }
        let offsets_start = self.pos;
        for (opcode, start, length) in offsets {
            let mut body = vec![opcode];
            body.u64(start);
            body.u64(length);
            self.emit(&record(OP_SUMMARY_OFFSET, &body))?;
        }
        let mut footer = Vec::new();
        footer.u64(summary_start);
        footer.u64(offsets_start);
        let mut head = vec![OP_FOOTER];
        head.u64(20);
        self.emit(&head)?;
        self.emit(&footer)?;
        // The summary CRC covers the summary section and the footer up to the CRC itself.
        let summary_crc = self.crc.value();
        self.emit(&summary_crc.to_le_bytes())?;
        self.emit(MAGIC)?;
        self.out.flush()?;
        Ok(())
    }

    /// The summary section's record groups, in the order they are written.
    fn summary_groups(&self) -> Vec<(u8, Vec<Vec<u8>>)> {
        let schemas = self.schemas.iter().map(|b| record(OP_SCHEMA, b)).collect();
        let channels = self
            .channels
            .iter()
            .map(|b| record(OP_CHANNEL, b))
            .collect();
        let (start, end) = self.times.unwrap_or((0, 0));
        let mut stats = Vec::new();
        stats.u64(self.message_counts.values().sum());
        stats.u16(self.schemas.len() as u16);
        stats.u32(self.channels.len() as u32);
        stats.u32(0); // attachments
        stats.u32(self.metadata.len() as u32);
        stats.u32(self.chunk_indexes.len() as u32);
        stats.u64(start);
        stats.u64(end);
        stats.extend(map(|m| {
            for (channel, count) in &self.message_counts {
                m.u16(*channel);
                m.u64(*count);
            }
        }));
        let metadata = self
            .metadata
            .iter()
            .map(|(offset, length, name)| {
                let mut body = Vec::new();
                body.u64(*offset);
                body.u64(*length);
                body.string(name);
                record(OP_METADATA_INDEX, &body)
            })
            .collect();
        let chunks = self
            .chunk_indexes
            .iter()
            .map(|c| {
                let mut body = Vec::new();
                body.u64(c.times.0);
                body.u64(c.times.1);
                body.u64(c.offset);
                body.u64(c.length);
                body.extend(map(|_| {})); // no message index records
                body.u64(0);
                body.string("zstd");
                body.u64(c.compressed);
                body.u64(c.uncompressed);
                record(OP_CHUNK_INDEX, &body)
            })
            .collect();
        vec![
            (OP_SCHEMA, schemas),
            (OP_CHANNEL, channels),
            (OP_STATISTICS, vec![record(OP_STATISTICS, &stats)]),
            (OP_METADATA_INDEX, metadata),
            (OP_CHUNK_INDEX, chunks),
        ]
    }
}
