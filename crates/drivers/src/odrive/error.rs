//! The one error type of the ODrive driver. Leaves carry the actual and the expected values so a
//! log line is enough to see what went wrong.

use std::time::Duration;

use super::value::ValueType;

/// Everything that can go wrong in the ODrive driver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OdriveError {
    /// An output buffer cannot hold what is being encoded.
    #[error("buffer too small: need {needed} bytes, have {available}")]
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        available: usize,
    },
    /// A packet is shorter than its fixed fields.
    #[error("packet too short: {actual} bytes, need at least {minimum}")]
    PacketTooShort {
        /// Bytes received.
        actual: usize,
        /// Smallest valid length.
        minimum: usize,
    },
    /// A packet is longer than its framing can carry.
    #[error("packet too long for {framing} framing: {actual} bytes, at most {maximum}")]
    PacketTooLong {
        /// Which framing.
        framing: &'static str,
        /// Packet length.
        actual: usize,
        /// Largest allowed.
        maximum: usize,
    },
    /// A 15-bit header field (sequence number, endpoint id) has bit 15 set.
    #[error("{field} {actual:#06x} exceeds the 15-bit maximum {maximum:#06x}")]
    FieldOutOfRange {
        /// Field name.
        field: &'static str,
        /// Value given.
        actual: u16,
        /// Largest allowed.
        maximum: u16,
    },
    /// A packet decoded as a response lacks the response flag.
    #[error("not a response: seq word {actual:#06x} lacks the 0x8000 response flag")]
    NotAResponse {
        /// The seq word received.
        actual: u16,
    },
    /// A value does not have the type the endpoint declares.
    #[error("'{name}' is declared {expected}, value given is {actual}")]
    TypeMismatch {
        /// Endpoint name.
        name: String,
        /// Type of the value given.
        actual: ValueType,
        /// Type the JSON declares.
        expected: ValueType,
    },
    /// Bytes to decode as a value have the wrong length.
    #[error("{value_type} value needs {expected} bytes, got {actual}")]
    ValueLength {
        /// Type decoded.
        value_type: ValueType,
        /// Bytes given.
        actual: usize,
        /// Size of the type.
        expected: usize,
    },
    /// A number does not fit the declared type.
    #[error("{value} does not fit in {value_type}")]
    ValueOutOfRange {
        /// Number given.
        value: f64,
        /// Declared type.
        value_type: ValueType,
    },
    /// No endpoint has this name.
    #[error("unknown endpoint '{name}'; nearest: {}", nearest.join(", "))]
    UnknownEndpoint {
        /// Name asked for.
        name: String,
        /// The closest names by edit distance, closest first.
        nearest: Vec<String>,
    },
    /// The endpoint exists but is a property where a function is needed, or vice versa.
    #[error("'{name}' is a {actual}, expected a {expected}")]
    WrongEndpointKind {
        /// Endpoint name.
        name: String,
        /// What it is.
        actual: &'static str,
        /// What the operation needs.
        expected: &'static str,
    },
    /// A write to a read-only property.
    #[error("'{name}' is read-only")]
    ReadOnly {
        /// Property name.
        name: String,
    },
    /// A function call with the wrong number of inputs.
    #[error("function '{name}' takes {expected} inputs, got {actual}")]
    ArgumentCount {
        /// Function name.
        name: String,
        /// Inputs given.
        actual: usize,
        /// Inputs declared.
        expected: usize,
    },
    /// The endpoint JSON is not the documented shape.
    #[error("malformed endpoint JSON: {message}")]
    JsonFormat {
        /// What is wrong.
        message: String,
    },
    /// A property declares a type the protocol does not define.
    #[error("'{name}' has unknown type '{actual}'")]
    UnknownType {
        /// Endpoint name.
        name: String,
        /// Type string found.
        actual: String,
    },
    /// The JSON download did not end within the size limit.
    #[error("endpoint JSON exceeds {maximum} bytes (got {actual} so far)")]
    JsonTooLarge {
        /// Bytes received so far.
        actual: usize,
        /// Limit.
        maximum: usize,
    },
    /// The transport got nothing within the time allowed.
    #[error("transport read timed out after {:.3} ms", .waited.as_secs_f64() * 1e3)]
    TransportTimeout {
        /// How long it waited.
        waited: Duration,
    },
    /// The transport failed.
    #[error("transport I/O error: {message}")]
    TransportIo {
        /// The underlying error, as text.
        message: String,
    },
    /// A request got no response in time.
    #[error(
        "no response to {request} (seq {seq:#06x}) within {:.3} ms",
        .waited.as_secs_f64() * 1e3
    )]
    Timeout {
        /// What was asked, e.g. `read axis0.encoder.pos_estimate`.
        request: String,
        /// Its sequence number.
        seq: u16,
        /// How long the client waited.
        waited: Duration,
    },
    /// A response has a payload of the wrong size for its request.
    #[error("response to {request} carries {actual} bytes, expected {expected}")]
    ResponseLength {
        /// What was asked.
        request: String,
        /// Payload bytes received.
        actual: usize,
        /// Payload bytes expected.
        expected: usize,
    },
    /// The endpoint cache file could not be used.
    #[error("endpoint cache {path}: {message}")]
    Cache {
        /// Cache file.
        path: String,
        /// What failed.
        message: String,
    },
    /// An operation needs the endpoint table but the client has not connected.
    #[error("no endpoint table: connect first")]
    NotConnected,
    /// A batch slot index not from this batch.
    #[error("batch slot {actual} out of range: batch has {len} entries")]
    BatchSlot {
        /// Slot index given.
        actual: usize,
        /// Entries in the batch.
        len: usize,
    },
    /// An axis index beyond what the device has.
    #[error("axis {actual} out of range: device has {available} axes")]
    AxisOutOfRange {
        /// Axis asked for.
        actual: usize,
        /// Axes present.
        available: usize,
    },
    /// A MoCap packet whose checksum does not match.
    #[error("mocap packet checksum {actual:#04x}, expected {expected:#04x}")]
    MocapChecksum {
        /// Checksum byte received.
        actual: u8,
        /// Checksum computed.
        expected: u8,
    },
    /// A MoCap packet that does not start with the sync byte.
    #[error("mocap packet starts with {actual:#04x}, expected sync {expected:#04x}")]
    MocapSync {
        /// First byte received.
        actual: u8,
        /// The sync byte.
        expected: u8,
    },
    /// A serial port could not be opened or configured.
    #[error("serial port {path}: {message}")]
    SerialOpen {
        /// Port path, e.g. `/dev/ttyACM0` or a pty.
        path: String,
        /// What failed.
        message: String,
    },
    /// No USB device with the ODrive's ids (and the serial number asked for) is attached.
    #[error("no ODrive on USB: no device {vendor_id:04x}:{} with a native interface{}", format_product_ids(product_ids), serial_number.as_ref().map_or_else(String::new, |serial| format!(" and serial number {serial}")))]
    UsbDeviceNotFound {
        /// Vendor id looked for.
        vendor_id: u16,
        /// Product ids accepted.
        product_ids: Vec<u16>,
        /// Serial number asked for, if any.
        serial_number: Option<String>,
    },
    /// A USB operation (enumerate, open, claim, transfer) failed.
    #[error("USB {operation}: {message}")]
    Usb {
        /// What was being done.
        operation: &'static str,
        /// The underlying error, as text.
        message: String,
    },
    /// The emulator's pseudo-terminal failed.
    #[error("pseudo-terminal {operation}: {message}")]
    Pty {
        /// What was being done.
        operation: &'static str,
        /// The underlying error, as text.
        message: String,
    },
    /// A command-line or configuration option has a value that is not accepted.
    #[error("{option} '{value}' is not valid: expected {expected}")]
    InvalidOption {
        /// Option name, e.g. `--firmware`.
        option: &'static str,
        /// Value given.
        value: String,
        /// What is accepted.
        expected: &'static str,
    },
}

/// `0d32/0d31/0d33`, for the not-found message.
fn format_product_ids(product_ids: &[u16]) -> String {
    let ids: Vec<String> = product_ids.iter().map(|id| format!("{id:04x}")).collect();
    ids.join("/")
}
