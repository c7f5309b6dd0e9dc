//! Errors of the Dynamixel layer: one enum for everything that can go wrong while framing,
//! encoding, decoding or looking things up, and the error numbers a device reports in a status.

use core::time::Duration;

use thiserror::Error;

/// The error number a device reports in the low 7 bits of a status packet's error byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Error)]
pub enum StatusError {
    /// 0x01: the device failed to process the instruction.
    #[error("result fail (0x01): the device could not process the instruction")]
    ResultFail,
    /// 0x02: undefined instruction, or Action without a Reg Write.
    #[error("instruction error (0x02): undefined instruction, or Action without Reg Write")]
    InstructionError,
    /// 0x03: the device received a packet whose CRC did not match.
    #[error("CRC error (0x03): the device received a packet whose CRC did not match")]
    CrcError,
    /// 0x04: the value is outside the item's minimum/maximum.
    #[error("data range error (0x04): value outside the item's range")]
    DataRange,
    /// 0x05: the data is shorter than the item (e.g. 2 bytes written to a 4-byte item).
    #[error("data length error (0x05): data does not cover the whole item")]
    DataLength,
    /// 0x06: the value is outside a configured limit (e.g. Goal PWM beyond PWM Limit).
    #[error("data limit error (0x06): value outside a configured limit")]
    DataLimit,
    /// 0x07: write to a read-only or undefined address, or to EEPROM while torque is on.
    #[error("access error (0x07): read-only or undefined address, or EEPROM locked by torque")]
    Access,
    /// An error number the protocol does not define (0x08..=0x7F).
    #[error("undefined device error number {0:#04x}")]
    Undefined(u8),
}

impl StatusError {
    /// The error number as sent on the wire (without the alert bit).
    pub const fn code(self) -> u8 {
        match self {
            Self::ResultFail => 0x01,
            Self::InstructionError => 0x02,
            Self::CrcError => 0x03,
            Self::DataRange => 0x04,
            Self::DataLength => 0x05,
            Self::DataLimit => 0x06,
            Self::Access => 0x07,
            Self::Undefined(code) => code & 0x7F,
        }
    }

    /// The error for a 7-bit error number; `None` for 0 (no error). The alert bit is ignored.
    pub const fn from_code(code: u8) -> Option<Self> {
        match code & 0x7F {
            0x00 => None,
            0x01 => Some(Self::ResultFail),
            0x02 => Some(Self::InstructionError),
            0x03 => Some(Self::CrcError),
            0x04 => Some(Self::DataRange),
            0x05 => Some(Self::DataLength),
            0x06 => Some(Self::DataLimit),
            0x07 => Some(Self::Access),
            other => Some(Self::Undefined(other)),
        }
    }
}

