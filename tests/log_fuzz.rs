//! Fuzz target for the MCAP reader (issue #18), run on stable through proptest with fixed case
//! counts: random bytes, random record streams (JSON and protobuf schemas, channels and
//! messages, valid, damaged and random), and a real log (written by upright's own writer, in
//! protobuf) with bytes flipped, cut short, or record lengths set past the end. Every input must
//! give contents or a typed error, never a panic; the work is linear in the input (lengths are
//! checked against the bytes there before anything is sliced, and nothing is sized by them).
//! The properties also pin the verdicts: in a finished log any flipped byte is an error, a cut
//! is never called corruption, and a length set past the end always is.

mod common_cli;
mod common_log;

use common_cli::Scratch;
use common_log::{top_level_records, with_length, write_log, MAGIC};
use proptest::prelude::*;
use std::path::Path;
use std::sync::OnceLock;
use upright::log::{parse_log, LogContents, LogReadError, MessageEncoding};

/// A real, finished log of 60 cycles in several chunks (written once per test run).
fn good_log() -> &'static [u8] {
    static LOG: OnceLock<Vec<u8>> = OnceLock::new();
    LOG.get_or_init(|| {
        let dir = Scratch::new("logtest", "fuzz");
        write_log(&dir.join("fuzz.mcap"), 60, 2)
    })
}

fn parse(bytes: &[u8]) -> Result<LogContents, LogReadError> {
    parse_log(Path::new("fuzz.mcap"), bytes)
}

/// Offsets of the records inside the log's chunks, walked by their length fields.
fn chunk_inner_records(bytes: &[u8]) -> Vec<usize> {
    let mut out = Vec::new();
    for (at, opcode, length) in top_level_records(bytes) {
        if opcode != 0x06 {
            continue;
        }
        let body = at + 9;
        let compression_len =
            u32::from_le_bytes(bytes[body + 28..body + 32].try_into().unwrap()) as usize;
        let mut inner = body + 32 + compression_len + 8;
        let end = body + length as usize;
        while inner < end {
            out.push(inner);
            let len = u64::from_le_bytes(bytes[inner + 1..inner + 9].try_into().unwrap());
            inner += 9 + len as usize;
        }
    }
    out
}

