//! Transport-agnostic ODrive client: JSON download, typed reads and writes by name, function
//! calls, and pipelined batches matched by sequence number.

use std::time::{Duration, Instant};

use super::batch::{Batch, Exchange};
use super::cache::EndpointCache;
use super::endpoints::{EndpointTable, Property};
use super::error::OdriveError;
use super::firmware::{FirmwareVersion, FW_VERSION_MAJOR, FW_VERSION_MINOR, PROBE_PROPERTY};
use super::packet::{Response, SequenceCounter};
use super::stream::{FrameDecoder, Framing, MAX_STREAM_PACKET_LEN};
use super::transport::Transport;
use super::value::Value;

/// Endpoint-0 offset that asks a 0.5.x device for its JSON version id (spec §4).
pub const JSON_VERSION_OFFSET: u32 = 0xFFFF_FFFF;
/// Bytes the reference client asks for per JSON chunk; the device sends what it can.
pub const DEFAULT_JSON_CHUNK_REQUEST: u16 = 512;
/// Refuse JSON downloads beyond this (a real 0.5.6 JSON is 55 KB).
pub const DEFAULT_MAX_JSON_LEN: usize = 1 << 20;
/// Read buffer: large enough for several stream frames or one USB transfer.
const RX_BUFFER_LEN: usize = 1024;

/// Client settings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClientConfig {
    /// How packets are framed on the transport.
    pub framing: Framing,
    /// How long to wait for the next response before a [`OdriveError::Timeout`].
    pub response_timeout: Duration,
    /// Requests in flight at once in [`Client::run_pipelined`].
    pub pipeline_window: usize,
    /// Bytes asked for per JSON chunk.
    pub json_chunk_request: u16,
    /// Largest JSON accepted.
    pub max_json_len: usize,
}

impl ClientConfig {
    /// Defaults for `framing`. On stream links the whole batch goes out as one burst; on USB
    /// the device has a single TX slot that it overwrites after 10 ms (spec §6), so the
    /// window is 1 unless the caller raises it.
    pub const fn new(framing: Framing) -> Self {
        Self {
            framing,
            response_timeout: Duration::from_millis(100),
            pipeline_window: match framing {
                Framing::Stream => usize::MAX,
                Framing::UsbPacket => 1,
            },
            json_chunk_request: DEFAULT_JSON_CHUNK_REQUEST,
            max_json_len: DEFAULT_MAX_JSON_LEN,
        }
    }
}

/// Counters of what the client saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ClientStats {
    /// Requests written.
    pub requests: u64,
    /// Responses matched to a request.
    pub responses: u64,
    /// Well-formed responses whose seq matched nothing outstanding (late or duplicated).
    pub stale_responses: u64,
    /// Packets that were not responses.
    pub malformed_responses: u64,
}

/// Where [`Client::connect_cached`] got its endpoint table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableSource {
    /// The cache matched the device's JSON CRC.
    Cache,
    /// Downloaded (and the cache rewritten).
    Download,
}

/// An ODrive client over any [`Transport`].
#[derive(Debug)]
pub struct Client<T> {
    transport: T,
    config: ClientConfig,
    decoder: FrameDecoder,
    seqs: SequenceCounter,
    table: Option<EndpointTable>,
    firmware: Option<FirmwareVersion>,
    tx: Vec<u8>,
    rx: Vec<u8>,
    stats: ClientStats,
}

impl<T: Transport> Client<T> {
    /// Changes how long each exchange waits for its response (e.g. patient during setup,
    /// short while a loop runs).
    pub fn set_response_timeout(&mut self, timeout: Duration) {
        self.config.response_timeout = timeout;
    }

    /// A client that has not yet loaded an endpoint table.
    pub fn new(transport: T, config: ClientConfig) -> Self {
        Self {
            transport,
            decoder: config.framing.decoder(),
            config,
            seqs: SequenceCounter::new(),
            table: None,
            firmware: None,
            tx: Vec::with_capacity(16 * MAX_STREAM_PACKET_LEN),
            rx: vec![0; RX_BUFFER_LEN],
            stats: ClientStats::default(),
        }
    }

    /// Continues numbering after `seq` (to reproduce captured traffic, or after a reconnect).
    pub fn set_last_seq(&mut self, seq: u16) {
        self.seqs = SequenceCounter::starting_after(seq);
    }

    /// The endpoint table, once connected.
    pub fn table(&self) -> Result<&EndpointTable, OdriveError> {
        self.table.as_ref().ok_or(OdriveError::NotConnected)
    }

