#![cfg(feature = "odrive")]
//! Fuzz targets for the ODrive stream decoder (sync `AA`, length, CRC-8, packet, CRC-16) and
//! the MoCap packet stream, run on stable as bounded property tests with a fixed seed and a
//! fixed number of cases (`CASES`), so CI time stays bounded.
//!
//! Inputs are streams of wire-like pieces (sync bytes, false headers, valid frames and
//! packets, corrupted and truncated ones, random bytes) in random chunks, with pauses (the line
//! idle) between some. Each target checks that decoding never panics, that every byte fed is
//! delivered or counted as dropped, and compares the output with a reference reader written
//! from the spec: within each stretch between pauses, at each position the intact frame that
//! starts there (then on after it), else the next position. The reference is exact, so no case
//! is excused, and a valid frame sent after garbage and a pause is always decoded.

use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::cell::RefCell;
use std::collections::BTreeMap;
use upright_drivers::odrive::crc::{crc16, crc8, CRC16_INIT, CRC8_INIT};
use upright_drivers::odrive::mocap::{
    MocapDecoder, Quaternion, RigidBodyPose, MOCAP_PACKET_LEN, MOCAP_SYNC,
};
use upright_drivers::odrive::stream::{
    encode_stream_frame, StreamDecoder, MAX_STREAM_FRAME_LEN, MAX_STREAM_PACKET_LEN, SYNC_BYTE,
};

/// Cases per target: each runs in about 0.5-3 s in a debug build.
const CASES: u32 = 1000;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: CASES,
        rng_seed: RngSeed::Fixed(18),
        ..ProptestConfig::default()
    }
}

/// What arrives on the line: bytes, or a pause.
#[derive(Debug, Clone)]
enum Piece {
    Bytes(Vec<u8>),
    Idle,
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

/// Plays `pieces` in `chunk`-byte reads: `on_read` for each read, `on_idle` at each pause and
/// at the end. Returns the bytes fed.
fn play(
    pieces: &[Piece],
    chunk: usize,
    mut on_read: impl FnMut(&[u8]),
    mut on_idle: impl FnMut(),
) -> usize {
    let mut fed = 0;
    for piece in pieces {
        match piece {
            Piece::Bytes(bytes) => bytes.chunks(chunk).for_each(|read| {
                fed += read.len();
                on_read(read);
            }),
            Piece::Idle => on_idle(),
        }
    }
    on_idle();
    fed
}

// ---- ODrive stream framing ----

fn frame(packet: &[u8]) -> Vec<u8> {
    let mut out = [0u8; MAX_STREAM_FRAME_LEN];
    let len = encode_stream_frame(packet, &mut out).expect("packet fits");
    out[..len].to_vec()
}

fn packet_bytes() -> impl Strategy<Value = Vec<u8>> {
    vec(
        prop_oneof![1 => Just(SYNC_BYTE), 4 => any::<u8>()],
        0..=MAX_STREAM_PACKET_LEN,
    )
}

/// A frame with a bit flipped, cut short, or a byte removed.
fn damaged_frame() -> impl Strategy<Value = Vec<u8>> {
    (packet_bytes(), any::<prop::sample::Index>(), 0u8..8, 0u8..3).prop_map(
        |(packet, at, bit, how)| {
            let mut framed = frame(&packet);
            let i = at.index(framed.len());
            match how {
                0 => framed[i] ^= 1 << bit,
                1 => framed.truncate(i),
                _ => {
                    framed.remove(i);
                }
            }
            framed
        },
    )
}

/// Sync bytes, headers whose CRC-8 checks with any length (false starts), random bytes.
fn stream_noise() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        Just(vec![SYNC_BYTE]),
        (0u8..=127).prop_map(|len| vec![SYNC_BYTE, len, crc8(CRC8_INIT, &[SYNC_BYTE, len])]),
        vec(any::<u8>(), 1..24),
    ]
}

/// `bytes` with a pause inside.
fn paused(bytes: Vec<u8>, at: prop::sample::Index) -> Vec<Piece> {
    let (head, tail) = bytes.split_at(at.index(bytes.len()));
    vec![
        Piece::Bytes(head.to_vec()),
        Piece::Idle,
        Piece::Bytes(tail.to_vec()),
    ]
}

