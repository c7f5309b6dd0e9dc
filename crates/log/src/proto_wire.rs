//! The protobuf wire format, both ways: varints, tags and fixed64 written into a byte vector,
//! and a checked cursor that reads a message's fields back. Every read is bounded by the bytes
//! there; no length field sizes an allocation.

/// How a field's value is laid out on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum WireType {
    /// Varint (wire type 0): bools and unsigned integers.
    Varint = 0,
    /// Little-endian 8 bytes (wire type 1): doubles.
    Fixed64 = 1,
    /// Length-prefixed bytes (wire type 2): strings and embedded messages.
    Len = 2,
    /// Little-endian 4 bytes (wire type 5): floats (read only, to be skipped).
    Fixed32 = 5,
}

/// Appends `value` as a base-128 varint.
pub(crate) fn put_varint(out: &mut Vec<u8>, mut value: u64) {
    while value >= 0x80 {
        out.push((value as u8 & 0x7F) | 0x80);
        value >>= 7;
    }
    out.push(value as u8);
}

/// Appends the tag of field `number` with `wire` layout.
pub(crate) fn put_tag(out: &mut Vec<u8>, number: u32, wire: WireType) {
    put_varint(out, (u64::from(number) << 3) | wire as u64);
}

/// Appends field `number` as a double (every bit of it: NaN payloads and -0.0 included).
pub(crate) fn put_double(out: &mut Vec<u8>, number: u32, value: f64) {
    put_tag(out, number, WireType::Fixed64);
    out.extend_from_slice(&value.to_bits().to_le_bytes());
}

/// Appends field `number` as a varint (bools are 0 or 1).
pub(crate) fn put_uint(out: &mut Vec<u8>, number: u32, value: u64) {
    put_tag(out, number, WireType::Varint);
    put_varint(out, value);
}

/// Appends field `number` as length-prefixed bytes (a string or an embedded message).
pub(crate) fn put_bytes(out: &mut Vec<u8>, number: u32, bytes: &[u8]) {
    put_tag(out, number, WireType::Len);
    put_varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

/// A field's value as read from the wire.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum WireValue<'a> {
    /// A varint.
    Varint(u64),
    /// Eight bytes, as a little-endian u64.
    Fixed64(u64),
    /// Length-prefixed bytes.
    Len(&'a [u8]),
    /// Four bytes.
    Fixed32(u32),
}

impl WireValue<'_> {
    /// The wire type it was read with.
    pub(crate) fn wire_type(&self) -> WireType {
        match self {
            Self::Varint(_) => WireType::Varint,
            Self::Fixed64(_) => WireType::Fixed64,
            Self::Len(_) => WireType::Len,
            Self::Fixed32(_) => WireType::Fixed32,
        }
    }
}

/// Why bytes are not a protobuf message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub(crate) enum WireError {
    /// The bytes end inside a tag or a value.
    #[error("it ends inside a field at byte {at} of {len}")]
    Cut {
        /// Where the cut field starts.
        at: usize,
        /// The message's length.
        len: usize,
    },
    /// A varint longer than ten bytes (or one overflowing 64 bits).
    #[error("a varint at byte {at} runs past 64 bits")]
    LongVarint {
        /// Where it starts.
        at: usize,
    },
    /// A wire type protobuf does not define, or a group (not used by proto3).
    #[error("field {number} at byte {at} has wire type {wire}, which upright does not read")]
    BadWireType {
        /// The field number.
        number: u64,
        /// The wire type.
        wire: u8,
        /// Where the tag starts.
        at: usize,
    },
    /// Field number 0, which protobuf forbids.
    #[error("a tag at byte {at} names field number {number}, outside 1..=536870911")]
    BadFieldNumber {
        /// The number.
        number: u64,
        /// Where the tag starts.
        at: usize,
    },
}