    /// The firmware family, inferred from the table unless set.
    pub const fn firmware(&self) -> Option<FirmwareVersion> {
        self.firmware
    }

    /// Overrides the inferred firmware family.
    pub fn set_firmware(&mut self, firmware: FirmwareVersion) {
        self.firmware = Some(firmware);
    }

    /// Counters so far.
    pub const fn stats(&self) -> ClientStats {
        self.stats
    }

    /// The transport, e.g. to reach an emulated device in tests.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    /// Uses `table` without contacting the device (e.g. one the caller loaded).
    pub fn use_table(&mut self, table: EndpointTable) {
        self.firmware = Some(FirmwareVersion::infer(&table));
        self.table = Some(table);
    }

    /// Downloads and parses the endpoint JSON, then reads the firmware version where the tree
    /// has it (else the family is inferred from the names).
    pub fn connect(&mut self) -> Result<&EndpointTable, OdriveError> {
        let json = self.download_json()?;
        self.use_table(EndpointTable::from_json(&json)?);
        self.read_firmware_version()?;
        self.table()
    }

    /// Loads the table from `cache` if it matches the device, else downloads it and rewrites
    /// the cache. A 0.5.x device reports its JSON CRC directly; on 0.4.x the cached CRC is
    /// probed with one read, which the device drops silently if the CRC is stale.
    pub fn connect_cached(&mut self, cache: &EndpointCache) -> Result<TableSource, OdriveError> {
        // A damaged cache file is replaced, not fatal: the device is the source of truth.
        if let Ok(Some(table)) = cache.load() {
            if self.device_matches(&table)? {
                self.use_table(table);
                self.read_firmware_version()?;
                return Ok(TableSource::Cache);
            }
        }
        self.connect()?;
        cache.save(self.table()?)?;
        Ok(TableSource::Download)
    }

    /// The whole endpoint JSON, in chunks of whatever size the device sends.
    pub fn download_json(&mut self) -> Result<Vec<u8>, OdriveError> {
        let mut json = Vec::new();
        loop {
            let offset = u32::try_from(json.len()).map_err(|_| self.json_too_large(json.len()))?;
            let chunk =
                self.run_one(Exchange::endpoint0(offset, self.config.json_chunk_request))?;
            if chunk.reply().is_empty() {
                return Ok(json);
            }
            json.extend_from_slice(chunk.reply());
            if json.len() > self.config.max_json_len {
                return Err(self.json_too_large(json.len()));
            }
        }
    }

    /// The 0.5.x JSON version id (`json_crc << 16 | crc`), or `None` on 0.4.x.
    pub fn json_version_id(&mut self) -> Result<Option<u32>, OdriveError> {
        let exchange = self.run_one(Exchange::endpoint0(JSON_VERSION_OFFSET, 4))?;
        Ok(<[u8; 4]>::try_from(exchange.reply())
            .ok()
            .map(u32::from_le_bytes))
    }

    /// Reads property `name`.
    pub fn read(&mut self, name: &str) -> Result<Value, OdriveError> {
        let property = self.table()?.property(name)?;
        self.run_one(Exchange::read(format!("read {name}"), property))?
            .value()
    }

    /// Reads property `name` as an `f32` (any numeric type).
    pub fn read_f32(&mut self, name: &str) -> Result<f32, OdriveError> {
        Ok(self.read(name)?.as_f64() as f32)
    }

    /// Writes `value` (of exactly the declared type) to `name` and waits for the ack.
    pub fn write(&mut self, name: &str, value: Value) -> Result<(), OdriveError> {
        self.write_with(name, value, true)
    }

    /// Writes a number to `name`, converted to the declared type (for enum-typed properties
    /// whose width differs between firmware versions).
    pub fn write_number(&mut self, name: &str, number: f64) -> Result<(), OdriveError> {
        let value = Value::from_f64(self.table()?.property(name)?.value_type, number)?;
        self.write(name, value)
    }

    /// Writes without asking for an ack: no round trip, and no confirmation.
    pub fn write_without_ack(&mut self, name: &str, value: Value) -> Result<(), OdriveError> {
        self.write_with(name, value, false)
    }