/// Line traffic: noise, frames, damaged frames, frames cut by a pause, pauses.
fn stream(max_tokens: usize) -> impl Strategy<Value = Vec<Piece>> {
    let bytes = prop_oneof![
        4 => stream_noise(),
        2 => packet_bytes().prop_map(|packet| frame(&packet)),
        2 => damaged_frame(),
    ];
    let cut = (packet_bytes(), any::<prop::sample::Index>())
        .prop_map(|(packet, at)| paused(frame(&packet), at));
    let token = prop_oneof![
        9 => bytes.prop_map(|bytes| vec![Piece::Bytes(bytes)]),
        1 => cut,
        1 => Just(vec![Piece::Idle]),
    ];
    vec(token, 0..max_tokens).prop_map(|tokens| tokens.concat())
}

/// The intact frame at `bytes[start..]`: its packet and frame length.
fn frame_at(bytes: &[u8], start: usize) -> Option<(Vec<u8>, usize)> {
    let rest = &bytes[start..];
    let len = usize::from(*rest.get(1)?);
    let end = 3 + len + 2;
    let intact = rest[0] == SYNC_BYTE
        && len <= MAX_STREAM_PACKET_LEN
        && rest.len() >= end
        && crc8(CRC8_INIT, &rest[..3]) == 0
        && crc16(CRC16_INIT, &rest[3..end]) == 0;
    intact.then(|| (rest[3..3 + len].to_vec(), end))
}

/// The reference reader, per stretch between pauses.
fn stream_reference(segments: &[Vec<u8>]) -> Vec<(Vec<u8>, usize)> {
    let mut found = Vec::new();
    for segment in segments {
        let mut start = 0;
        while start < segment.len() {
            match frame_at(segment, start) {
                Some((packet, end)) => {
                    found.push((packet, end));
                    start += end;
                }
                None => start += 1,
            }
        }
    }
    found
}

/// What a decoder made of a stream.
struct Decoded<D, T> {
    decoder: D,
    out: Vec<T>,
    /// Decoded before the final pause (at the end of the stream).
    before_final_pause: usize,
    fed: usize,
}

/// Decodes `pieces`, a pause at each `Idle` and at the end.
fn stream_decode(pieces: &[Piece], chunk: usize) -> Decoded<StreamDecoder, Vec<u8>> {
    let decoder = RefCell::new(StreamDecoder::new());
    let packets = RefCell::new(Vec::new());
    let mut before_final_pause = 0;
    let fed = play(
        pieces,
        chunk,
        |read| {
            let mut packets = packets.borrow_mut();
            decoder
                .borrow_mut()
                .feed(read, |packet| packets.push(packet.to_vec()));
        },
        || {
            let mut packets = packets.borrow_mut();
            before_final_pause = packets.len();
            decoder
                .borrow_mut()
                .flush_idle(|packet| packets.push(packet.to_vec()));
        },
    );
    Decoded {
        decoder: decoder.into_inner(),
        out: packets.into_inner(),
        before_final_pause,
        fed,
    }
}

fn check_stream(
    pieces: &[Piece],
    chunk: usize,
) -> Result<Decoded<StreamDecoder, Vec<u8>>, TestCaseError> {
    let decoded = stream_decode(pieces, chunk);
    let (packets, decoder, fed) = (&decoded.out, &decoded.decoder, decoded.fed);
    let expected = stream_reference(&segments(pieces));
    let expected_packets: Vec<Vec<u8>> = expected.iter().map(|(p, _)| p.clone()).collect();
    prop_assert_eq!(packets, &expected_packets);
    let stats = decoder.stats();
    prop_assert_eq!(stats.packets, expected.len() as u64);
    let in_frames: usize = expected.iter().map(|(_, end)| end).sum();
    prop_assert_eq!(stats.dropped_bytes, (fed - in_frames) as u64);
    prop_assert_eq!(decoder.buffered(), 0);
    Ok(decoded)
}

// ---- MoCap packets ----

fn pose() -> impl Strategy<Value = RigidBodyPose> {
    (0u8..4, any::<u8>(), any::<[u32; 7]>()).prop_map(|(body_id, sequence, bits)| {
        let f = bits.map(f32::from_bits);
        RigidBodyPose {
            body_id,
            sequence,
            position: [f[0], f[1], f[2]],
            orientation: Quaternion {
                x: f[3],
                y: f[4],
                z: f[5],
                w: f[6],
            },
        }
    })
}

