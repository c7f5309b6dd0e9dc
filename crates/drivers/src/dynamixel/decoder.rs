//! A streaming decoder: bytes go in with any chunking, checked frames come out. It hunts for a
//! header (`FF FF FD 00`), waits for LEN bytes, checks the CRC, and after anything invalid
//! drops one byte and hunts again, so it resynchronizes after garbage or a corrupted packet.
//! Told that the line went idle ([`StreamDecoder::line_idle`]), it gives up the packet it was
//! waiting for, as a servo does after an inter-byte gap: no packet spans a pause, and the bytes
//! before it are rescanned on their own, so a packet swallowed by a false start is still found.
//! Its buffer is a fixed array, so a packet longer than the buffer is rejected rather than
//! grown into.
//!
//! Every byte fed is, in the end, in exactly one of: a frame handed out, the buffer, or
//! [`DecoderStats::dropped_bytes`].
//!
//! It parses by LEN and accepts `FF FF FD` inside a packet when no stuffing byte follows, so
//! the unstuffed packets the Python SDK 4.1.0 sends (its stuffing bug) decode as intended.

use super::error::Error;
use super::packet::{is_header_prefix, measure, verify_crc, view_verified, Extent, Frame, HEADER};

/// Buffer size of [`StreamDecoder::new`]: larger than any reply of the XM430 control table.
pub const DEFAULT_CAPACITY: usize = 1024;

/// A packet the decoder threw away, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RejectedFrame {
    /// The ID in its header, if that far was received (a device answers a CRC error to it).
    pub id: Option<u8>,
    /// Why it was rejected.
    pub error: Error,
}

/// What a decoder did with the bytes it was fed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Frames handed out (CRC checked).
    pub frames: u64,
    /// Bytes discarded, each counted once: garbage between packets, and the bytes of rejected
    /// or truncated packets (a false header's too) that no frame found on rescanning took.
    pub dropped_bytes: u64,
    /// Packets rejected (bad CRC, impossible LEN), each handed out as a [`RejectedFrame`].
    pub rejected_frames: u64,
    /// Packets whose header had come but whose rest had not when the line went idle.
    pub truncated_frames: u64,
}

/// A streaming Protocol 2.0 decoder with a fixed buffer of `N` bytes.
#[derive(Debug, Clone)]
pub struct StreamDecoder<const N: usize = DEFAULT_CAPACITY> {
    buf: [u8; N],
    len: usize,
    /// Length of the frame handed out by the last `poll`, dropped at the next call.
    handed_out: usize,
    /// Bytes at the front that came before the line last went idle: a packet starting there
    /// must end there too.
    stale: usize,
    stats: DecoderStats,
}

impl StreamDecoder {
    /// A decoder with a [`DEFAULT_CAPACITY`] buffer.
    pub const fn new() -> Self {
        Self::with_capacity()
    }
}

impl Default for StreamDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> StreamDecoder<N> {
    /// A decoder with an `N`-byte buffer; packets longer than `N` are rejected.
    pub const fn with_capacity() -> Self {
        Self {
            buf: [0; N],
            len: 0,
            handed_out: 0,
            stale: 0,
            stats: DecoderStats {
                frames: 0,
                dropped_bytes: 0,
                rejected_frames: 0,
                truncated_frames: 0,
            },
        }
    }

    /// Copies as many of `bytes` as fit into the buffer and returns how many it took. Call
    /// [`Self::poll`] until it returns `None`, then feed the rest.
    pub fn feed(&mut self, bytes: &[u8]) -> usize {
        self.drop_handed_out();
        let free = N - self.len;
        let taken = bytes.len().min(free);
        self.buf[self.len..self.len + taken].copy_from_slice(&bytes[..taken]);
        self.len += taken;
        taken
    }

