//! Packet framing shared by instruction and status packets: header, ID, LEN, instruction byte,
//! parameters, CRC, with stuffing applied on the way out and removed on the way in.

use super::crc::crc16;
use super::error::Error;
use super::stuffing::{stuff_in_place, unstuff_in_place};
use super::wire_bytes::{LenCounter, ParamSink, SliceSink};

/// The packet header `FF FF FD` and the reserved byte `00`.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// The broadcast ID.
pub const BROADCAST_ID: u8 = 0xFE;
/// Largest unicast ID.
pub const MAX_UNICAST_ID: u8 = 0xFC;
/// The instruction byte of a status packet.
pub const STATUS_INSTRUCTION: u8 = 0x55;
/// Bytes before the instruction byte: header (4), ID, LEN (2).
pub const PREFIX_LEN: usize = 7;
/// Bytes of the CRC at the end of a packet.
pub const CRC_LEN: usize = 2;
/// Smallest LEN: the instruction byte and the CRC.
pub const MIN_LEN_FIELD: u16 = 3;
/// The largest packet LEN can describe.
pub const MAX_PACKET_LEN: usize = PREFIX_LEN + u16::MAX as usize;

/// One received packet, CRC checked and unstuffed. For a status packet, `params` starts with
/// the error byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame<'a> {
    /// The ID in the header.
    pub id: u8,
    /// The instruction byte (`0x55` for a status packet).
    pub instruction: u8,
    /// The parameters, unstuffed (not for fast read replies, which are never stuffed).
    pub params: &'a [u8],
}

impl<'a> Frame<'a> {
    /// Parses the packet at the start of `buf`, checking the CRC and unstuffing the parameters
    /// in place. Returns the frame and the number of bytes the packet occupied; bytes after it
    /// are left alone.
    pub fn parse_in_place(buf: &'a mut [u8]) -> Result<(Self, usize), Error> {
        let got = buf.len();
        let total = match measure(buf, MAX_PACKET_LEN) {
            Extent::Packet(total) => total,
            Extent::NeedMore(needed) => return Err(Error::Truncated { needed, got }),
            Extent::Invalid(error) => return Err(error),
        };
        let packet = buf
            .get_mut(..total)
            .ok_or(Error::Truncated { needed: total, got })?;
        verify_crc(packet)?;
        Ok((view_verified(packet), total))
    }
}

/// Checks the CRC of a complete packet (as measured by [`measure`]).
pub(crate) fn verify_crc(packet: &[u8]) -> Result<(), Error> {
    let split = packet.len().saturating_sub(CRC_LEN);
    let (covered, crc_bytes) = packet.split_at(split);
    let actual = match *crc_bytes {
        [lo, hi] => u16::from_le_bytes([lo, hi]),
        _ => {
            return Err(Error::Truncated {
                needed: CRC_LEN,
                got: crc_bytes.len(),
            })
        }
    };
    let expected = crc16(covered);
    if expected == actual {
        Ok(())
    } else {
        Err(Error::CrcMismatch { expected, actual })
    }
}

/// Unstuffs a complete packet whose CRC was verified, and views it as a frame.
pub(crate) fn view_verified(packet: &mut [u8]) -> Frame<'_> {
    let covered_len = packet.len().saturating_sub(CRC_LEN);
    let covered = &mut packet[..covered_len];
    let id = covered.get(4).copied().unwrap_or_default();
    let body = covered.get_mut(PREFIX_LEN..).unwrap_or_default();
    let instruction = body.first().copied().unwrap_or_default();
    let body_len = if is_fast_read_reply(id, instruction) {
        body.len()
    } else {
        unstuff_in_place(body)
    };
    let body: &[u8] = body;
    Frame {
        id,
        instruction,
        params: body.get(1..body_len).unwrap_or_default(),
    }
}

/// Fast Sync/Bulk Read replies (status packets with the broadcast ID) are never stuffed.
pub(crate) const fn is_fast_read_reply(id: u8, instruction: u8) -> bool {
    id == BROADCAST_ID && instruction == STATUS_INSTRUCTION
}

/// How much of a buffer that starts at a header makes one packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Extent {
    /// The packet is not complete; this many bytes are needed to know more.
    NeedMore(usize),
    /// A complete packet of this many bytes (CRC not checked yet).
    Packet(usize),
    /// Not a packet start, or an impossible LEN.
    Invalid(Error),
}

/// Measures the packet at the start of `buf`, accepting at most `max_packet` bytes.
pub(crate) fn measure(buf: &[u8], max_packet: usize) -> Extent {
    let header_seen = buf.len().min(HEADER.len());
    if !is_header_prefix(&buf[..header_seen]) {
        return Extent::Invalid(Error::MissingHeader);
    }
    let (Some(&lo), Some(&hi)) = (buf.get(5), buf.get(6)) else {
        return Extent::NeedMore(PREFIX_LEN);
    };
    let len_field = u16::from_le_bytes([lo, hi]);
    if len_field < MIN_LEN_FIELD {
        return Extent::Invalid(Error::LengthTooShort {
            min: MIN_LEN_FIELD,
            actual: len_field,
        });
    }
    let total = PREFIX_LEN + usize::from(len_field);
    if total > max_packet {
        return Extent::Invalid(Error::PacketTooLong {
            max: max_packet,
            actual: total,
        });
    }
    if buf.len() < total {
        Extent::NeedMore(total)
    } else {
        Extent::Packet(total)
    }
}

