#![cfg(feature = "dynamixel")]
//! Property tests: every instruction and status round-trips through encoding, the streaming
//! decoder and decoding, whatever its payload (stuffing included); and random bytes,
//! truncations and bit flips fed to the decoder never panic and never yield a frame whose CRC
//! did not check.
#![cfg(feature = "dynamixel")]

use proptest::collection::vec;
use proptest::prelude::*;
use upright_drivers::dynamixel::crc::crc16;
use upright_drivers::dynamixel::{
    BackupOperation, BulkReadRecord, BulkWriteRecord, ErrorField, FactoryResetScope, Frame,
    Instruction, InstructionPacket, Records, Status, StreamDecoder, SyncWriteRecord,
};

/// Payload bytes biased towards the stuffing pattern, so many packets need stuffing.
fn payload_byte() -> impl Strategy<Value = u8> {
    prop_oneof![3 => Just(0xFF), 2 => Just(0xFD), 3 => any::<u8>()]
}

fn payload(max: usize) -> impl Strategy<Value = Vec<u8>> {
    vec(payload_byte(), 0..max)
}

fn unicast_id() -> impl Strategy<Value = u8> {
    prop_oneof![0u8..=252, Just(0xFE)]
}

/// An instruction with owned data; `packet` borrows it as the typed form.
#[derive(Debug, Clone)]
enum Owned {
    Ping,
    Read(u16, u16),
    Write(u16, Vec<u8>),
    RegWrite(u16, Vec<u8>),
    Action,
    FactoryReset(FactoryResetScope),
    Reboot,
    Clear,
    Backup(BackupOperation),
    SyncRead(u16, u16, Vec<u8>, bool),
    SyncWrite(u16, Vec<(u8, Vec<u8>)>),
    BulkRead(Vec<(u8, u16, u16)>, bool),
    BulkWrite(Vec<(u8, u16, Vec<u8>)>),
}

fn owned_instruction() -> impl Strategy<Value = Owned> {
    let scope = prop_oneof![
        Just(FactoryResetScope::All),
        Just(FactoryResetScope::ExceptId),
        Just(FactoryResetScope::ExceptIdAndBaudRate)
    ];
    let backup = prop_oneof![Just(BackupOperation::Store), Just(BackupOperation::Restore)];
    let sync_write = (0usize..6).prop_flat_map(|len| {
        (
            any::<u16>(),
            vec((any::<u8>(), vec(payload_byte(), len..=len)), 0..6),
        )
    });
    prop_oneof![
        Just(Owned::Ping),
        (any::<u16>(), any::<u16>()).prop_map(|(a, l)| Owned::Read(a, l)),
        (any::<u16>(), payload(40)).prop_map(|(a, d)| Owned::Write(a, d)),
        (any::<u16>(), payload(40)).prop_map(|(a, d)| Owned::RegWrite(a, d)),
        Just(Owned::Action),
        scope.prop_map(Owned::FactoryReset),
        Just(Owned::Reboot),
        Just(Owned::Clear),
        backup.prop_map(Owned::Backup),
        (any::<u16>(), any::<u16>(), payload(10), any::<bool>())
            .prop_map(|(a, l, ids, fast)| Owned::SyncRead(a, l, ids, fast)),
        sync_write.prop_map(|(a, records)| Owned::SyncWrite(a, records)),
        (
            vec((payload_byte(), any::<u16>(), any::<u16>()), 0..6),
            any::<bool>()
        )
            .prop_map(|(r, fast)| Owned::BulkRead(r, fast)),
        vec((any::<u8>(), any::<u16>(), payload(8)), 0..5).prop_map(Owned::BulkWrite),
    ]
}