/// A record: opcode, u64 length, body. `length` `None` is the body's length.
fn frame(opcode: u8, length: Option<u64>, body: &[u8]) -> Vec<u8> {
    let mut r = vec![opcode];
    r.extend_from_slice(&length.unwrap_or(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

/// A u32-length-prefixed string.
fn string(text: &str) -> Vec<u8> {
    let mut out = (text.len() as u32).to_le_bytes().to_vec();
    out.extend_from_slice(text.as_bytes());
    out
}

/// A length that fits the body, nearly fits, or is absurd.
fn length() -> impl Strategy<Value = Option<u64>> {
    prop_oneof![
        24 => Just(None),
        1 => any::<u64>().prop_map(Some),
        1 => (0u64..64).prop_map(Some),
    ]
}

/// A schema, channel or message body as upright writes them (ids drawn from a few, so they
/// refer to each other), or random bytes.
fn content() -> impl Strategy<Value = (u8, Vec<u8>)> {
    let id = 0u16..3;
    let json = prop_oneof![
        4 => Just(r#"{"t":1.5,"cycle":3}"#.to_string()),
        4 => Just(r#"{"type":"object","properties":{"t":{"type":"number"}}}"#.to_string()),
        1 => "[ -~]{0,24}",
    ];
    prop_oneof![
        3 => (id.clone(), json.clone()).prop_map(|(id, data)| {
            let mut b = id.to_le_bytes().to_vec();
            b.extend(string("upright.timing"));
            b.extend(string("jsonschema"));
            b.extend(string(&data));
            (0x03, b)
        }),
        3 => (id.clone(), id.clone(), "/[a-z]{1,6}").prop_map(|(id, schema, topic)| {
            let mut b = id.to_le_bytes().to_vec();
            b.extend_from_slice(&schema.to_le_bytes());
            b.extend(string(&topic));
            b.extend(string("json"));
            b.extend_from_slice(&0u32.to_le_bytes());
            (0x04, b)
        }),
        6 => (id.clone(), json).prop_map(|(channel, data)| {
            let mut b = channel.to_le_bytes().to_vec();
            b.extend_from_slice(&[0u8; 20]);
            b.extend_from_slice(data.as_bytes());
            (0x05, b)
        }),
        2 => (id.clone(), protobuf_schema()).prop_map(|(id, data)| {
            let mut b = id.to_le_bytes().to_vec();
            b.extend(string("upright.timing"));
            b.extend(string("protobuf"));
            b.extend_from_slice(&(data.len() as u32).to_le_bytes());
            b.extend_from_slice(&data);
            (0x03, b)
        }),
        2 => (id.clone(), id.clone(), "/[a-z]{1,6}").prop_map(|(id, schema, topic)| {
            let mut b = id.to_le_bytes().to_vec();
            b.extend_from_slice(&schema.to_le_bytes());
            b.extend(string(&topic));
            b.extend(string("protobuf"));
            b.extend_from_slice(&0u32.to_le_bytes());
            (0x04, b)
        }),
        4 => (id, protobuf_message()).prop_map(|(channel, data)| {
            let mut b = channel.to_le_bytes().to_vec();
            b.extend_from_slice(&[0u8; 20]);
            b.extend_from_slice(&data);
            (0x05, b)
        }),
        1 => (0u8..20, proptest::collection::vec(any::<u8>(), 0..64)),
    ]
}

/// `/timing`'s protobuf schema as upright writes it (a `FileDescriptorSet`), cut short, with a
/// byte changed, or random bytes.
fn protobuf_schema() -> impl Strategy<Value = Vec<u8>> {
    let good = MessageEncoding::Protobuf
        .schema(&common_log::layout(), "/timing")
        .2;
    let (cut, flip) = (good.clone(), good.clone());
    prop_oneof![
        4 => Just(good),
        1 => any::<prop::sample::Index>().prop_map(move |at| cut[..at.index(cut.len())].to_vec()),
        1 => (any::<prop::sample::Index>(), 1u8..=255).prop_map(move |(at, mask)| {
            let mut b = flip.clone();
            let i = at.index(b.len());
            b[i] ^= mask;
            b
        }),
        1 => proptest::collection::vec(any::<u8>(), 0..48),
    ]
}

/// A `/timing` protobuf message (`t` 1.5 and `cycle` 5), cut short, or random bytes.
fn protobuf_message() -> impl Strategy<Value = Vec<u8>> {
    let good = vec![0x09, 0, 0, 0, 0, 0, 0, 0xF8, 0x3F, 0x10, 0x05];
    let cut = good.clone();
    prop_oneof![
        3 => Just(good),
        1 => (0usize..11).prop_map(move |n| cut[..n].to_vec()),
        2 => proptest::collection::vec(any::<u8>(), 0..24),
    ]
}

/// A chunk of `inner` records (uncompressed, CRC not stored), or one content record.
fn top_level_record() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        1 => (content(), length()).prop_map(|((opcode, body), length)| frame(opcode, length, &body)),
        2 => (proptest::collection::vec((content(), length()), 0..8), length()).prop_map(
            |(inner, length)| {
                let records: Vec<u8> = inner
                    .iter()
                    .flat_map(|((opcode, body), l)| frame(*opcode, *l, body))
                    .collect();
                let mut body = vec![0u8; 16];
                body.extend_from_slice(&(records.len() as u64).to_le_bytes());
                body.extend_from_slice(&0u32.to_le_bytes());
                body.extend(string(""));
                body.extend_from_slice(&(records.len() as u64).to_le_bytes());
                body.extend_from_slice(&records);
                frame(0x06, length, &body)
            }
        ),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes_give_contents_or_an_error(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = parse(&bytes);
        let mut with_magic = MAGIC.to_vec();
        with_magic.extend_from_slice(&bytes);
        let _ = parse(&with_magic);
        with_magic.extend_from_slice(MAGIC);
        let _ = parse(&with_magic);
    }

    #[test]
    fn random_record_streams_give_contents_or_an_error(
        records in proptest::collection::vec(top_level_record(), 0..12),
        data_end in any::<bool>(),
        finished in any::<bool>(),
    ) {
        let mut bytes = MAGIC.to_vec();
        let mut header = string("upright");
        header.extend(string(""));
        bytes.extend(frame(0x01, None, &header));
        for r in &records {
            bytes.extend_from_slice(r);
        }
        if data_end {
            bytes.extend(frame(0x0F, None, &[0; 4]));
        }
        if finished {
            let footer_at = bytes.len();
            let mut footer = vec![0u8; 20];
            footer[..8].copy_from_slice(&(footer_at as u64).to_le_bytes());
            bytes.extend(frame(0x02, None, &footer));
            bytes.extend_from_slice(MAGIC);
        }
        let _ = parse(&bytes);
    }

    #[test]
    fn a_flipped_byte_in_a_finished_log_is_always_an_error(at in any::<prop::sample::Index>(), mask in 1u8..=255) {
        let good = good_log();
        // The trailing magic is the one place a flip leaves the data intact (see below).
        let at = at.index(good.len() - MAGIC.len());
        let mut bad = good.to_vec();
        bad[at] ^= mask;
        let result = parse(&bad);
        prop_assert!(result.is_err(), "flip {mask:#04x} at byte {at} was read: {:?}", result.map(|c| c.truncated));
    }

    #[test]
    fn a_log_cut_anywhere_is_truncated_or_empty_never_corrupt(at in any::<prop::sample::Index>()) {
        let good = good_log();
        let cut = at.index(good.len());
        match parse(&good[..cut]) {
            Ok(contents) => prop_assert!(contents.truncated.is_some(), "cut at {cut}"),
            Err(LogReadError::Empty { .. }) => {}
            Err(e) => prop_assert!(false, "cut at {cut}: {e}"),
        }
    }

    #[test]
    fn a_record_length_past_the_end_is_corruption(
        pick in any::<prop::sample::Index>(),
        inner in any::<bool>(),
        excess in prop_oneof![1u64..1024, Just(u64::MAX), any::<u64>()],
    ) {
        let good = good_log();
        let offsets: Vec<usize> = if inner {
            chunk_inner_records(good)
        } else {
            top_level_records(good).into_iter().map(|(at, _, _)| at).collect()
        };
        let at = offsets[pick.index(offsets.len())];
        let remaining = (good.len() - at - 9) as u64;
        let bad = with_length(good, at, remaining.saturating_add(excess));
        let result = parse(&bad);
        prop_assert!(matches!(result, Err(LogReadError::Corrupt { .. })), "record at {at}: {:?}", result.map(|c| c.truncated));
    }

    #[test]
    fn several_corruptions_and_a_cut_give_contents_or_an_error(
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        huge in proptest::collection::vec((any::<prop::sample::Index>(), any::<u64>()), 0..3),
        cut in any::<prop::sample::Index>(),
    ) {
        let good = good_log();
        let records = top_level_records(good);
        let mut bad = good.to_vec();
        for (at, length) in huge {
            let (offset, _, _) = records[at.index(records.len())];
            bad = with_length(&bad, offset, length);
        }
        for (at, mask) in flips {
            let i = at.index(bad.len());
            bad[i] ^= mask;
        }
        let keep = cut.index(bad.len() + 1);
        let _ = parse(&bad[..keep]);
    }
}

#[test]
fn a_flip_of_the_trailing_magic_reads_every_cycle_as_a_log_without_its_footer() {
    let good = good_log();
    let mut bad = good.to_vec();
    let last = bad.len() - 1;
    bad[last] ^= 0x01;
    let contents = parse(&bad).expect("the data section is intact");
    assert!(contents.truncated.is_some());
    assert_eq!(contents.channels["/timing"].messages.len(), 60);
    let full = parse(good).expect("the log reads");
    assert_eq!(full.truncated, None);
    assert_eq!(full.channels["/timing"].messages.len(), 60);
}