    /// The next frame or rejection from the buffered bytes, or `None` when more bytes are
    /// needed. A returned frame borrows the buffer until the next call.
    pub fn poll(&mut self) -> Option<Result<Frame<'_>, RejectedFrame>> {
        self.drop_handed_out();
        let total = loop {
            let end = self.scan_end();
            let start = self.header_start(end);
            if start > 0 {
                self.discard(start);
                continue;
            }
            match measure(&self.buf[..end], N) {
                Extent::Packet(total) => break total,
                Extent::Invalid(error) => return Some(Err(self.reject(error))),
                // Cut by a pause, or (with a buffer smaller than a packet's prefix) never to
                // complete: waiting would stall the feed forever.
                Extent::NeedMore(_) if self.stale > 0 || self.len == N => self.truncate(),
                Extent::NeedMore(_) => return None,
            }
        };
        if let Err(error) = verify_crc(&self.buf[..total]) {
            return Some(Err(self.reject(error)));
        }
        self.handed_out = total;
        self.stats.frames += 1;
        Some(Ok(view_verified(&mut self.buf[..total])))
    }

    /// Feeds all of `bytes`, calling `on_result` for every frame and rejection on the way.
    pub fn feed_all(
        &mut self,
        mut bytes: &[u8],
        mut on_result: impl FnMut(Result<Frame<'_>, RejectedFrame>),
    ) {
        loop {
            let taken = self.feed(bytes);
            bytes = bytes.get(taken..).unwrap_or_default();
            while let Some(result) = self.poll() {
                on_result(result);
            }
            if bytes.is_empty() {
                return;
            }
        }
    }

    /// The line has been quiet for an inter-byte gap (see [`idle_gap`]): the packet being
    /// received is cut short. The bytes buffered now are decoded on their own by the next
    /// [`Self::poll`] calls (complete packets among them still come out; the rest is dropped),
    /// and bytes fed later never complete a packet begun before the pause.
    ///
    /// [`idle_gap`]: super::line_idle::idle_gap
    pub fn line_idle(&mut self) {
        self.drop_handed_out();
        self.stale = self.len;
    }

    /// [`Self::line_idle`], then every frame and rejection the bytes before the pause hold.
    /// Afterwards the buffer is empty.
    pub fn flush_idle(&mut self, mut on_result: impl FnMut(Result<Frame<'_>, RejectedFrame>)) {
        self.line_idle();
        while let Some(result) = self.poll() {
            on_result(result);
        }
    }

    /// Forgets buffered bytes (counted as dropped), e.g. after the input was discarded.
    pub fn clear(&mut self) {
        self.drop_handed_out();
        self.stats.dropped_bytes += self.len as u64;
        self.len = 0;
        self.stale = 0;
    }

    /// Bytes waiting in the buffer.
    pub fn buffered(&self) -> usize {
        self.len - self.handed_out.min(self.len)
    }

    /// What the decoder did so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    fn drop_handed_out(&mut self) {
        let n = core::mem::take(&mut self.handed_out);
        self.drop_front(n);
    }

    /// Where the packet at the front must end by: before the pause if there was one.
    fn scan_end(&self) -> usize {
        if self.stale > 0 {
            self.stale
        } else {
            self.len
        }
    }

    /// The first position before `end` that could start a header (a partial header at `end`
    /// counts: it may complete with the next bytes, or be truncated by a pause), else `end`.
    fn header_start(&self, end: usize) -> usize {
        let scanned = &self.buf[..end];
        (0..end)
            .find(|&i| is_header_prefix(&scanned[i..end.min(i + HEADER.len())]))
            .unwrap_or(end)
    }

    /// Rejects the packet at the front: drop its first byte so the hunt restarts after it.
    fn reject(&mut self, error: Error) -> RejectedFrame {
        let id = if self.len > 4 {
            Some(self.buf[4])
        } else {
            None
        };
        self.stats.rejected_frames += 1;
        self.discard(1);
        RejectedFrame { id, error }
    }

    /// The packet at the front was cut by a pause: drop its first byte, as for a rejection.
    fn truncate(&mut self) {
        if self.scan_end() >= HEADER.len() {
            self.stats.truncated_frames += 1;
        }
        self.discard(1);
    }

    /// Drops `n` bytes from the front, counted.
    fn discard(&mut self, n: usize) {
        let n = n.min(self.len);
        self.stats.dropped_bytes += n as u64;
        self.drop_front(n);
    }

    fn drop_front(&mut self, n: usize) {
        let n = n.min(self.len);
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
        self.stale = self.stale.saturating_sub(n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PING: [u8; 10] = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E];

    fn results<const N: usize>(
        decoder: &mut StreamDecoder<N>,
        bytes: &[u8],
    ) -> Vec<Result<(u8, u8), RejectedFrame>> {
        let mut out = Vec::new();
        decoder.feed_all(bytes, |result| {
            out.push(result.map(|frame| (frame.id, frame.instruction)))
        });
        out
    }

    #[test]
    fn resynchronizes_after_garbage() {
        let mut decoder = StreamDecoder::new();
        let mut bytes = vec![0x00, 0xFF, 0x12, 0xFF, 0xFF, 0x34];
        bytes.extend_from_slice(&PING);
        assert_eq!(results(&mut decoder, &bytes), [Ok((1, 0x01))]);
        let stats = decoder.stats();
        assert_eq!((stats.frames, stats.dropped_bytes), (1, 6));
        assert_eq!((stats.rejected_frames, stats.truncated_frames), (0, 0));
    }

    #[test]
    fn bad_crc_is_rejected_with_the_id_then_the_next_packet_decodes() {
        let mut decoder = StreamDecoder::new();
        let mut bytes = PING.to_vec();
        bytes[9] = 0x00;
        bytes.extend_from_slice(&PING);
        let got = results(&mut decoder, &bytes);
        assert_eq!(
            got,
            [
                Err(RejectedFrame {
                    id: Some(1),
                    error: Error::CrcMismatch {
                        expected: 0x4E19,
                        actual: 0x0019
                    }
                }),
                Ok((1, 0x01)),
            ]
        );
    }

    #[test]
    fn oversized_and_undersized_lengths_are_rejected() {
        let mut decoder = StreamDecoder::<64>::with_capacity();
        let long = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x40, 0x00];
        assert_eq!(
            results(&mut decoder, &long),
            [Err(RejectedFrame {
                id: Some(1),
                error: Error::PacketTooLong {
                    max: 64,
                    actual: 71
                }
            })]
        );
        let short = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x02, 0x00];
        assert_eq!(
            results(&mut decoder, &short),
            [Err(RejectedFrame {
                id: Some(1),
                error: Error::LengthTooShort { min: 3, actual: 2 }
            })]
        );
    }

    #[test]
    fn waits_for_a_partial_packet_and_clear_drops_it() {
        let mut decoder = StreamDecoder::new();
        assert!(results(&mut decoder, &PING[..6]).is_empty());
        assert_eq!(decoder.buffered(), 6);
        decoder.clear();
        assert_eq!(decoder.buffered(), 0);
        assert_eq!(decoder.stats().dropped_bytes, 6);
        assert_eq!(results(&mut decoder, &PING[6..]), []);
        assert_eq!(results(&mut decoder, &PING), [Ok((1, 0x01))]);
    }

    #[test]
    fn a_pause_ends_a_false_start_and_the_packet_it_swallowed_is_found() {
        // A header announcing 255 bytes, then a ping, then the line goes idle.
        let mut decoder = StreamDecoder::new();
        let mut bytes = vec![0xFF, 0xFF, 0xFD, 0x00, 0x01, 0xFF, 0x00];
        bytes.extend_from_slice(&PING);
        assert_eq!(results(&mut decoder, &bytes), []);
        let mut found = Vec::new();
        decoder.flush_idle(|result| found.push(result.map(|frame| frame.id)));
        assert_eq!(found, [Ok(1)]);
        assert_eq!(decoder.buffered(), 0);
        let stats = decoder.stats();
        assert_eq!((stats.frames, stats.dropped_bytes), (1, 7));
        assert_eq!(stats.truncated_frames, 1);
    }

    #[test]
    fn no_packet_spans_a_pause() {
        // Half a ping, a pause, the other half: nothing. Then a whole ping: decoded.
        let mut decoder = StreamDecoder::new();
        assert_eq!(results(&mut decoder, &PING[..6]), []);
        decoder.line_idle();
        assert_eq!(results(&mut decoder, &PING[6..]), []);
        assert_eq!(results(&mut decoder, &PING), [Ok((1, 0x01))]);
        let stats = decoder.stats();
        assert_eq!((stats.dropped_bytes, stats.truncated_frames), (10, 1));
        // A pause with only a partial header held drops it without counting a packet.
        assert_eq!(results(&mut decoder, &[0xFF, 0xFF, 0xFD]), []);
        decoder.line_idle();
        assert_eq!(results(&mut decoder, &PING), [Ok((1, 0x01))]);
        assert_eq!(decoder.stats().truncated_frames, 1);
        assert_eq!(decoder.stats().dropped_bytes, 13);
    }

    #[test]
    fn a_buffer_too_small_for_a_header_and_len_never_stalls() {
        let mut decoder = StreamDecoder::<4>::with_capacity();
        let mut got = Vec::new();
        decoder.feed_all(&PING, |result| got.push(result.map(|frame| frame.id)));
        assert_eq!(got, []);
        assert_eq!(
            decoder.stats().dropped_bytes + decoder.buffered() as u64,
            10
        );
    }

    #[test]
    fn the_buffer_never_exceeds_its_capacity() {
        let mut decoder = StreamDecoder::<16>::with_capacity();
        assert_eq!(decoder.feed(&[0u8; 40]), 16);
        assert!(decoder.poll().is_none());
        assert_eq!(decoder.feed(&PING), 10);
        assert_eq!(results(&mut decoder, &[]), [Ok((1, 0x01))]);
    }
}