/// Encodes the owned instruction's typed form, checks `encoded_len`, and returns the bytes and
/// the typed form's debug text (the typed form borrows locals, so it is compared as text).
fn encode_owned(id: u8, owned: &Owned, out: &mut Vec<u8>) -> String {
    let sync_records: Vec<SyncWriteRecord<'_>>;
    let bulk_reads: Vec<BulkReadRecord>;
    let bulk_writes: Vec<BulkWriteRecord<'_>>;
    let instruction = match owned {
        Owned::Ping => Instruction::Ping,
        Owned::Read(address, length) => Instruction::Read {
            address: *address,
            length: *length,
        },
        Owned::Write(address, data) => Instruction::Write {
            address: *address,
            data,
        },
        Owned::RegWrite(address, data) => Instruction::RegWrite {
            address: *address,
            data,
        },
        Owned::Action => Instruction::Action,
        Owned::FactoryReset(scope) => Instruction::FactoryReset(*scope),
        Owned::Reboot => Instruction::Reboot,
        Owned::Clear => Instruction::ClearMultiTurn,
        Owned::Backup(operation) => Instruction::ControlTableBackup(*operation),
        Owned::SyncRead(address, length, ids, fast) => {
            let (address, length) = (*address, *length);
            if *fast {
                Instruction::FastSyncRead {
                    address,
                    length,
                    ids,
                }
            } else {
                Instruction::SyncRead {
                    address,
                    length,
                    ids,
                }
            }
        }
        Owned::SyncWrite(address, records) => {
            sync_records = records
                .iter()
                .map(|(id, data)| SyncWriteRecord { id: *id, data })
                .collect();
            let length = records.first().map_or(0, |(_, data)| data.len() as u16);
            Instruction::SyncWrite {
                address: *address,
                length,
                records: Records::new(&sync_records),
            }
        }
        Owned::BulkRead(records, fast) => {
            bulk_reads = records
                .iter()
                .map(|&(id, address, length)| BulkReadRecord {
                    id,
                    address,
                    length,
                })
                .collect();
            if *fast {
                Instruction::FastBulkRead(Records::new(&bulk_reads))
            } else {
                Instruction::BulkRead(Records::new(&bulk_reads))
            }
        }
        Owned::BulkWrite(records) => {
            bulk_writes = records
                .iter()
                .map(|(id, address, data)| BulkWriteRecord {
                    id: *id,
                    address: *address,
                    data,
                })
                .collect();
            Instruction::BulkWrite(Records::new(&bulk_writes))
        }
    };
    let packet = InstructionPacket::new(id, instruction);
    let mut buf = vec![0u8; 1024];
    let len = packet.encode(&mut buf).expect("fits");
    assert_eq!(packet.encoded_len(), Ok(len));
    out.extend_from_slice(&buf[..len]);
    format!("{packet:?}")
}

/// Decodes every frame of `bytes`, failing on a rejection.
fn decode_all(bytes: &[u8], chunk: usize) -> Vec<(u8, u8, Vec<u8>)> {
    let mut decoder = StreamDecoder::new();
    let mut frames = Vec::new();
    for piece in bytes.chunks(chunk.max(1)) {
        decoder.feed_all(piece, |result| {
            let frame = result.expect("valid packet");
            frames.push((frame.id, frame.instruction, frame.params.to_vec()));
        });
    }
    frames
}

/// A decoded packet as the references see it: (id, instruction, unstuffed params).
type PlainPacket = (u8, u8, Vec<u8>);

/// The CRC-valid packet that starts at `bytes[start]`, if any, and its length in bytes.
fn packet_at(bytes: &[u8], start: usize) -> Option<(usize, PlainPacket)> {
    let rest = &bytes[start..];
    if rest.len() < 10 || rest[..4] != [0xFF, 0xFF, 0xFD, 0x00] {
        return None;
    }
    let len = usize::from(u16::from_le_bytes([rest[5], rest[6]]));
    let total = 7 + len;
    // The decoder's buffer is 1024 bytes: a longer packet is rejected.
    if len < 3 || total > 1024 || total > rest.len() {
        return None;
    }
    let crc = u16::from_le_bytes([rest[total - 2], rest[total - 1]]);
    if crc16(&rest[..total - 2]) != crc {
        return None;
    }
    let (id, instruction) = (rest[4], rest[7]);
    let raw = &rest[8..total - 2];
    let params = if id == 0xFE && instruction == 0x55 {
        raw.to_vec()
    } else {
        naive_unstuff(instruction, raw)
    };
    Some((total, (id, instruction, params)))
}

