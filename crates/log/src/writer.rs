//! The writer thread: drains the queue into an MCAP file, closing a chunk every
//! [`super::FLUSH_INTERVAL`].

use super::channels::{channel_schema, RecordJson, TOPICS};
use super::layout::{LayoutError, LogLayout};
use super::parameter_note::{parameters_schema, ParameterNote, PARAMETERS_TOPIC};
use super::record::CycleRecord;
use mcap::records::{MessageHeader, Metadata};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Records the queue holds: 4 s at 1 kHz.
pub(crate) const QUEUE_CAPACITY: usize = 4096;
/// Parameter notes the second queue holds (parameters change a few times a run).
const NOTE_CAPACITY: usize = 256;

/// The loop's end of the `/parameters` queue ([`LogHandle::take_notes`]): never blocks.
pub struct NoteSender {
    producer: rtrb::Producer<ParameterNote>,
}

impl NoteSender {
    /// Queues `note` for the file; `false` when the queue is full (the note is dropped).
    pub fn send(&mut self, note: ParameterNote) -> bool {
        self.producer.push(note).is_ok()
    }
}

/// Why a log could not be written.
#[derive(Debug, thiserror::Error)]
pub enum LogWriterError {
    /// The file could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// The log file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("{path}: MCAP: {message}")]
    Mcap {
        /// The log file.
        path: PathBuf,
        /// What the MCAP library said.
        message: String,
    },
    /// The layout does not fit a record.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// The writer thread panicked.
    #[error("log writer thread panicked")]
    Panicked,
}

/// What a finished log holds.
#[derive(Clone, Debug, PartialEq)]
pub struct LogSummary {
    /// The file.
    pub path: PathBuf,
    /// Cycle records written.
    pub records: u64,
    /// Records dropped because the queue was full.
    pub dropped: u64,
    /// Size of the finished file (bytes).
    pub bytes: u64,
    /// Run time the records span (s): from the first cycle's stamp to the last's.
    pub span_s: f64,
}

impl LogSummary {
    /// The file's size and its rate over the run, for a summary line: `"184 kB, 92 kB/s"`.
    pub fn size_text(&self) -> String {
        let rate = if self.span_s > 0.0 {
            format!(", {}/s", human_bytes(self.bytes as f64 / self.span_s))
        } else {
            String::new()
        };
        format!("{}{rate}", human_bytes(self.bytes as f64))
    }

    /// The warning a run prints when the log is missing cycles (its queue was full).
    pub fn warning(&self) -> Option<super::LogWarning> {
        (self.dropped > 0).then(|| super::LogWarning::QueueDrops {
            dropped: self.dropped,
            cycles: self.records.saturating_add(self.dropped),
        })
    }
}

/// A second taker of every record the loop logs (a live view): offered each record right
/// after it is queued for the file, on the loop's thread, so it must never block.
pub trait RecordTee: Send {
    /// Takes `record` or drops it; never waits.
    fn offer(&mut self, record: &CycleRecord);
}

/// The loop's end of the log: push records, never block.
pub struct LogHandle {
    producer: rtrb::Producer<CycleRecord>,
    dropped: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<LogSummary, LogWriterError>>>,
    layout: LogLayout,
    tee: Option<Box<dyn RecordTee>>,
    notes: Option<rtrb::Producer<ParameterNote>>,
}

impl LogHandle {
    /// Creates `path`, writes the header, the config and the effects, and starts the writer.
    pub fn start(
        path: &Path,
        layout: LogLayout,
        config_toml: &str,
        effects_json: &str,
    ) -> Result<Self, LogWriterError> {
        Self::start_with_capacity(path, layout, config_toml, effects_json, QUEUE_CAPACITY)
    }