/// Everything that can go wrong in the Dynamixel layer. Leaves carry the values that were
/// expected and the ones found, so a log line is enough to diagnose a bus.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum Error {
    /// The CRC computed over the received bytes differs from the one the packet carries.
    #[error(
        "CRC mismatch: the bytes compute to {expected:#06x}, the packet carries {actual:#06x}"
    )]
    CrcMismatch {
        /// CRC computed over the bytes received.
        expected: u16,
        /// CRC carried by the packet.
        actual: u16,
    },
    /// An ID a packet cannot be addressed to (0xFD, 0xFF).
    #[error("ID {id:#04x} is neither unicast (0..=252) nor broadcast (0xFE)")]
    InvalidId {
        /// The ID given.
        id: u8,
    },
    /// A reply came from another ID than the one asked.
    #[error("unexpected ID: expected {expected}, got {actual}")]
    UnexpectedId {
        /// The ID that should have answered.
        expected: u8,
        /// The ID found.
        actual: u8,
    },
    /// The bytes end before the structure they should hold.
    #[error("truncated: needed {needed} bytes, got {got}")]
    Truncated {
        /// Bytes the structure needs.
        needed: usize,
        /// Bytes available.
        got: usize,
    },
    /// A caller-provided output buffer cannot hold the encoded packet.
    #[error("buffer too small: needed {needed} bytes, capacity {capacity}")]
    BufferTooSmall {
        /// Bytes the packet needs.
        needed: usize,
        /// Bytes the buffer has.
        capacity: usize,
    },
    /// The bytes do not start with a header `FF FF FD` followed by a reserved byte other than `FD`.
    #[error("no packet header (FF FF FD, then a reserved byte other than FD)")]
    MissingHeader,
    /// The LEN field is below the smallest legal value.
    #[error("length field {actual} below the minimum {min}")]
    LengthTooShort {
        /// Smallest legal LEN.
        min: u16,
        /// LEN found.
        actual: u16,
    },
    /// The packet is larger than the receiver accepts, or than LEN (u16) can describe.
    #[error("packet of {actual} bytes exceeds the limit of {max}")]
    PacketTooLong {
        /// Largest packet accepted, in bytes.
        max: usize,
        /// Size of the packet, in bytes.
        actual: usize,
    },
    /// The instruction byte is not a Protocol 2.0 instruction.
    #[error("unknown instruction code {code:#04x}")]
    UnknownInstruction {
        /// The instruction byte found.
        code: u8,
    },
    /// A packet of another kind than expected (e.g. an instruction where a status was awaited).
    #[error("expected instruction byte {expected:#04x}, got {actual:#04x}")]
    UnexpectedInstruction {
        /// The instruction byte expected.
        expected: u8,
        /// The instruction byte found.
        actual: u8,
    },
    /// The parameters of an instruction have the wrong length for its layout.
    #[error("{instruction} parameters: expected {expected} bytes, got {actual}")]
    ParameterLength {
        /// Name of the instruction.
        instruction: &'static str,
        /// Length the layout requires (for record lists: a multiple of it, or the minimum).
        expected: usize,
        /// Length found.
        actual: usize,
    },
    /// An option byte (factory reset scope, clear or backup operation) that is not defined.
    #[error("{instruction}: option {actual:#04x} is not defined")]
    InvalidOption {
        /// Name of the instruction.
        instruction: &'static str,
        /// The option byte found.
        actual: u8,
    },
    /// A sync write record whose data length differs from the instruction's data length.
    #[error("record for ID {id}: expected {expected} data bytes, got {actual}")]
    RecordDataLength {
        /// ID of the record.
        id: u8,
        /// Data length of the instruction.
        expected: usize,
        /// Data length of the record.
        actual: usize,
    },
    /// A fast read reply whose blocks do not add up to what the request implies.
    #[error("fast read reply: {actual} bytes of blocks, the request implies {expected}")]
    ReplyLength {
        /// Bytes the request implies.
        expected: usize,
        /// Bytes found.
        actual: usize,
    },
    /// A device answered with an error number in its status packet.
    #[error("device {id}: {error}{}", if *alert { " (alert: hardware error)" } else { "" })]
    Device {
        /// ID of the device.
        id: u8,
        /// The error it reported.
        error: StatusError,
        /// Whether the alert bit (hardware error) was set too.
        alert: bool,
    },
    /// A control table item name that does not exist.
    #[error("no control table item named {name:?}; nearest: {}", suggestions.join(", "))]
    UnknownItem {
        /// The name asked for.
        name: String,
        /// The nearest item names, best first.
        suggestions: Vec<&'static str>,
    },
    /// A value that does not fit the item it is meant for.
    #[error("{item}: value {actual} outside {min}..={max}")]
    ValueOutOfRange {
        /// Name of the item.
        item: &'static str,
        /// Smallest value the item holds.
        min: i64,
        /// Largest value the item holds.
        max: i64,
        /// The value given.
        actual: i64,
    },
    /// A reply did not arrive in full before its deadline (derived from the baud rate, the
    /// packet sizes, the Return Delay Times and the USB latency timer). Nothing was retried.
    #[error(
        "timeout: expected {expected_bytes} reply bytes, received {received} in {:.3} ms",
        .waited.as_secs_f64() * 1e3
    )]
    Timeout {
        /// Reply bytes the request implies.
        expected_bytes: usize,
        /// Bytes received before the deadline.
        received: usize,
        /// How long the master waited after sending the request.
        waited: Duration,
    },
    /// The operating system refused an operation on the port or pseudo-terminal.
    #[error("{operation}: {message} ({kind})")]
    Io {
        /// What was being done (e.g. "open serial port", "write").
        operation: &'static str,
        /// The kind of I/O error.
        kind: std::io::ErrorKind,
        /// The system's message.
        message: String,
    },
    /// A servo answered Ping with another model than the one the setup is for.
    #[error("ID {id}: model number {actual}, expected {expected}")]
    ModelMismatch {
        /// The servo.
        id: u8,
        /// Model number expected (1030 for the XM430-W210).
        expected: u16,
        /// Model number it reported.
        actual: u16,
    },
    /// More servos in one call than the master's fixed buffers hold.
    #[error("{actual} servos in one call, at most {max}")]
    TooManyServos {
        /// Most servos per call.
        max: usize,
        /// Servos given.
        actual: usize,
    },
    /// Two slices of one call that must have one entry per servo differ in length.
    #[error("{what}: expected {expected} entries (one per ID), got {actual}")]
    CountMismatch {
        /// Which slice.
        what: &'static str,
        /// Number of IDs.
        expected: usize,
        /// Entries given.
        actual: usize,
    },
}

impl Error {
    /// An [`Error::Io`] from a system error, naming what was being done.
    pub fn io(operation: &'static str, error: &std::io::Error) -> Self {
        Self::Io {
            operation,
            kind: error.kind(),
            message: error.to_string(),
        }
    }
}