/// An independent reference: every (id, instruction, unstuffed params) that a CRC-valid packet
/// anywhere in `bytes` would give, by brute force over every start position.
fn crc_valid_packets(bytes: &[u8]) -> Vec<PlainPacket> {
    (0..bytes.len())
        .filter_map(|start| packet_at(bytes, start).map(|(_, packet)| packet))
        .collect()
}

/// The packets a resynchronizing reader takes from `bytes`: at each position, the CRC-valid
/// packet that starts there (then on after it), else the next position.
fn resynchronizing_reader(bytes: &[u8]) -> Vec<PlainPacket> {
    let (mut found, mut start) = (Vec::new(), 0);
    while start < bytes.len() {
        match packet_at(bytes, start) {
            Some((total, packet)) => {
                found.push(packet);
                start += total;
            }
            None => start += 1,
        }
    }
    found
}

fn naive_unstuff(instruction: u8, raw: &[u8]) -> Vec<u8> {
    let mut body = vec![instruction];
    let mut i = 0;
    while i < raw.len() {
        body.push(raw[i]);
        let n = body.len();
        let stuffed =
            n >= 3 && body[n - 3..] == [0xFF, 0xFF, 0xFD] && raw.get(i + 1) == Some(&0xFD);
        i += if stuffed { 2 } else { 1 };
    }
    body.remove(0);
    body
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn instructions_round_trip(id in unicast_id(), owned in owned_instruction(), chunk in 1usize..40) {
        let mut bytes = Vec::new();
        let typed = encode_owned(id, &owned, &mut bytes);
        let frames = decode_all(&bytes, chunk);
        prop_assert_eq!(frames.len(), 1);
        let (fid, instruction, params) = &frames[0];
        let frame = Frame { id: *fid, instruction: *instruction, params };
        let decoded = InstructionPacket::decode(&frame).expect("decodes");
        prop_assert_eq!(format!("{decoded:?}"), typed);
        // Encoding the decoded form again gives the same bytes.
        let mut again = vec![0u8; bytes.len()];
        prop_assert_eq!(decoded.encode(&mut again), Ok(bytes.len()));
        prop_assert_eq!(again, bytes);
    }

    #[test]
    fn statuses_round_trip(id in 0u8..=252, error in any::<u8>(), params in payload(60)) {
        let status = Status { id, error: ErrorField::from_byte(error), params: &params };
        let mut buf = vec![0u8; 256];
        let len = status.encode(&mut buf).expect("fits");
        prop_assert_eq!(status.encoded_len(), Ok(len));
        let frames = decode_all(&buf[..len], 5);
        let (fid, instruction, fparams) = &frames[0];
        let decoded = Status::decode(&Frame { id: *fid, instruction: *instruction, params: fparams }).expect("status");
        prop_assert_eq!(decoded, status);
        prop_assert_eq!(decoded.error.to_byte(), error);
    }

    #[test]
    fn random_bytes_never_panic_nor_yield_unchecked_frames(bytes in vec(prop_oneof![payload_byte(), Just(0u8), Just(3u8)], 0..2000), chunk in 1usize..300) {
        let reference = crc_valid_packets(&bytes);
        let mut decoder = StreamDecoder::new();
        for piece in bytes.chunks(chunk) {
            decoder.feed_all(piece, |result| {
                if let Ok(frame) = result {
                    let seen = (frame.id, frame.instruction, frame.params.to_vec());
                    assert!(reference.contains(&seen), "frame without a valid CRC: {seen:?}");
                    let _ = InstructionPacket::decode(&frame);
                    let _ = Status::decode(&frame);
                }
            });
        }
        prop_assert!(decoder.buffered() <= 1024);
    }

    #[test]
    fn bit_flips_are_rejected_or_checked(owned in owned_instruction(), flips in vec((any::<prop::sample::Index>(), 0u8..8), 1..4)) {
        let mut bytes = Vec::new();
        encode_owned(1, &owned, &mut bytes);
        for (at, bit) in flips {
            let i = at.index(bytes.len());
            bytes[i] ^= 1 << bit;
        }
        let reference = crc_valid_packets(&bytes);
        let mut decoder = StreamDecoder::new();
        decoder.feed_all(&bytes, |result| {
            if let Ok(frame) = result {
                let seen = (frame.id, frame.instruction, frame.params.to_vec());
                assert!(reference.contains(&seen), "frame without a valid CRC: {seen:?}");
            }
        });
    }

    #[test]
    fn packets_are_recovered_after_garbage_and_truncations(
        packets in vec((owned_instruction(), 0usize..30), 1..6),
        garbage in vec(vec(0u8..0xFF, 0..40), 6),
        chunk in 1usize..64,
    ) {
        // Garbage without FF cannot form a header; a truncated packet can, and swallows what
        // follows until its LEN is reached, so a filler tail lets every false start complete.
        let mut stream = Vec::new();
        let mut expected = Vec::new();
        for (i, (owned, cut)) in packets.iter().enumerate() {
            stream.extend_from_slice(&garbage[i]);
            let mut truncated = Vec::new();
            encode_owned(2, owned, &mut truncated);
            // Cut at least the whole CRC off: with only its last byte missing, the next packet's
            // first byte (FF) completes it whenever the CRC's high byte is FF, a valid packet.
            truncated.truncate((*cut).min(truncated.len() - 3));
            stream.extend_from_slice(&truncated);
            let mut whole = Vec::new();
            encode_owned(1, owned, &mut whole);
            expected.extend(crc_valid_packets(&whole));
            stream.extend_from_slice(&whole);
        }
        stream.extend(std::iter::repeat_n(0u8, 1100));
        let mut decoded = Vec::new();
        let mut decoder = StreamDecoder::new();
        for piece in stream.chunks(chunk) {
            decoder.feed_all(piece, |result| {
                if let Ok(frame) = result {
                    decoded.push((frame.id, frame.instruction, frame.params.to_vec()));
                }
            });
        }
        // A truncated packet completed by the bytes after it has a valid CRC about once in
        // 65,536 false starts, and is then a packet (it swallows the next one's header): the
        // reference reader says which. Without such a coincidence it is every whole packet.
        let reference = resynchronizing_reader(&stream);
        prop_assert_eq!(&decoded, &reference);
        if reference.iter().all(|(id, _, _)| *id == 1) {
            prop_assert_eq!(decoded, expected);
        }
    }
}

