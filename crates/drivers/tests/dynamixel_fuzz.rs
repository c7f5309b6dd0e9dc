#![cfg(feature = "dynamixel")]
//! Fuzz targets for the Dynamixel stream decoder, run on stable as bounded property tests with
//! a fixed seed and a fixed number of cases (`CASES`), so CI time stays bounded.
//!
//! Inputs are streams of wire-like pieces (header fragments, false starts, valid packets,
//! corrupted and truncated ones, random bytes) cut into random chunks, with pauses (the line
//! idle for an inter-byte gap) between some of them. Every target checks that decoding never
//! panics and never spins (each result consumes a byte), and compares what comes out with a
//! reference reader written from the spec: within each stretch between pauses, at each position
//! the CRC-valid packet that starts there (then on after it), else the next position. The
//! reference is exact, so no case is excused: a false start whose CRC checks by chance is a
//! packet for the reference too. A valid packet sent after garbage and a pause is always
//! decoded, by the decoder, the emulated bus and the master.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use upright_drivers::dynamixel::crc::crc16;
use upright_drivers::dynamixel::device::EmulatedBus;
use upright_drivers::dynamixel::wire_time::LinkTiming;
use upright_drivers::dynamixel::{
    Error, ErrorField, Instruction, InstructionPacket, Master, Status, StreamDecoder, Transport,
};

/// Cases per target: each runs in about 1-3 s in a debug build.
const CASES: u32 = 1000;
const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// Ping to ID 1.
const PING: [u8; 10] = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E];

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: CASES,
        rng_seed: RngSeed::Fixed(18),
        ..ProptestConfig::default()
    }
}

/// A decoded packet as the reference sees it: (id, instruction, unstuffed params).
type PlainPacket = (u8, u8, Vec<u8>);

/// What arrives on the line: bytes, or a pause longer than the inter-byte gap.
#[derive(Debug, Clone)]
enum Piece {
    Bytes(Vec<u8>),
    Idle,
}

/// Parameter bytes biased towards the stuffing pattern.
fn param_byte() -> impl Strategy<Value = u8> {
    prop_oneof![3 => Just(0xFF), 2 => Just(0xFD), 1 => Just(0x00), 3 => any::<u8>()]
}

/// A valid packet: a Write (stuffed as needed) or a status, to any ID.
fn valid_packet() -> impl Strategy<Value = Vec<u8>> {
    let id = prop_oneof![0u8..=252, Just(0xFE)];
    (id, any::<u16>(), vec(param_byte(), 0..24), any::<bool>()).prop_map(
        |(id, address, data, status)| {
            let mut buf = vec![0u8; 128];
            let len = if status {
                Status {
                    id,
                    error: ErrorField::OK,
                    params: &data,
                }
                .encode(&mut buf)
            } else {
                InstructionPacket::new(
                    id,
                    Instruction::Write {
                        address,
                        data: &data,
                    },
                )
                .encode(&mut buf)
            }
            .expect("fits");
            buf.truncate(len);
            buf
        },
    )
}

/// A valid packet with bits flipped, bytes cut off the end, or a byte removed.
fn damaged_packet() -> impl Strategy<Value = Vec<u8>> {
    (valid_packet(), any::<prop::sample::Index>(), 0u8..8, 0u8..3).prop_map(
        |(mut packet, at, bit, how)| {
            let i = at.index(packet.len());
            match how {
                0 => packet[i] ^= 1 << bit,
                1 => packet.truncate(i),
                _ => {
                    packet.remove(i);
                }
            }
            packet
        },
    )
}

/// Header fragments and noise, never a whole valid packet by construction (one may still
/// form by chance; the reference says when).
fn noise() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        Just(vec![0xFF]),
        Just(vec![0xFF, 0xFF]),
        Just(vec![0xFF, 0xFF, 0xFD]),
        Just(HEADER.to_vec()),
        Just(vec![0xFF, 0xFF, 0xFD, 0xFD]),
        // A header and an ID with any LEN: a false start.
        (any::<u8>(), any::<u16>()).prop_map(|(id, len)| {
            let mut bytes = HEADER.to_vec();
            bytes.push(id);
            bytes.extend_from_slice(&len.to_le_bytes());
            bytes
        }),
        vec(any::<u8>(), 1..24),
    ]
}

/// A packet whose reserved byte is not 00, its CRC computed over that: not a packet (a reader
/// that only refuses FD there, as the emulator did, takes it for one).
fn bad_reserved_packet() -> impl Strategy<Value = Vec<u8>> {
    (valid_packet(), 1u8..=0xFF).prop_map(|(mut packet, reserved)| {
        packet[3] = reserved;
        let end = packet.len() - 2;
        let crc = crc16(&packet[..end]).to_le_bytes();
        packet[end..].copy_from_slice(&crc);
        packet
    })
}