/// A cursor over the fields of one message.
pub(crate) struct WireReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> WireReader<'a> {
    /// A reader at the start of `bytes`.
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }

    fn cut(&self, at: usize) -> WireError {
        WireError::Cut {
            at,
            len: self.bytes.len(),
        }
    }

    fn varint(&mut self, field_at: usize) -> Result<u64, WireError> {
        let start = self.pos;
        let mut value = 0u64;
        for shift in (0..70).step_by(7) {
            let Some(&byte) = self.bytes.get(self.pos) else {
                return Err(self.cut(field_at));
            };
            self.pos += 1;
            // The tenth byte may carry only the top bit of a u64.
            if shift == 63 && byte > 1 {
                return Err(WireError::LongVarint { at: start });
            }
            value |= u64::from(byte & 0x7F) << shift;
            if byte & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err(WireError::LongVarint { at: start })
    }

    fn take(&mut self, n: u64, field_at: usize) -> Result<&'a [u8], WireError> {
        let left = self.bytes.len() - self.pos;
        let n = usize::try_from(n)
            .ok()
            .filter(|&n| n <= left)
            .ok_or_else(|| self.cut(field_at))?;
        let out = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    /// The next field, `None` at the end of the message.
    pub(crate) fn next_field(&mut self) -> Result<Option<(u32, WireValue<'a>)>, WireError> {
        if self.pos >= self.bytes.len() {
            return Ok(None);
        }
        let at = self.pos;
        let tag = self.varint(at)?;
        let number = tag >> 3;
        if number == 0 || number > (1 << 29) - 1 {
            return Err(WireError::BadFieldNumber { number, at });
        }
        let value = match tag & 7 {
            0 => WireValue::Varint(self.varint(at)?),
            1 => {
                let b = self.take(8, at)?;
                WireValue::Fixed64(u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
            }
            2 => {
                let n = self.varint(at)?;
                WireValue::Len(self.take(n, at)?)
            }
            5 => {
                let b = self.take(4, at)?;
                WireValue::Fixed32(u32::from_le_bytes(b.try_into().unwrap_or([0; 4])))
            }
            wire => {
                return Err(WireError::BadWireType {
                    number,
                    wire: wire as u8,
                    at,
                })
            }
        };
        // In range: checked against 2^29 above.
        Ok(Some((number as u32, value)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_read_back_as_written() {
        let mut out = Vec::new();
        put_double(&mut out, 1, -0.0);
        put_uint(&mut out, 2, u64::MAX);
        put_bytes(&mut out, 300, b"tilt");
        put_double(&mut out, 4, f64::from_bits(0x7FF8_0000_0000_0ABC));
        let mut r = WireReader::new(&out);
        let mut got = Vec::new();
        while let Some(field) = r.next_field().unwrap() {
            got.push(field);
        }
        assert_eq!(got.len(), 4);
        assert_eq!(got[0], (1, WireValue::Fixed64((-0.0f64).to_bits())));
        assert_eq!(got[1], (2, WireValue::Varint(u64::MAX)));
        assert_eq!(got[2], (300, WireValue::Len(b"tilt")));
        assert_eq!(got[3], (4, WireValue::Fixed64(0x7FF8_0000_0000_0ABC)));
    }

    #[test]
    fn every_cut_and_a_long_varint_are_errors_not_panics() {
        let mut out = Vec::new();
        put_double(&mut out, 1, 1.5);
        put_bytes(&mut out, 2, b"abc");
        for len in 0..out.len() {
            let mut r = WireReader::new(&out[..len]);
            let result = std::iter::from_fn(|| r.next_field().transpose()).find(Result::is_err);
            assert_eq!(result.is_some(), len != 0 && len != 9, "cut at {len}");
        }
        let long = [0xFFu8; 11];
        assert!(matches!(
            WireReader::new(&long).next_field(),
            Err(WireError::LongVarint { at: 0 })
        ));
        assert!(matches!(
            WireReader::new(&[0x0B]).next_field(),
            Err(WireError::BadWireType { wire: 3, .. })
        ));
        assert!(matches!(
            WireReader::new(&[0x00]).next_field(),
            Err(WireError::BadFieldNumber { number: 0, .. })
        ));
    }
}