    /// Calls function `name`: writes each input, triggers, reads each output, one round trip
    /// at a time as the reference client does.
    pub fn call(&mut self, name: &str, inputs: &[Value]) -> Result<Vec<Value>, OdriveError> {
        let function = self.table()?.function(name)?.clone();
        if inputs.len() != function.inputs.len() {
            return Err(OdriveError::ArgumentCount {
                name: name.to_owned(),
                actual: inputs.len(),
                expected: function.inputs.len(),
            });
        }
        let mut exchanges = Vec::with_capacity(inputs.len() + 1 + function.outputs.len());
        for (argument, &value) in function.inputs.iter().zip(inputs) {
            let arg_name = format!("{name}.{}", argument.name);
            exchanges.push(Exchange::write(
                format!("write {arg_name}"),
                &arg_name,
                argument.property,
                value,
                true,
            )?);
        }
        exchanges.push(Exchange::trigger(format!("call {name}"), function.trigger));
        for argument in &function.outputs {
            exchanges.push(Exchange::read(
                format!("read {name}.{}", argument.name),
                argument.property,
            ));
        }
        self.run_exchanges(&mut exchanges, 1)?;
        let outputs = exchanges.get(inputs.len() + 1..).unwrap_or_default();
        outputs.iter().map(Exchange::value).collect()
    }

    /// Runs `batch` pipelined: up to [`ClientConfig::pipeline_window`] requests go out in one
    /// burst, and responses are matched by sequence number in whatever order they come.
    pub fn run_pipelined(&mut self, batch: &mut Batch) -> Result<(), OdriveError> {
        let window = self.config.pipeline_window;
        self.run_exchanges(batch.exchanges_mut(), window)
    }

    /// Runs `batch` one request at a time (for comparison, and for USB).
    pub fn run_sequential(&mut self, batch: &mut Batch) -> Result<(), OdriveError> {
        self.run_exchanges(batch.exchanges_mut(), 1)
    }

    fn write_with(&mut self, name: &str, value: Value, ack: bool) -> Result<(), OdriveError> {
        let property: Property = self.table()?.property(name)?;
        self.run_one(Exchange::write(
            format!("write {name}"),
            name,
            property,
            value,
            ack,
        )?)?;
        Ok(())
    }

    fn read_firmware_version(&mut self) -> Result<(), OdriveError> {
        let table = self.table()?;
        if !(table.contains(FW_VERSION_MAJOR) && table.contains(FW_VERSION_MINOR)) {
            return Ok(());
        }
        let major = self.read(FW_VERSION_MAJOR)?.as_f64() as u8;
        let minor = self.read(FW_VERSION_MINOR)?.as_f64() as u8;
        if let Some(firmware) = FirmwareVersion::from_version(major, minor) {
            self.firmware = Some(firmware);
        }
        Ok(())
    }

    fn device_matches(&mut self, table: &EndpointTable) -> Result<bool, OdriveError> {
        if let Some(version_id) = self.json_version_id()? {
            return Ok((version_id >> 16) as u16 == table.json_crc());
        }
        let Some((name, property)) = probe_property(table) else {
            return Ok(false);
        };
        let mut probe = [Exchange::read(format!("probe read {name}"), property)];
        match self.run_with_crc(&mut probe, 1, table.json_crc()) {
            Ok(()) => Ok(true),
            Err(OdriveError::Timeout { .. }) => Ok(false),
            Err(error) => Err(error),
        }
    }

    fn json_too_large(&self, actual: usize) -> OdriveError {
        OdriveError::JsonTooLarge {
            actual,
            maximum: self.config.max_json_len,
        }
    }

    fn run_one(&mut self, exchange: Exchange) -> Result<Exchange, OdriveError> {
        let mut one = [exchange];
        self.run_exchanges(&mut one, 1)?;
        let [exchange] = one;
        Ok(exchange)
    }

    fn run_exchanges(
        &mut self,
        exchanges: &mut [Exchange],
        window: usize,
    ) -> Result<(), OdriveError> {
        // Endpoint-0 requests ignore the CRC, so a missing table is fine for them.
        let json_crc = self.table.as_ref().map_or(0, EndpointTable::json_crc);
        self.run_with_crc(exchanges, window, json_crc)
    }

    /// Sends while fewer than `window` requests are outstanding, then waits for progress.
    fn run_with_crc(
        &mut self,
        exchanges: &mut [Exchange],
        window: usize,
        json_crc: u16,
    ) -> Result<(), OdriveError> {
        exchanges.iter_mut().for_each(Exchange::reset);
        let window = window.max(1);
        let mut next = 0;
        let mut outstanding = 0;
        while next < exchanges.len() || outstanding > 0 {
            self.tx.clear();
            while outstanding < window {
                let Some(exchange) = exchanges.get_mut(next) else {
                    break;
                };
                exchange.seq = self.seqs.next_seq();
                self.frame_request(exchange, json_crc)?;
                if exchange.wants_response() {
                    exchange.pending = true;
                    outstanding += 1;
                }
                next += 1;
            }
            self.flush()?;
            if outstanding > 0 {
                self.await_progress(exchanges, &mut outstanding)?;
            }
        }
        Ok(())
    }

