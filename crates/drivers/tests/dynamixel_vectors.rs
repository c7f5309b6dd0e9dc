#![cfg(feature = "dynamixel")]
//! The byte vectors captured from the official ROBOTIS SDK (`shared/specs/dynamixel-vectors.json`):
//! every instruction encodes byte-exact from its typed form and decodes back, every status
//! decodes to what the SDK decoded, and the emulated bus, fed the instruction bytes in capture
//! order, answers the captured status bytes.
#![cfg(feature = "dynamixel")]

use upright_drivers::dynamixel::device::{EmulatedBus, PresentState};
use upright_drivers::dynamixel::fast_read::decode_reply;
use upright_drivers::dynamixel::{
    BackupOperation, BulkReadRecord, BulkWriteRecord, FactoryResetScope, Frame, Instruction,
    InstructionPacket, PingReply, Records, Status, StreamDecoder, SyncWriteRecord,
};

const VECTORS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/specs/dynamixel-vectors.json"
);

struct Vector {
    name: String,
    instruction: Vec<u8>,
    status: Vec<u8>,
}

fn hex(text: &str) -> Vec<u8> {
    text.split_whitespace()
        .map(|byte| {
            u8::from_str_radix(byte, 16).unwrap_or_else(|e| panic!("bad hex {byte:?}: {e}"))
        })
        .collect()
}

fn joined_hex(value: &serde_json::Value) -> Vec<u8> {
    value
        .as_array()
        .expect("hex list")
        .iter()
        .flat_map(|part| hex(part.as_str().expect("hex string")))
        .collect()
}

fn load_vectors() -> Vec<Vector> {
    let text = std::fs::read_to_string(VECTORS)
        .unwrap_or_else(|e| panic!("the Dynamixel vectors are missing at {VECTORS}: {e}"));
    let json: serde_json::Value = serde_json::from_str(&text).expect("vectors are JSON");
    json["results"]
        .as_array()
        .expect("results list")
        .iter()
        .map(|entry| Vector {
            name: entry["name"].as_str().expect("name").to_owned(),
            instruction: joined_hex(&entry["instruction"]),
            status: joined_hex(&entry["status"]),
        })
        .collect()
}

const PYTHON_UNSTUFFED_WRITE: &str = "STUFFED write homing offset id1 = -131073 (20,4)";
/// 0xFFFDFFFF little-endian: contains the header sequence, so it needs stuffing.
const HOMING_OFFSET: [u8; 4] = [0xFF, 0xFF, 0xFD, 0xFF];

static SYNC_PWM: [SyncWriteRecord<'static>; 2] = [
    SyncWriteRecord {
        id: 1,
        data: &[0x2C, 0x01],
    },
    SyncWriteRecord {
        id: 2,
        data: &[0xD4, 0xFE],
    },
];
static SYNC_POSITION: [SyncWriteRecord<'static>; 2] = [
    SyncWriteRecord {
        id: 1,
        data: &[150, 0, 0, 0],
    },
    SyncWriteRecord {
        id: 2,
        data: &[170, 0, 0, 0],
    },
];
static BULK_VOLTAGE_TEMPERATURE: [BulkReadRecord; 2] = [
    BulkReadRecord {
        id: 1,
        address: 144,
        length: 2,
    },
    BulkReadRecord {
        id: 2,
        address: 146,
        length: 1,
    },
];
static BULK_STATE: [BulkReadRecord; 2] = [
    BulkReadRecord {
        id: 1,
        address: 124,
        length: 12,
    },
    BulkReadRecord {
        id: 2,
        address: 128,
        length: 8,
    },
];
static FAST_BULK: [BulkReadRecord; 3] = [
    BulkReadRecord {
        id: 3,
        address: 132,
        length: 4,
    },
    BulkReadRecord {
        id: 7,
        address: 124,
        length: 2,
    },
    BulkReadRecord {
        id: 4,
        address: 146,
        length: 1,
    },
];
static BULK_WRITE: [BulkWriteRecord<'static>; 2] = [
    BulkWriteRecord {
        id: 1,
        address: 32,
        data: &[160, 0],
    },
    BulkWriteRecord {
        id: 2,
        address: 31,
        data: &[80],
    },
];