/// Regression (found by `packets_are_recovered_after_garbage_and_truncations` in CI): a Sync
/// Write to ID 2 cut 3 bytes short, whose last kept parameter is FF, followed by a whole
/// packet. FF FF FD (the next header) completes it with CRC 0xFDFF, which is its CRC: the bytes
/// are a valid packet to ID 2, so the decoder yields it and the packet to ID 1 is lost, as a
/// servo on the bus would see it.
#[test]
fn a_truncated_packet_completed_by_the_next_header_is_a_packet_when_its_crc_checks() {
    let records = [
        (17, vec![37, 253]),
        (41, vec![255, 253]),
        (147, vec![95, 255]),
    ];
    let owned = Owned::SyncWrite(0xE781, records.to_vec());
    let (mut stream, mut whole) = (Vec::new(), Vec::new());
    encode_owned(2, &owned, &mut stream);
    let crc = u16::from_le_bytes([stream[stream.len() - 2], stream[stream.len() - 1]]);
    assert_eq!((stream[stream.len() - 3], crc), (0xFF, 0xFDFF));
    stream.truncate(stream.len() - 3);
    encode_owned(1, &owned, &mut whole);
    stream.extend_from_slice(&whole);
    stream.extend(std::iter::repeat_n(0u8, 64));
    let mut ids = Vec::new();
    StreamDecoder::new().feed_all(&stream, |result| {
        if let Ok(frame) = result {
            ids.push(frame.id);
        }
    });
    assert_eq!(ids, [2]);
    assert_eq!(resynchronizing_reader(&stream).len(), 1);
}