    /// Appends the framed request to the burst (USB: sends it, one packet per transfer).
    fn frame_request(&mut self, exchange: &Exchange, json_crc: u16) -> Result<(), OdriveError> {
        let mut packet = [0u8; MAX_STREAM_PACKET_LEN];
        let len = exchange.request(json_crc).encode(&mut packet)?;
        let start = self.tx.len();
        self.tx
            .resize(start + self.config.framing.max_frame_len(), 0);
        let framed = self.config.framing.encode(
            packet.get(..len).unwrap_or_default(),
            self.tx.get_mut(start..).unwrap_or_default(),
        )?;
        self.tx.truncate(start + framed);
        self.stats.requests += 1;
        if self.config.framing == Framing::UsbPacket {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), OdriveError> {
        if !self.tx.is_empty() {
            self.transport.write(&self.tx)?;
            self.tx.clear();
        }
        Ok(())
    }

    /// Reads until at least one outstanding request is answered, or the timeout passes.
    fn await_progress(
        &mut self,
        exchanges: &mut [Exchange],
        outstanding: &mut usize,
    ) -> Result<(), OdriveError> {
        let timeout = self.config.response_timeout;
        // Time left, not a deadline: `Instant + Duration::MAX` would panic.
        let start = Instant::now();
        let before = *outstanding;
        while *outstanding == before {
            let remaining = timeout.saturating_sub(start.elapsed());
            let read = if remaining.is_zero() {
                Err(OdriveError::TransportTimeout { waited: timeout })
            } else {
                self.transport.read(&mut self.rx, remaining)
            };
            match read {
                Ok(received) => self.deliver(Some(received), exchanges, outstanding)?,
                Err(OdriveError::TransportTimeout { .. }) => {
                    // A response cut short may have swallowed a complete one behind it.
                    self.deliver(None, exchanges, outstanding)?;
                    if *outstanding == before {
                        return Err(timeout_error(exchanges, timeout));
                    }
                }
                Err(error) => return Err(error),
            }
        }
        Ok(())
    }

    /// Decodes the first `received` bytes of the read buffer, or with `None` flushes the
    /// decoder because the line went idle, matching each packet to its exchange.
    fn deliver(
        &mut self,
        received: Option<usize>,
        exchanges: &mut [Exchange],
        outstanding: &mut usize,
    ) -> Result<(), OdriveError> {
        let mut failure = None;
        let stats = &mut self.stats;
        let on_packet = |packet: &[u8]| {
            if let Err(error) = accept_response(packet, exchanges, outstanding, stats) {
                failure.get_or_insert(error);
            }
        };
        match received {
            Some(len) => self
                .decoder
                .feed(self.rx.get(..len).unwrap_or_default(), on_packet),
            None => self.decoder.flush_idle(on_packet),
        }
        failure.map_or(Ok(()), Err)
    }
}

/// Matches one received packet to its outstanding exchange.
fn accept_response(
    packet: &[u8],
    exchanges: &mut [Exchange],
    outstanding: &mut usize,
    stats: &mut ClientStats,
) -> Result<(), OdriveError> {
    let Ok(response) = Response::decode(packet) else {
        stats.malformed_responses += 1;
        return Ok(());
    };
    let Some(exchange) = exchanges
        .iter_mut()
        .find(|exchange| exchange.pending && exchange.seq == response.seq)
    else {
        stats.stale_responses += 1;
        return Ok(());
    };
    exchange.pending = false;
    *outstanding -= 1;
    stats.responses += 1;
    exchange.accept(response.payload)
}

/// The timeout names the oldest request still waiting: the device answers in order, so that is
/// the one that was lost.
fn timeout_error(exchanges: &[Exchange], waited: Duration) -> OdriveError {
    let oldest = exchanges.iter().find(|exchange| exchange.pending);
    OdriveError::Timeout {
        request: oldest.map_or_else(String::new, |exchange| exchange.label().to_owned()),
        seq: oldest.map_or(0, |exchange| exchange.seq),
        waited,
    }
}

/// A readable property to probe a cached CRC with: [`PROBE_PROPERTY`] if present.
fn probe_property(table: &EndpointTable) -> Option<(String, Property)> {
    if let Ok(property) = table.property(PROBE_PROPERTY) {
        return Some((PROBE_PROPERTY.to_owned(), property));
    }
    table.iter().find_map(|(name, endpoint)| match endpoint {
        super::endpoints::Endpoint::Property(property) => Some((name.to_owned(), *property)),
        super::endpoints::Endpoint::Function(_) => None,
    })
}