/// The typed form of each captured instruction, written from the vector's description.
fn typed(name: &str) -> InstructionPacket<'static> {
    use Instruction as I;
    let unicast = |instruction| InstructionPacket::new(1, instruction);
    let broadcast = InstructionPacket::broadcast;
    match name {
        "ping id1" => unicast(I::Ping),
        "read present position id1 (132,4)" => unicast(I::Read {
            address: 132,
            length: 4,
        }),
        "write goal position id1 = 512 (116,4)" => unicast(I::Write {
            address: 116,
            data: &[0, 2, 0, 0],
        }),
        "write operating mode id1 = 16 (PWM) (11,1)" => unicast(I::Write {
            address: 11,
            data: &[16],
        }),
        "write torque enable id1 = 1 (64,1)" => unicast(I::Write {
            address: 64,
            data: &[1],
        }),
        "write goal PWM id1 = -300 (100,2)" => unicast(I::Write {
            address: 100,
            data: &[0xD4, 0xFE],
        }),
        "reg write goal velocity id1 = 200 (104,4)" => unicast(I::RegWrite {
            address: 104,
            data: &[200, 0, 0, 0],
        }),
        "action id1" => unicast(I::Action),
        "reboot id1" => unicast(I::Reboot),
        "factory reset id1 option 0x01" => unicast(I::FactoryReset(FactoryResetScope::ExceptId)),
        "clear multi-turn id1" => unicast(I::ClearMultiTurn),
        "control table backup id1 (0x20, store)" => {
            unicast(I::ControlTableBackup(BackupOperation::Store))
        }
        "sync write goal PWM (100,2): id1=300, id2=-300" => broadcast(I::SyncWrite {
            address: 100,
            length: 2,
            records: Records::new(&SYNC_PWM),
        }),
        "sync write goal position (116,4): id1=150, id2=170 (manual example)" => {
            broadcast(I::SyncWrite {
                address: 116,
                length: 4,
                records: Records::new(&SYNC_POSITION),
            })
        }
        "sync read present position (132,4) ids 1,2 (manual example)" => broadcast(I::SyncRead {
            address: 132,
            length: 4,
            ids: &[1, 2],
        }),
        "sync read present velocity+position (128,8) ids 1,2" => broadcast(I::SyncRead {
            address: 128,
            length: 8,
            ids: &[1, 2],
        }),
        "fast sync read present velocity+position (128,8) ids 1,2" => broadcast(I::FastSyncRead {
            address: 128,
            length: 8,
            ids: &[1, 2],
        }),
        "fast sync read present position ids 3,7,4 (manual example)" => {
            broadcast(I::FastSyncRead {
                address: 132,
                length: 4,
                ids: &[3, 7, 4],
            })
        }
        "bulk read id1 voltage(144,2), id2 temperature(146,1) (manual example)" => {
            broadcast(I::BulkRead(Records::new(&BULK_VOLTAGE_TEMPERATURE)))
        }
        "bulk read id1 (124,12 = PWM,current,velocity,position), id2 (128,8)" => {
            broadcast(I::BulkRead(Records::new(&BULK_STATE)))
        }
        "fast bulk read id3 pos(132,4), id7 pwm(124,2), id4 temp(146,1) (manual example)" => {
            broadcast(I::FastBulkRead(Records::new(&FAST_BULK)))
        }
        "bulk write id1 max voltage(32,2)=160, id2 temp limit(31,1)=80 (manual example)" => {
            broadcast(I::BulkWrite(Records::new(&BULK_WRITE)))
        }
        PYTHON_UNSTUFFED_WRITE
        | "STUFFED (spec-correct, SDK addStuffing result kept) write homing offset id1 = -131073" => {
            unicast(I::Write {
                address: 20,
                data: &HOMING_OFFSET,
            })
        }
        "STUFFED read homing offset id1 (20,4) -> status is stuffed"
        | "read back homing offset id1" => unicast(I::Read {
            address: 20,
            length: 4,
        }),
        "broadcast ping" => broadcast(I::Ping),
        other => panic!("no typed form for vector {other:?}: add one"),
    }
}