    /// [`LogHandle::start`] with a queue of `capacity` records.
    pub fn start_with_capacity(
        path: &Path,
        layout: LogLayout,
        config_toml: &str,
        effects_json: &str,
        capacity: usize,
    ) -> Result<Self, LogWriterError> {
        layout.validate()?;
        let mut sink = McapSink::create(path, &layout)?;
        sink.metadata("upright.config", [("robot.toml", config_toml.to_string())])?;
        sink.metadata(
            "upright.effects",
            [("effects.json", effects_json.to_string())],
        )?;
        let kept = layout.clone();
        let (producer, consumer) = rtrb::RingBuffer::new(capacity.max(1));
        let (notes, note_consumer) = rtrb::RingBuffer::new(NOTE_CAPACITY);
        let dropped = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (d, s) = (dropped.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("upright-log".into())
            .spawn(move || drain(sink, consumer, note_consumer, &d, &s))
            .map_err(|source| LogWriterError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Self {
            producer,
            dropped,
            stop,
            thread: Some(thread),
            layout: kept,
            tee: None,
            notes: Some(notes),
        })
    }

    /// The channel names the log was started with.
    pub fn layout(&self) -> &LogLayout {
        &self.layout
    }

    /// Offers every record pushed from now on to `tee` as well (replacing any earlier one).
    pub fn set_tee(&mut self, tee: Box<dyn RecordTee>) {
        self.tee = Some(tee);
    }

    /// The sender of `/parameters` notes (once: `None` after the first call).
    pub fn take_notes(&mut self) -> Option<NoteSender> {
        self.notes.take().map(|producer| NoteSender { producer })
    }

    /// Queues a record; returns `false` (and counts it) when the queue is full. Never blocks.
    pub fn push(&mut self, record: CycleRecord) -> bool {
        if let Some(tee) = self.tee.as_mut() {
            tee.offer(&record);
        }
        match self.producer.push(record) {
            Ok(()) => true,
            Err(_) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Records dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Writes every queued record, the statistics and the footer.
    pub fn finish(mut self) -> Result<LogSummary, LogWriterError> {
        self.stop.store(true, Ordering::Release);
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) | None => Err(LogWriterError::Panicked),
        }
    }
}

impl Drop for LogHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The writer thread's body.
fn drain(
    mut sink: McapSink,
    mut consumer: rtrb::Consumer<CycleRecord>,
    mut notes: rtrb::Consumer<ParameterNote>,
    dropped: &AtomicU64,
    stop: &AtomicBool,
) -> Result<LogSummary, LogWriterError> {
    let mut last_flush = Instant::now();
    loop {
        let stopping = stop.load(Ordering::Acquire);
        while let Ok(record) = consumer.pop() {
            sink.record(&record)?;
        }
        while let Ok(note) = notes.pop() {
            sink.note(&note)?;
        }
        if stopping {
            break;
        }
        if last_flush.elapsed() >= super::FLUSH_INTERVAL {
            sink.flush()?;
            last_flush = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    sink.finish(dropped.load(Ordering::Relaxed))
}

/// An open MCAP file with our channels.
struct McapSink {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    json: RecordJson,
    channels: [u16; TOPICS.len()],
    stats_channel: u16,
    /// `/parameters`, added with its first note.
    notes_channel: Option<u16>,
    sequence: u32,
    records: u64,
    last_t: u64,
}

impl McapSink {
    fn create(path: &Path, layout: &LogLayout) -> Result<Self, LogWriterError> {
        let io = |source| LogWriterError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = File::create(path).map_err(io)?;
        let options = mcap::WriteOptions::new()
            .profile("upright")
            // zstd level 9 on 256 KiB chunks, without per-message index records: a 1 kHz Bbot
            // run is 5.9x smaller than uncompressed JSON (1.98 MB -> 0.34 MB for 2 s). Level 3
            // gives 4.5x on the records; the message indexes alone were 130 kB of the 470 kB
            // (16 bytes per message), and readers seek by the chunk indexes kept. 1 MB/s of
            // records costs the writer thread under 2 % of a core.
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(9)
            .emit_message_indexes(false)
            .chunk_size(Some(256 * 1024));
        let mut writer = options
            .create(BufWriter::new(file))
            .map_err(|e| mcap_err(path, e))?;
        let mut channels = [0u16; TOPICS.len()];
        for (slot, topic) in channels.iter_mut().zip(TOPICS) {
            *slot = add_json_channel(&mut writer, topic, &layout.fields(topic), path)?;
        }
        let stats_channel = add_json_channel(
            &mut writer,
            "/log_stats",
            &["t".into(), "records".into(), "dropped".into()],
            path,
        )?;
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            json: RecordJson::new(layout.clone()),
            channels,
            stats_channel,
            notes_channel: None,
            sequence: 0,
            records: 0,
            last_t: 0,
        })
    }

    fn metadata<const K: usize>(
        &mut self,
        name: &str,
        entries: [(&str, String); K],
    ) -> Result<(), LogWriterError> {
        let metadata: BTreeMap<String, String> = entries
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        self.writer
            .write_metadata(&Metadata {
                name: name.to_string(),
                metadata,
            })
            .map_err(|e| mcap_err(&self.path, e))
    }

    fn write(&mut self, channel: u16, t_ns: u64, value: &Value) -> Result<(), LogWriterError> {
        let data = serde_json::to_vec(value).map_err(|e| LogWriterError::Mcap {
            path: self.path.clone(),
            message: e.to_string(),
        })?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(|e| mcap_err(&self.path, e))
    }

    fn record(&mut self, r: &CycleRecord) -> Result<(), LogWriterError> {
        let mut json = std::mem::replace(&mut self.json, RecordJson::new(LogLayout::default()));
        let ch = self.channels;
        let written = json.encode(r, |topic, value| self.write(ch[topic], r.t_ns, value));
        self.json = json;
        written?;
        self.records += 1;
        self.last_t = r.t_ns;
        Ok(())
    }

    fn note(&mut self, note: &ParameterNote) -> Result<(), LogWriterError> {
        let channel = match self.notes_channel {
            Some(c) => c,
            None => {
                let schema = self
                    .writer
                    .add_schema(
                        "upright.parameters",
                        "jsonschema",
                        parameters_schema().as_bytes(),
                    )
                    .map_err(|e| mcap_err(&self.path, e))?;
                let c = self
                    .writer
                    .add_channel(schema, PARAMETERS_TOPIC, "json", &BTreeMap::new())
                    .map_err(|e| mcap_err(&self.path, e))?;
                *self.notes_channel.insert(c)
            }
        };
        self.write(channel, note.t_ns, &note.to_json())
    }

    fn flush(&mut self) -> Result<(), LogWriterError> {
        self.writer.flush().map_err(|e| mcap_err(&self.path, e))
    }

    fn finish(mut self, dropped: u64) -> Result<LogSummary, LogWriterError> {
        let stats =
            json!({"t": self.last_t as f64 * 1e-9, "records": self.records, "dropped": dropped});
        self.write(self.stats_channel, self.last_t, &stats)?;
        let (records, path) = (self.records, self.path.clone());
        self.metadata(
            "upright.summary",
            [
                ("records", records.to_string()),
                ("dropped", dropped.to_string()),
            ],
        )?;
        self.writer.finish().map_err(|e| mcap_err(&path, e))?;
        let span_s = self.last_t as f64 * 1e-9;
        // Dropping the writer flushes its buffer: the file then has its final size.
        drop(self);
        let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
        Ok(LogSummary {
            path,
            records,
            dropped,
            bytes,
            span_s,
        })
    }
}

fn mcap_err(path: &Path, e: mcap::McapError) -> LogWriterError {
    LogWriterError::Mcap {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// A JSON-encoded channel with a JSON Schema naming every field (what Foxglove needs to plot).
fn add_json_channel(
    writer: &mut mcap::Writer<BufWriter<File>>,
    topic: &str,
    fields: &[String],
    path: &Path,
) -> Result<u16, LogWriterError> {
    let schema = channel_schema(topic, fields);
    let schema_id = writer
        .add_schema(&schema.name, "jsonschema", schema.text.as_bytes())
        .map_err(|e| mcap_err(path, e))?;
    writer
        .add_channel(schema_id, topic, "json", &BTreeMap::new())
        .map_err(|e| mcap_err(path, e))
}

/// `bytes` in B, kB, MB or GB (powers of 1000), three significant figures.
fn human_bytes(bytes: f64) -> String {
    let (value, unit) = match bytes {
        b if b >= 1e9 => (b / 1e9, "GB"),
        b if b >= 1e6 => (b / 1e6, "MB"),
        b if b >= 1e3 => (b / 1e3, "kB"),
        b => (b, "B"),
    };
    if unit == "B" {
        format!("{value:.0} B")
    } else {
        format!("{value:.3} {unit}")
    }
}