/// A packet with a bit flipped, cut short, or a byte removed.
fn damaged_mocap() -> impl Strategy<Value = Vec<u8>> {
    (pose(), any::<prop::sample::Index>(), 0u8..8, 0u8..3).prop_map(|(pose, at, bit, how)| {
        let mut packet = pose.encode().to_vec();
        let i = at.index(packet.len());
        match how {
            0 => packet[i] ^= 1 << bit,
            1 => packet.truncate(i),
            _ => {
                packet.remove(i);
            }
        }
        packet
    })
}

fn mocap_noise() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        Just(vec![MOCAP_SYNC]),
        vec(prop_oneof![1 => Just(MOCAP_SYNC), 3 => any::<u8>()], 1..40),
    ]
}

/// Radio traffic: noise, packets, damaged packets, packets cut by a pause, pauses.
fn mocap_stream(max_tokens: usize) -> impl Strategy<Value = Vec<Piece>> {
    let bytes = prop_oneof![
        3 => mocap_noise(),
        3 => pose().prop_map(|pose| pose.encode().to_vec()),
        2 => damaged_mocap(),
    ];
    let cut = (pose(), any::<prop::sample::Index>())
        .prop_map(|(pose, at)| paused(pose.encode().to_vec(), at));
    let token = prop_oneof![
        9 => bytes.prop_map(|bytes| vec![Piece::Bytes(bytes)]),
        1 => cut,
        1 => Just(vec![Piece::Idle]),
    ];
    vec(token, 0..max_tokens).prop_map(|tokens| tokens.concat())
}

/// Whether the 32 bytes at `bytes[start..]` are an intact packet: sync byte, and the CRC-8 of
/// bytes 0-2 and 4-31 in byte 3.
fn mocap_at(bytes: &[u8], start: usize) -> Option<&[u8]> {
    let packet = bytes.get(start..start + MOCAP_PACKET_LEN)?;
    let crc = crc8(crc8(CRC8_INIT, &packet[..3]), &packet[4..]);
    (packet[0] == MOCAP_SYNC && packet[3] == crc).then_some(packet)
}

/// What the reference reader makes of a MoCap stream.
#[derive(Debug, Default, PartialEq)]
struct MocapReference {
    /// Delivered: the packet bytes and the packets missed before it.
    samples: Vec<(Vec<u8>, u8)>,
    /// Intact packets that were repeats or late (not delivered).
    stale: u64,
    /// Candidates with the sync byte and 32 bytes whose CRC failed.
    corrupted: u64,
    /// Bytes in intact packets, delivered or stale.
    in_packets: usize,
}

/// The reference: intact packets per stretch as for the stream framing, then the sequence rule
/// (per body, a step of 1..=128 is new with step - 1 missed; 0 or more is a repeat or late).
fn mocap_reference(segments: &[Vec<u8>]) -> MocapReference {
    let mut out = MocapReference::default();
    let mut last: BTreeMap<u8, u8> = BTreeMap::new();
    for segment in segments {
        let mut start = 0;
        while start < segment.len() {
            let Some(packet) = mocap_at(segment, start) else {
                let complete = segment.len() - start >= MOCAP_PACKET_LEN;
                out.corrupted += u64::from(segment[start] == MOCAP_SYNC && complete);
                start += 1;
                continue;
            };
            let (body, sequence) = (packet[1], packet[2]);
            let step = last.get(&body).map_or(1, |&l| sequence.wrapping_sub(l));
            if step == 0 || step > 128 {
                out.stale += 1;
            } else {
                last.insert(body, sequence);
                out.samples.push((packet.to_vec(), step - 1));
            }
            out.in_packets += MOCAP_PACKET_LEN;
            start += MOCAP_PACKET_LEN;
        }
    }
    out
}

/// Decodes `pieces` with a MoCap decoder, a pause at each `Idle` and at the end. The output is
/// what the decoder saw, as a [`MocapReference`].
fn mocap_decode(pieces: &[Piece], chunk: usize) -> Decoded<MocapDecoder, MocapReference> {
    let decoder = RefCell::new(MocapDecoder::new());
    let samples = RefCell::new(Vec::new());
    let mut before_final_pause = 0;
    let fed = play(
        pieces,
        chunk,
        |read| {
            let mut samples = samples.borrow_mut();
            decoder.borrow_mut().feed(read, |sample| {
                samples.push((sample.pose.encode().to_vec(), sample.missed_before));
            });
        },
        || {
            before_final_pause = samples.borrow().len();
            decoder.borrow_mut().line_idle();
        },
    );
    let decoder = decoder.into_inner();
    let stats = decoder.stats();
    let seen = MocapReference {
        samples: samples.into_inner(),
        stale: stats.stale,
        corrupted: stats.corrupted,
        in_packets: MOCAP_PACKET_LEN * (stats.packets + stats.stale) as usize,
    };
    Decoded {
        decoder,
        out: vec![seen],
        before_final_pause,
        fed,
    }
}