/// Splits bytes into packets with the streaming decoder, failing on any rejection.
fn packets(bytes: &[u8]) -> Vec<Vec<u8>> {
    let mut decoder = StreamDecoder::new();
    let mut out = Vec::new();
    decoder.feed_all(bytes, |result| {
        let frame = result.unwrap_or_else(|rejected| panic!("rejected {rejected:?}"));
        out.push(reframe(&frame));
    });
    assert_eq!(decoder.buffered(), 0, "bytes left over");
    out
}

/// Keeps a decoded frame as (id, instruction, params) bytes so it can outlive the decoder.
fn reframe(frame: &Frame<'_>) -> Vec<u8> {
    let mut bytes = vec![frame.id, frame.instruction];
    bytes.extend_from_slice(frame.params);
    bytes
}

fn as_frame(bytes: &[u8]) -> Frame<'_> {
    Frame {
        id: bytes[0],
        instruction: bytes[1],
        params: &bytes[2..],
    }
}

#[test]
fn every_vector_has_a_typed_form_and_the_file_is_complete() {
    let vectors = load_vectors();
    assert_eq!(vectors.len(), 27);
    for vector in &vectors {
        typed(&vector.name);
    }
}

#[test]
fn instructions_encode_byte_exact() {
    for vector in load_vectors() {
        if vector.name == PYTHON_UNSTUFFED_WRITE {
            continue; // the Python SDK's bug; checked below
        }
        let packet = typed(&vector.name);
        let mut buf = [0u8; 64];
        let len = packet
            .encode(&mut buf)
            .unwrap_or_else(|e| panic!("{}: {e}", vector.name));
        assert_eq!(
            &buf[..len],
            vector.instruction.as_slice(),
            "{}",
            vector.name
        );
        assert_eq!(packet.encoded_len(), Ok(len), "{}", vector.name);
    }
}

#[test]
fn instructions_decode_to_their_typed_form() {
    for vector in load_vectors() {
        let frames = packets(&vector.instruction);
        assert_eq!(frames.len(), 1, "{}", vector.name);
        let decoded = InstructionPacket::decode(&as_frame(&frames[0]))
            .unwrap_or_else(|e| panic!("{}: {e}", vector.name));
        assert_eq!(decoded, typed(&vector.name), "{}", vector.name);
    }
}

#[test]
fn python_sdk_unstuffed_write_decodes_as_intended_and_we_send_the_stuffed_form() {
    let vectors = load_vectors();
    let find = |name: &str| {
        vectors
            .iter()
            .find(|v| v.name.starts_with(name))
            .expect("vector")
    };
    let buggy = find(PYTHON_UNSTUFFED_WRITE);
    let correct = find("STUFFED (spec-correct");
    assert_ne!(buggy.instruction, correct.instruction);
    let frames = packets(&buggy.instruction);
    let decoded = InstructionPacket::decode(&as_frame(&frames[0])).expect("decodes");
    assert_eq!(
        decoded.instruction,
        Instruction::Write {
            address: 20,
            data: &HOMING_OFFSET
        }
    );
    let mut buf = [0u8; 32];
    let len = decoded.encode(&mut buf).expect("encodes");
    assert_eq!(&buf[..len], correct.instruction.as_slice());
}

