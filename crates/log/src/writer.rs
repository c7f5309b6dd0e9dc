//! The writer thread: drains the queue into an MCAP file, closing a chunk every
//! [`super::FLUSH_INTERVAL`].

use super::channels::TOPICS;
use super::encoding::{add_channel, MessageEncoding, RecordEncoder, SOLVER_TOPIC, STATS_TOPIC};
use super::layout::{LayoutError, LogLayout};
use super::mcap_out::McapOut;
use super::parameter_note::{parameters_schema, ParameterNote, PARAMETERS_TOPIC};
use super::record::{CycleRecord, SolverSample};
use mcap::records::{MessageHeader, Metadata};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The zstd level of the chunks (BENCHMARKS.md, "Log size": sizes and the writer's CPU).
const ZSTD_LEVEL: i32 = 14;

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
        let encoding = MessageEncoding::for_layout(&layout);
        Self::start_encoded(path, layout, config_toml, effects_json, capacity, encoding)
    }

    /// [`LogHandle::start_with_capacity`] writing the per-cycle messages in `encoding` (what
    /// [`MessageEncoding::for_layout`] picks otherwise: protobuf, or JSON for names protobuf
    /// cannot hold).
    pub fn start_encoded(
        path: &Path,
        layout: LogLayout,
        config_toml: &str,
        effects_json: &str,
        capacity: usize,
        encoding: MessageEncoding,
    ) -> Result<Self, LogWriterError> {
        layout.validate()?;
        let mut sink = McapSink::create(path, &layout, encoding)?;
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
    writer: McapOut<BufWriter<File>>,
    encoder: RecordEncoder,
    channels: [u16; TOPICS.len()],
    stats_channel: u16,
    /// `/parameters`, added with its first note.
    notes_channel: Option<u16>,
    /// `/solver`, added with the first record that has a solve (an LQR run has none).
    solver_channel: Option<u16>,
    /// The encoding and layout the lazily added channels are declared in.
    encoding: MessageEncoding,
    layout: LogLayout,
    /// The last sequence number of each channel (MCAP counts messages per channel).
    sequences: BTreeMap<u16, u32>,
    records: u64,
    last_t: u64,
}

impl McapSink {
    fn create(
        path: &Path,
        layout: &LogLayout,
        encoding: MessageEncoding,
    ) -> Result<Self, LogWriterError> {
        let io = |source| LogWriterError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = File::create(path).map_err(io)?;
        // Protobuf messages in zstd chunks of about 120 KiB, without message index records
        // (readers find messages through the chunk indexes): BENCHMARKS.md, "Log size".
        let mut writer = McapOut::new(BufWriter::new(file), "upright", ZSTD_LEVEL)
            .map_err(|e| mcap_err(path, e))?;
        let mut channels = [0u16; TOPICS.len()];
        for (slot, topic) in channels.iter_mut().zip(TOPICS) {
            *slot =
                add_channel(&mut writer, encoding, layout, topic).map_err(|e| mcap_err(path, e))?;
        }
        let stats_channel = add_channel(&mut writer, encoding, layout, STATS_TOPIC)
            .map_err(|e| mcap_err(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            encoder: RecordEncoder::new(encoding, layout),
            channels,
            stats_channel,
            notes_channel: None,
            solver_channel: None,
            encoding,
            layout: layout.clone(),
            sequences: BTreeMap::new(),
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

    /// Writes `value` as a JSON message.
    fn write(&mut self, channel: u16, t_ns: u64, value: &Value) -> Result<(), LogWriterError> {
        let data = serde_json::to_vec(value).map_err(|e| LogWriterError::Mcap {
            path: self.path.clone(),
            message: e.to_string(),
        })?;
        self.write_bytes(channel, t_ns, &data)
    }

    /// Writes a message of `data` on `channel`, numbered in the channel's sequence.
    fn write_bytes(&mut self, channel: u16, t_ns: u64, data: &[u8]) -> Result<(), LogWriterError> {
        let sequence = self.sequences.entry(channel).or_insert(0);
        *sequence = sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: channel,
            sequence: *sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| mcap_err(&self.path, e))
    }

    fn record(&mut self, r: &CycleRecord) -> Result<(), LogWriterError> {
        // The encoder is taken out while it writes through `self` (an empty stand-in meanwhile).
        let stand_in = RecordEncoder::new(MessageEncoding::Json, &LogLayout::default());
        let mut encoder = std::mem::replace(&mut self.encoder, stand_in);
        let ch = self.channels;
        let written = encoder.encode(r, |topic, data| self.write_bytes(ch[topic], r.t_ns, data));
        self.encoder = encoder;
        written?;
        if let Some(solve) = &r.solver {
            self.solve(r, solve)?;
        }
        self.records += 1;
        self.last_t = r.t_ns;
        Ok(())
    }

    /// Writes `r`'s `/solver` message, adding the channel with the first.
    fn solve(&mut self, r: &CycleRecord, solve: &SolverSample) -> Result<(), LogWriterError> {
        let channel = match self.solver_channel {
            Some(c) => c,
            None => {
                let c = add_channel(&mut self.writer, self.encoding, &self.layout, SOLVER_TOPIC)
                    .map_err(|e| mcap_err(&self.path, e))?;
                *self.solver_channel.insert(c)
            }
        };
        let data = self.encoder.solver(r.t_ns, r.cycle, solve);
        self.write_bytes(channel, r.t_ns, &data)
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
        let stats = self.encoder.stats(self.last_t, self.records, dropped);
        self.write_bytes(self.stats_channel, self.last_t, &stats)?;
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
