//! Reading the fields of one MCAP record's body: every read is checked against the body's end,
//! and no length field sizes an allocation (text and byte fields borrow from the body).

use super::damage::Damage;
use std::collections::BTreeMap;

/// A cursor over a record body.
pub(crate) struct Fields<'a> {
    body: &'a [u8],
    pos: usize,
    opcode: u8,
}

impl<'a> Fields<'a> {
    /// A cursor at the start of `body`, the body of a record with `opcode`.
    pub(crate) fn new(opcode: u8, body: &'a [u8]) -> Self {
        Self {
            body,
            pos: 0,
            opcode,
        }
    }

    /// The next `n` bytes.
    pub(crate) fn bytes(&mut self, n: u64, field: &'static str) -> Result<&'a [u8], Damage> {
        let left = self.body.len() - self.pos;
        let n = usize::try_from(n)
            .ok()
            .filter(|&n| n <= left)
            .ok_or(Damage::Field {
                opcode: self.opcode,
                field,
            })?;
        let out = &self.body[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    fn array<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], Damage> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.bytes(N as u64, field)?);
        Ok(out)
    }

    /// A little-endian u16.
    pub(crate) fn u16(&mut self, field: &'static str) -> Result<u16, Damage> {
        self.array(field).map(u16::from_le_bytes)
    }

    /// A little-endian u32.
    pub(crate) fn u32(&mut self, field: &'static str) -> Result<u32, Damage> {
        self.array(field).map(u32::from_le_bytes)
    }

    /// A little-endian u64.
    pub(crate) fn u64(&mut self, field: &'static str) -> Result<u64, Damage> {
        self.array(field).map(u64::from_le_bytes)
    }

    /// Bytes prefixed by their u32 length.
    pub(crate) fn bytes_u32(&mut self, field: &'static str) -> Result<&'a [u8], Damage> {
        let n = self.u32(field)?;
        self.bytes(u64::from(n), field)
    }

    /// Bytes prefixed by their u64 length.
    pub(crate) fn bytes_u64(&mut self, field: &'static str) -> Result<&'a [u8], Damage> {
        let n = self.u64(field)?;
        self.bytes(n, field)
    }

    /// UTF-8 text prefixed by its u32 length.
    pub(crate) fn string(&mut self, field: &'static str) -> Result<&'a str, Damage> {
        let bytes = self.bytes_u32(field)?;
        std::str::from_utf8(bytes).map_err(|_| Damage::NotUtf8 {
            opcode: self.opcode,
            field,
        })
    }

    /// A map of text to text: its u32 byte length, then key, value, key, value...
    pub(crate) fn map(&mut self, field: &'static str) -> Result<BTreeMap<String, String>, Damage> {
        let mut entries = Fields::new(self.opcode, self.bytes_u32(field)?);
        let mut out = BTreeMap::new();
        while !entries.rest().is_empty() {
            let key = entries.string(field)?;
            let value = entries.string(field)?;
            out.insert(key.to_string(), value.to_string());
        }
        Ok(out)
    }

    /// What is left of the body, without consuming it.
    pub(crate) fn rest(&self) -> &'a [u8] {
        &self.body[self.pos..]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_length_past_the_end_is_a_field_error_not_a_panic() {
        let mut body = 5u32.to_le_bytes().to_vec();
        body.extend_from_slice(b"abc");
        assert_eq!(
            Fields::new(0x03, &body).string("name"),
            Err(Damage::Field {
                opcode: 0x03,
                field: "name"
            })
        );
        let huge = u64::MAX.to_le_bytes();
        assert!(Fields::new(0x06, &huge).bytes_u64("records").is_err());
        assert!(Fields::new(0x06, &huge[..3]).u64("records").is_err());
    }

    #[test]
    fn a_map_reads_its_pairs_and_stops_at_its_length() {
        let mut entries = Vec::new();
        for s in ["k", "v"] {
            entries.extend_from_slice(&(s.len() as u32).to_le_bytes());
            entries.extend_from_slice(s.as_bytes());
        }
        let mut body = (entries.len() as u32).to_le_bytes().to_vec();
        body.extend_from_slice(&entries);
        body.push(0xAA);
        let mut f = Fields::new(0x0C, &body);
        assert_eq!(f.map("metadata").unwrap()["k"], "v");
        assert_eq!(f.rest(), &[0xAA]);
    }
}