/// The data of each status packet of a vector, checked against what the SDK returned.
#[test]
fn statuses_decode_to_what_the_sdk_returned() {
    let vectors = load_vectors();
    let status_of = |name: &str| -> Vec<Vec<u8>> {
        packets(
            &vectors
                .iter()
                .find(|v| v.name == name)
                .expect("vector")
                .status,
        )
    };
    let data = |bytes: &Vec<u8>, id: u8, len: usize| -> Vec<u8> {
        let status = Status::decode(&as_frame(bytes)).expect("status");
        status.checked_data(id, len).expect("ok status").to_vec()
    };
    let i32_at =
        |bytes: &[u8], at: usize| i32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());

    let ping = status_of("ping id1");
    let reply = PingReply::from_status(&Status::decode(&as_frame(&ping[0])).unwrap(), 1).unwrap();
    assert_eq!(
        reply,
        PingReply {
            model_number: 1030,
            firmware_version: 0x26
        }
    );

    let position = status_of("read present position id1 (132,4)");
    assert_eq!(i32_at(&data(&position[0], 1, 4), 0), 166);

    let sync = status_of("sync read present velocity+position (128,8) ids 1,2");
    let one = data(&sync[0], 1, 8);
    let two = data(&sync[1], 2, 8);
    assert_eq!((i32_at(&one, 0), i32_at(&one, 4)), (25, 166));
    assert_eq!((i32_at(&two, 0), i32_at(&two, 4)), (-30, 2079));

    let bulk = status_of("bulk read id1 voltage(144,2), id2 temperature(146,1) (manual example)");
    assert_eq!(data(&bulk[0], 1, 2), [119, 0]);
    assert_eq!(data(&bulk[1], 2, 1), [36]);

    let stuffed = status_of("STUFFED read homing offset id1 (20,4) -> status is stuffed");
    assert_eq!(
        u32::from_le_bytes(data(&stuffed[0], 1, 4).try_into().unwrap()),
        4_294_836_223
    );

    let write = status_of("write goal position id1 = 512 (116,4)");
    assert_eq!(data(&write[0], 1, 0), Vec::<u8>::new());

    let pings = status_of("broadcast ping");
    let ids: Vec<u8> = pings
        .iter()
        .map(|p| Status::decode(&as_frame(p)).unwrap().id)
        .collect();
    assert_eq!(ids, [1, 2, 3, 4, 7]);
}

/// (ID, data) per block.
type IdData = Vec<(u8, Vec<u8>)>;

#[test]
fn fast_read_replies_split_into_checked_blocks() {
    let vectors = load_vectors();
    let cases: [(&str, IdData); 3] = [
        (
            "fast sync read present velocity+position (128,8) ids 1,2",
            vec![
                (1, vec![25, 0, 0, 0, 166, 0, 0, 0]),
                (2, vec![0xE2, 0xFF, 0xFF, 0xFF, 0x1F, 0x08, 0, 0]),
            ],
        ),
        (
            "fast sync read present position ids 3,7,4 (manual example)",
            vec![
                (3, vec![166, 0, 0, 0]),
                (7, vec![0x1F, 0x08, 0, 0]),
                (4, vec![0xFF, 0x03, 0, 0]),
            ],
        ),
        (
            "fast bulk read id3 pos(132,4), id7 pwm(124,2), id4 temp(146,1) (manual example)",
            vec![
                (3, vec![166, 0, 0, 0]),
                (7, 421u16.to_le_bytes().to_vec()),
                (4, vec![31]),
            ],
        ),
    ];
    for (name, expected) in cases {
        let vector = vectors.iter().find(|v| v.name == name).expect("vector");
        let request = typed(name);
        let frames = packets(&vector.status);
        assert_eq!(frames.len(), 1, "{name}: one combined packet");
        let frame = as_frame(&frames[0]);
        let targets = request.instruction.read_targets().expect("a read");
        let blocks: Vec<(u8, Vec<u8>)> = decode_reply(&frame, targets)
            .expect("layout matches the request")
            .map(|block| {
                let block = block.unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(block.error.to_byte(), 0);
                (block.id, block.data.to_vec())
            })
            .collect();
        assert_eq!(blocks, expected, "{name}");
    }
}