/// Whether `bytes` (up to 4 of them) could begin a header: `FF FF FD 00`. The reserved fourth
/// byte must be 00 (Protocol 2.0): accepting anything but the stuffing byte FD, as some readers
/// do, takes `FF FF FD` in garbage followed by a real packet for a header whose LEN is read
/// from that packet, and swallows it and what follows.
pub(crate) fn is_header_prefix(bytes: &[u8]) -> bool {
    HEADER.get(..bytes.len()) == Some(bytes)
}

/// Writes one packet into `buf`, stuffed, and returns its length. `params` writes the
/// parameters. (Fast read replies, the one unstuffed kind, have their own writer.)
pub(crate) fn write_packet(
    buf: &mut [u8],
    id: u8,
    instruction: u8,
    params: impl FnOnce(&mut dyn ParamSink) -> Result<(), Error>,
) -> Result<usize, Error> {
    let capacity = buf.len();
    let too_small = |needed| Error::BufferTooSmall { needed, capacity };
    let overhead = PREFIX_LEN + CRC_LEN;
    let body_area = capacity
        .checked_sub(CRC_LEN)
        .and_then(|end| buf.get_mut(PREFIX_LEN..end))
        .ok_or(too_small(overhead + 1))?;
    let written = {
        let (instruction_slot, param_area) =
            body_area.split_first_mut().ok_or(too_small(overhead + 1))?;
        *instruction_slot = instruction;
        let mut sink = SliceSink::new(param_area);
        params(&mut sink).map_err(|error| shift_needed(error, overhead + 1))?;
        sink.written()
    };
    let body_len =
        stuff_in_place(body_area, 1 + written).map_err(|error| shift_needed(error, overhead))?;
    let len_field = u16::try_from(body_len + CRC_LEN).map_err(|_| Error::PacketTooLong {
        max: MAX_PACKET_LEN,
        actual: overhead + body_len,
    })?;
    buf[..4].copy_from_slice(&HEADER);
    buf[4] = id;
    buf[5..PREFIX_LEN].copy_from_slice(&len_field.to_le_bytes());
    let crc_at = PREFIX_LEN + body_len;
    let crc = crc16(&buf[..crc_at]);
    buf[crc_at..crc_at + CRC_LEN].copy_from_slice(&crc.to_le_bytes());
    Ok(crc_at + CRC_LEN)
}

/// Size of the packet `write_packet` would produce with the same parameters.
pub(crate) fn packet_len(
    instruction: u8,
    params: impl FnOnce(&mut dyn ParamSink) -> Result<(), Error>,
) -> Result<usize, Error> {
    let mut counter = LenCounter::default();
    counter.put_u8(instruction)?;
    params(&mut counter)?;
    let (len, insertions) = counter.totals();
    Ok(PREFIX_LEN + len + insertions + CRC_LEN)
}

/// Makes a size error from a sub-slice report the size of the whole packet.
fn shift_needed(error: Error, offset: usize) -> Error {
    match error {
        Error::BufferTooSmall { needed, capacity } => Error::BufferTooSmall {
            needed: needed + offset,
            capacity: capacity + offset,
        },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ping_frame_round_trip() {
        let mut buf = [0u8; 16];
        let len = write_packet(&mut buf, 1, 0x01, |_| Ok(())).unwrap();
        assert_eq!(
            &buf[..len],
            &[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
        );
        let (frame, used) = Frame::parse_in_place(&mut buf[..len]).unwrap();
        assert_eq!(used, 10);
        assert_eq!(
            (frame.id, frame.instruction, frame.params),
            (1, 0x01, &[][..])
        );
    }

    #[test]
    fn short_buffer_reports_whole_packet_size() {
        let mut buf = [0u8; 12];
        let err = write_packet(&mut buf, 1, 0x03, |sink| sink.put(&[0; 4]));
        assert_eq!(
            err,
            Err(Error::BufferTooSmall {
                needed: 14,
                capacity: 12
            })
        );
    }

    #[test]
    fn bad_crc_is_reported_with_both_values() {
        let mut bytes = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4F];
        assert_eq!(
            Frame::parse_in_place(&mut bytes),
            Err(Error::CrcMismatch {
                expected: 0x4E19,
                actual: 0x4F19
            })
        );
    }

    #[test]
    fn header_checks() {
        assert!(is_header_prefix(&[0xFF, 0xFF, 0xFD, 0x00]));
        assert!(is_header_prefix(&[0xFF, 0xFF]));
        assert!(!is_header_prefix(&[0xFF, 0xFF, 0xFD, 0xFD]));
        assert!(!is_header_prefix(&[0xFF, 0xFF, 0xFD, 0xFF]));
        assert!(!is_header_prefix(&[0xFF, 0xFF, 0xFD, 0x01]));
        assert!(!is_header_prefix(&[0xFF, 0xFF, 0xFD, 0x00, 0x01]));
        assert_eq!(
            measure(&[0xFF, 0xFF, 0xFD, 0x00, 1, 2, 0], 64),
            Extent::Invalid(Error::LengthTooShort { min: 3, actual: 2 })
        );
    }
}