/// Pieces of headers that are not a whole header: what `FF FF FD` in garbage is.
fn fragment() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        Just(vec![0xFF]),
        Just(vec![0xFF, 0xFF]),
        Just(vec![0xFF, 0xFF, 0xFD]),
        Just(vec![0xFF, 0xFF, 0xFD, 0xFD]),
        bad_reserved_packet(),
        vec(any::<u8>(), 1..24),
    ]
}

/// A valid packet with a pause inside it: no packet for a servo.
fn paused_packet() -> impl Strategy<Value = Vec<Piece>> {
    (valid_packet(), any::<prop::sample::Index>()).prop_map(|(packet, at)| {
        let (head, tail) = packet.split_at(at.index(packet.len()));
        vec![
            Piece::Bytes(head.to_vec()),
            Piece::Idle,
            Piece::Bytes(tail.to_vec()),
        ]
    })
}

/// Line traffic: everything above, and pauses.
fn stream(max_tokens: usize) -> impl Strategy<Value = Vec<Piece>> {
    let bytes = prop_oneof![
        4 => noise(),
        2 => valid_packet(),
        2 => damaged_packet(),
        1 => bad_reserved_packet(),
    ];
    let token = prop_oneof![
        9 => bytes.prop_map(|bytes| vec![Piece::Bytes(bytes)]),
        1 => paused_packet(),
        1 => Just(vec![Piece::Idle]),
    ];
    vec(token, 0..max_tokens).prop_map(|tokens| tokens.concat())
}

/// Line traffic without whole valid packets (one may still form by chance).
fn noise_stream(max_tokens: usize) -> impl Strategy<Value = Vec<Piece>> {
    let bytes = prop_oneof![3 => noise(), 1 => damaged_packet(), 1 => bad_reserved_packet()];
    let token = prop_oneof![9 => bytes.prop_map(Piece::Bytes), 1 => Just(Piece::Idle)];
    vec(token, 0..max_tokens)
}

/// The stretches of bytes between pauses.
fn segments(pieces: &[Piece]) -> Vec<Vec<u8>> {
    let mut segments = vec![Vec::new()];
    for piece in pieces {
        match piece {
            Piece::Bytes(bytes) => segments.last_mut().expect("one").extend(bytes),
            Piece::Idle => segments.push(Vec::new()),
        }
    }
    segments
}

/// The CRC-valid packet of at most `capacity` bytes at `bytes[start..]`, and its length.
fn packet_at(bytes: &[u8], start: usize, capacity: usize) -> Option<(usize, PlainPacket)> {
    let rest = &bytes[start..];
    if rest.len() < 10 || rest[..4] != HEADER {
        return None;
    }
    let len = usize::from(u16::from_le_bytes([rest[5], rest[6]]));
    let total = 7 + len;
    if len < 3 || total > capacity || total > rest.len() {
        return None;
    }
    let crc = u16::from_le_bytes([rest[total - 2], rest[total - 1]]);
    if crc16(&rest[..total - 2]) != crc {
        return None;
    }
    let (id, instruction) = (rest[4], rest[7]);
    let raw = &rest[8..total - 2];
    let params = if id == 0xFE && instruction == 0x55 {
        raw.to_vec() // Fast Sync/Bulk Read replies are never stuffed
    } else {
        unstuff(instruction, raw)
    };
    Some((total, (id, instruction, params)))
}

/// Removes the `FD` after every `FF FF FD` of the unstuffed bytes, the instruction byte
/// counting as the first byte (spec §3); returns the parameters.
fn unstuff(instruction: u8, raw: &[u8]) -> Vec<u8> {
    let mut body = vec![instruction];
    let mut i = 0;
    while i < raw.len() {
        body.push(raw[i]);
        let ends_header = body.ends_with(&[0xFF, 0xFF, 0xFD]);
        i += if ends_header && raw.get(i + 1) == Some(&0xFD) {
            2
        } else {
            1
        };
    }
    body.split_off(1)
}

/// The reference reader: per stretch between pauses, the packets a resynchronizing reader
/// takes, with their lengths.
fn reference(segments: &[Vec<u8>], capacity: usize) -> Vec<(usize, PlainPacket)> {
    let mut found = Vec::new();
    for segment in segments {
        let mut start = 0;
        while start < segment.len() {
            match packet_at(segment, start, capacity) {
                Some((total, packet)) => {
                    found.push((total, packet));
                    start += total;
                }
                None => start += 1,
            }
        }
    }
    found
}