fn check_mocap(
    pieces: &[Piece],
    chunk: usize,
) -> Result<Decoded<MocapDecoder, MocapReference>, TestCaseError> {
    let decoded = mocap_decode(pieces, chunk);
    let (seen, decoder, fed) = (&decoded.out[0], &decoded.decoder, decoded.fed);
    let expected = mocap_reference(&segments(pieces));
    prop_assert_eq!(seen, &expected);
    let stats = decoder.stats();
    prop_assert_eq!(stats.packets, expected.samples.len() as u64);
    let missed: u64 = expected.samples.iter().map(|(_, m)| u64::from(*m)).sum();
    prop_assert_eq!(stats.missed, missed);
    prop_assert_eq!(stats.dropped_bytes, (fed - expected.in_packets) as u64);
    prop_assert_eq!(decoder.buffered(), 0);
    Ok(decoded)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn odrive_streams_decode_as_the_reference_reader(
        pieces in stream(20),
        chunk in 1usize..64,
    ) {
        check_stream(&pieces, chunk)?;
    }

    #[test]
    fn an_odrive_frame_after_garbage_and_a_pause_is_always_decoded(
        garbage in stream(10),
        packet in packet_bytes(),
        chunk in 1usize..64,
    ) {
        let mut pieces = garbage.clone();
        pieces.push(Piece::Idle);
        pieces.push(Piece::Bytes(frame(&packet)));
        let decoded = check_stream(&pieces, chunk)?;
        let before = stream_reference(&segments(&garbage)).len();
        prop_assert_eq!(decoded.out.get(before), Some(&packet));
        prop_assert_eq!(decoded.out.len(), before + 1);
        // As soon as its last byte is in, before the line goes idle again.
        prop_assert_eq!(decoded.before_final_pause, before + 1);
    }

    #[test]
    fn mocap_packet_parser_takes_exactly_the_intact_packets(
        bytes in vec(prop_oneof![1 => Just(MOCAP_SYNC), 4 => any::<u8>()], 0..70),
    ) {
        let parsed = RigidBodyPose::decode(&bytes);
        prop_assert_eq!(parsed.is_ok(), bytes.len() == MOCAP_PACKET_LEN && mocap_at(&bytes, 0).is_some());
        if let Ok(pose) = parsed {
            // Every bit comes back, NaN payloads included.
            prop_assert_eq!(pose.encode().to_vec(), bytes);
            let _ = pose.pitch();
        }
    }

    #[test]
    fn mocap_streams_decode_as_the_reference_reader(
        pieces in mocap_stream(30),
        chunk in 1usize..64,
    ) {
        check_mocap(&pieces, chunk)?;
    }

    #[test]
    fn a_mocap_packet_after_garbage_and_a_pause_is_always_decoded(
        garbage in mocap_stream(16),
        last in pose(),
        chunk in 1usize..64,
    ) {
        let mut pieces = garbage.clone();
        pieces.push(Piece::Idle);
        pieces.push(Piece::Bytes(last.encode().to_vec()));
        let decoded = check_mocap(&pieces, chunk)?;
        let seen = &decoded.out[0];
        let before = mocap_reference(&segments(&garbage));
        // It is parsed; it is delivered unless the sequence rule makes it a repeat of, or
        // older than, a packet of its body in the garbage (the reference says which).
        let delivered = seen.samples.len() == before.samples.len() + 1;
        prop_assert_eq!(delivered || seen.stale == before.stale + 1, true);
        if delivered {
            prop_assert_eq!(&seen.samples.last().expect("one").0, &last.encode().to_vec());
            // As soon as its last byte is in, before the line goes idle again.
            prop_assert_eq!(decoded.before_final_pause, seen.samples.len());
        }
        let body_seen = before.samples.iter().any(|(packet, _)| packet[1] == last.body_id);
        if !body_seen {
            prop_assert!(delivered);
        }
    }
}