#[test]
fn fast_read_block_crc_corruption_is_caught() {
    let vectors = load_vectors();
    let name = "fast sync read present position ids 3,7,4 (manual example)";
    let vector = vectors.iter().find(|v| v.name == name).expect("vector");
    // Flip the first block's CRC and fix the packet CRC, so only the block check can catch it.
    let mut bytes = vector.status.clone();
    bytes[14] ^= 0x01;
    let len = bytes.len();
    let crc = upright_drivers::dynamixel::crc::crc16(&bytes[..len - 2]).to_le_bytes();
    bytes[len - 2..].copy_from_slice(&crc);
    let frames = packets(&bytes);
    let request = typed(name);
    let results: Vec<_> = decode_reply(
        &as_frame(&frames[0]),
        request.instruction.read_targets().unwrap(),
    )
    .unwrap()
    .collect();
    assert_eq!(results.len(), 1, "stops at the first bad block");
    assert!(matches!(
        results[0],
        Err(upright_drivers::dynamixel::Error::CrcMismatch {
            expected: 0x0884,
            actual: 0x0885
        })
    ));
}

/// The servos as they were when the vectors were captured (spec §7 and the vectors' data).
fn captured_bus() -> EmulatedBus {
    let mut bus = EmulatedBus::with_ids(&[1, 2, 3, 4, 7]);
    let set = |bus: &mut EmulatedBus, id, velocity, position, pwm| {
        let servo = bus.servo_mut(id).expect("servo");
        servo.set_present(PresentState {
            pwm,
            current: 0,
            velocity,
            position,
        });
    };
    set(&mut bus, 1, 25, 166, 0);
    set(&mut bus, 2, -30, 2079, 0);
    set(&mut bus, 3, 0, 166, 0);
    set(&mut bus, 4, 0, 1023, 0);
    set(&mut bus, 7, 0, 2079, 421);
    bus.servo_mut(1).unwrap().set_input_voltage(119);
    bus.servo_mut(2).unwrap().set_temperature(36);
    bus.servo_mut(4).unwrap().set_temperature(31);
    bus
}

/// Every vector in capture order, against one bus, so the state carries over as it did then
/// (torque on, then reboot and factory reset turn it off again before the EEPROM writes).
///
/// One vector needs a state change the capture did not have: Clear requires a stopped servo
/// (else Result Fail, which this emulator reports), but ID 1 had Present Velocity 25 (above
/// the Moving Threshold of 10) and the capture's emulator answered OK anyway. ID 1 is stopped
/// for that vector and set moving again afterwards.
#[test]
fn emulated_bus_answers_the_captured_status_bytes() {
    let mut bus = captured_bus();
    for vector in load_vectors() {
        let clearing = vector.name == "clear multi-turn id1";
        if clearing {
            bus.servo_mut(1).unwrap().set_present(PresentState {
                pwm: 0,
                current: 0,
                velocity: 0,
                position: 166,
            });
        }
        let replies = bus.receive(&vector.instruction);
        let answered: Vec<u8> = replies
            .iter()
            .flat_map(|reply| reply.bytes.clone())
            .collect();
        assert_eq!(answered, vector.status, "{}", vector.name);
        if clearing {
            bus.servo_mut(1).unwrap().set_present(PresentState {
                pwm: 0,
                current: 0,
                velocity: 25,
                position: 166,
            });
        }
    }
}

#[test]
fn clear_while_moving_is_a_result_fail() {
    let mut bus = captured_bus();
    let vectors = load_vectors();
    let clear = vectors
        .iter()
        .find(|v| v.name == "clear multi-turn id1")
        .unwrap();
    let replies = bus.receive(&clear.instruction);
    let frames = packets(&replies[0].bytes);
    let status = Status::decode(&as_frame(&frames[0])).unwrap();
    assert_eq!(
        status.error.error,
        Some(upright_drivers::dynamixel::StatusError::ResultFail)
    );
}

#[test]
fn vectors_decode_in_any_chunking() {
    let vectors = load_vectors();
    let stream: Vec<u8> = vectors.iter().flat_map(|v| v.instruction.clone()).collect();
    for chunk in [1, 2, 3, 7, 64, stream.len()] {
        let mut decoder = StreamDecoder::new();
        let mut seen = 0;
        for piece in stream.chunks(chunk) {
            decoder.feed_all(piece, |result| {
                assert!(result.is_ok(), "chunk {chunk}: {result:?}");
                seen += 1;
            });
        }
        assert_eq!(seen, vectors.len(), "chunk size {chunk}");
        assert_eq!(decoder.stats().dropped_bytes, 0);
    }
}