/// What a decoder made of a stream.
struct Decoded {
    packets: Vec<PlainPacket>,
    /// Frames and rejections handed out.
    results: usize,
    fed: usize,
    /// Frames decoded after each piece (a pause's flush included).
    after_piece: Vec<usize>,
    dropped_bytes: u64,
    frames: u64,
    buffered: usize,
}

/// Feeds `pieces` in `chunk`-byte pieces to a decoder of `N` bytes, a pause at each `Idle`
/// and at the end.
fn decode<const N: usize>(pieces: &[Piece], chunk: usize) -> Decoded {
    let mut decoder = StreamDecoder::<N>::with_capacity();
    let (mut packets, mut results, mut fed, mut after_piece) = (Vec::new(), 0, 0, Vec::new());
    let mut take = |result: Result<upright_drivers::dynamixel::Frame<'_>, _>| {
        results += 1;
        if let Ok(frame) = result {
            packets.push((frame.id, frame.instruction, frame.params.to_vec()));
        }
    };
    for piece in pieces {
        match piece {
            Piece::Bytes(bytes) => {
                for part in bytes.chunks(chunk) {
                    fed += part.len();
                    decoder.feed_all(part, &mut take);
                }
            }
            Piece::Idle => decoder.flush_idle(&mut take),
        }
        after_piece.push(decoder.stats().frames as usize);
    }
    decoder.flush_idle(&mut take);
    let stats = decoder.stats();
    Decoded {
        packets,
        results,
        fed,
        after_piece,
        dropped_bytes: stats.dropped_bytes,
        frames: stats.frames,
        buffered: decoder.buffered(),
    }
}

/// Checks a decoder of `capacity` bytes against the reference: the same packets, every byte
/// accounted for (in a packet or dropped), nothing left held after the final pause, and never
/// more results than bytes (no spinning).
fn check(pieces: &[Piece], decoded: &Decoded, capacity: usize) -> Result<(), TestCaseError> {
    let expected = reference(&segments(pieces), capacity);
    let packets: Vec<PlainPacket> = expected.iter().map(|(_, p)| p.clone()).collect();
    prop_assert_eq!(&decoded.packets, &packets);
    prop_assert_eq!(decoded.frames, packets.len() as u64);
    let in_packets: usize = expected.iter().map(|(total, _)| total).sum();
    prop_assert_eq!(decoded.dropped_bytes, (decoded.fed - in_packets) as u64);
    prop_assert_eq!(decoded.buffered, 0);
    prop_assert!(decoded.results <= decoded.fed);
    Ok(())
}

fn link() -> LinkTiming {
    LinkTiming {
        baud: 1_000_000,
        latency_timer: Duration::ZERO,
        return_delay: Duration::ZERO,
    }
}

fn ping_status() -> Vec<u8> {
    let status = Status {
        id: 1,
        error: ErrorField::OK,
        params: &[0x06, 0x04, 0x26],
    };
    let mut buf = [0u8; 32];
    let len = status.encode(&mut buf).expect("fits");
    buf[..len].to_vec()
}

/// Plays what one request gets back: each entry one read, an empty one a read that saw nothing
/// until its deadline.
struct Script(VecDeque<Vec<u8>>);

impl Transport for Script {
    fn write_all(&mut self, _bytes: &[u8]) -> Result<(), Error> {
        Ok(())
    }

    fn read_until(&mut self, buf: &mut [u8], _deadline: Instant) -> Result<usize, Error> {
        let read = self.0.pop_front().unwrap_or_default();
        let n = read.len().min(buf.len());
        buf[..n].copy_from_slice(&read[..n]);
        Ok(n)
    }

    fn discard_input(&mut self) -> Result<(), Error> {
        self.0.clear();
        Ok(())
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn streams_decode_as_the_reference_reader(pieces in stream(40), chunk in 1usize..64) {
        check(&pieces, &decode::<1024>(&pieces, chunk), 1024)?;
        // A small buffer rejects long packets (and hits its end) more often.
        check(&pieces, &decode::<40>(&pieces, chunk), 40)?;
    }

    #[test]
    fn buffers_too_small_for_any_packet_never_stall(pieces in stream(12), chunk in 1usize..16) {
        for decoded in [decode::<4>(&pieces, chunk), decode::<7>(&pieces, chunk)] {
            prop_assert!(decoded.packets.is_empty());
            prop_assert_eq!(decoded.dropped_bytes, decoded.fed as u64);
            prop_assert!(decoded.results <= decoded.fed);
        }
    }

    #[test]
    fn a_packet_after_garbage_and_a_pause_is_always_decoded_at_once(
        garbage in stream(20),
        packet in valid_packet(),
        after in vec(noise(), 0..4),
        chunk in 1usize..64,
    ) {
        let mut pieces = garbage;
        pieces.push(Piece::Idle);
        let before = pieces.len();
        pieces.push(Piece::Bytes(packet.clone()));
        pieces.extend(after.into_iter().map(Piece::Bytes));
        let decoded = decode::<1024>(&pieces, chunk);
        check(&pieces, &decoded, 1024)?;
        let earlier = decoded.after_piece[before - 1];
        let expected = packet_at(&packet, 0, 1024).expect("valid").1;
        prop_assert_eq!(decoded.packets.get(earlier), Some(&expected));
        // As soon as its last byte is in: no further byte or pause needed.
        prop_assert_eq!(decoded.after_piece[before], earlier + 1);
    }

    #[test]
    fn a_packet_after_header_fragments_is_decoded_at_once(
        fragments in vec(fragment(), 0..20),
        packet in valid_packet(),
        chunk in 1usize..64,
    ) {
        // Fragments without a whole header (and so no false start) end nothing: the packet
        // right behind them, with no pause, comes out as soon as it is complete.
        let garbage = fragments.concat();
        prop_assume!(!garbage.windows(4).any(|w| w == HEADER));
        let pieces = [Piece::Bytes(garbage), Piece::Bytes(packet.clone())];
        let decoded = decode::<1024>(&pieces, chunk);
        let expected = packet_at(&packet, 0, 1024).expect("valid").1;
        prop_assert_eq!(decoded.after_piece[1], 1);
        prop_assert_eq!(&decoded.packets, &vec![expected]);
    }

    #[test]
    fn the_bus_answers_a_ping_after_garbage_and_a_pause(
        garbage in noise_stream(30),
        chunk in 1usize..64,
    ) {
        let mut bus = EmulatedBus::with_ids(&[1]);
        for piece in &garbage {
            match piece {
                Piece::Bytes(bytes) => bytes.chunks(chunk).for_each(|part| {
                    bus.receive(part);
                }),
                Piece::Idle => {
                    bus.line_idle();
                }
            }
        }
        bus.line_idle();
        prop_assert_eq!(bus.pending_input(), 0);
        // Unless the garbage held a valid packet by chance (which may have changed the servo),
        // the ping is answered, once.
        if reference(&segments(&garbage), 1024).is_empty() {
            let replies = bus.receive(&PING);
            prop_assert_eq!(replies.len(), 1);
            prop_assert_eq!(replies[0].id, 1);
        }
    }

    #[test]
    fn the_master_never_panics_nor_hangs_on_any_reply(
        reads in vec(prop_oneof![4 => noise(), 1 => damaged_packet(), 1 => Just(Vec::new())], 0..30),
    ) {
        let mut master = Master::new(Script(reads.into()), link());
        // Returns (the script runs dry: a timeout at worst), with a value or a typed error.
        let _ = master.ping(1);
        prop_assert_eq!(master.ping(1).ok(), None, "nothing left to answer");
    }

    #[test]
    fn the_master_reads_a_reply_after_a_false_start_and_a_quiet_read(
        garbage in vec(any::<u8>(), 0..200),
        len_field in 3u16..1000,
        cut in vec(1usize..64, 1..8),
    ) {
        // Garbage without a header cannot be a packet or a rejection; the false start at its
        // end waits for bytes until the read that sees nothing.
        prop_assume!(!garbage.windows(4).any(|w| w == HEADER));
        let mut noise = garbage;
        noise.extend_from_slice(&HEADER);
        noise.push(1);
        noise.extend_from_slice(&len_field.to_le_bytes());
        let mut reads: VecDeque<Vec<u8>> = VecDeque::new();
        let mut rest = noise.as_slice();
        for &n in cut.iter().cycle().take(64) {
            let (head, tail) = rest.split_at(n.min(rest.len()));
            reads.push_back(head.to_vec());
            rest = tail;
            if rest.is_empty() {
                break;
            }
        }
        if !rest.is_empty() {
            reads.push_back(rest.to_vec());
        }
        reads.push_back(Vec::new());
        reads.push_back(ping_status());
        let mut master = Master::new(Script(reads), link());
        prop_assert_eq!(master.ping(1).map(|reply| reply.model_number), Ok(1030));
    }
}

#[test]
fn the_reference_unstuffs_as_the_spec_example() {
    // Homing Offset FF FF FD FF, stuffed: FF FF FD FD FF (spec §3).
    let stuffed = [
        0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x0A, 0x00, 0x03, 0x14, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0xFF,
        0x23, 0x83,
    ];
    let (total, (id, instruction, params)) = packet_at(&stuffed, 0, 1024).expect("valid");
    assert_eq!((total, id, instruction), (17, 1, 0x03));
    assert_eq!(params, [0x14, 0x00, 0xFF, 0xFF, 0xFD, 0xFF]);
}
