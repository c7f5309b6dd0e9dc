//! Damaged MCAP logs (issue #18, item 1): a corrupted, empty or magic-only file is a clear error
//! naming the file and the byte offset (exit 1 from `upright log` and `upright sysid`), never a
//! panic; a file cut short stays readable and is told apart from a corrupted one; messages
//! missing from a log are reported by `upright log info`.

mod common_cli;
mod common_log;

use common_cli::{text, Scratch};
use common_log::{layout, record, top_level_records, with_length, write_log, MAGIC};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Output;
use upright::log::{read_log, Damage, LogHandle, LogReadError, LogWarning};

fn upright(args: &[&std::ffi::OsStr]) -> Output {
    common_cli::upright()
        .args(args)
        .output()
        .expect("run the upright binary")
}

/// A fresh folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("logtest", name)
}

/// `upright log info F`, `upright log export F --csv D` and `upright sysid F ...` on `file`.
fn every_reader(file: &Path) -> [(&'static str, Output); 3] {
    let csv = file.with_file_name(format!(
        "{}-csv",
        file.file_name().unwrap().to_string_lossy()
    ));
    let outputs = [
        (
            "log info",
            upright(&["log".as_ref(), "info".as_ref(), file.as_os_str()]),
        ),
        (
            "log export",
            upright(&[
                "log".as_ref(),
                "export".as_ref(),
                file.as_os_str(),
                "--csv".as_ref(),
                csv.as_os_str(),
            ]),
        ),
        (
            "sysid",
            upright(&[
                "sysid".as_ref(),
                file.as_os_str(),
                "--input".as_ref(),
                "command.applied_left".as_ref(),
                "--output".as_ref(),
                "sensors.pitch".as_ref(),
            ]),
        ),
    ];
    std::fs::remove_dir_all(&csv).ok();
    outputs
}

/// Every reader exits 1 without panicking, saying on stderr the file and each of `expected`.
fn assert_refused(file: &Path, expected: &[&str]) {
    for (what, out) in every_reader(file) {
        let stderr = text(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(1),
            "{what} {}: {stderr}{}",
            file.display(),
            text(&out.stdout)
        );
        assert!(!stderr.contains("panicked"), "{what}: {stderr}");
        assert!(
            stderr.contains(&file.display().to_string()),
            "{what} must name the file: {stderr}"
        );
        for e in expected {
            assert!(stderr.contains(e), "{what}: expected `{e}` in: {stderr}");
        }
    }
}

#[test]
fn a_huge_record_length_is_a_corrupt_log_naming_the_offset_not_a_panic() {
    let dir = scratch("huge");
    let good = write_log(&dir.join("huge-src.mcap"), 300, 0);
    // The header record is at byte 8; its length field is bytes 9..17.
    let path = dir.join("huge.mcap");
    std::fs::write(&path, with_length(&good, 8, u64::MAX)).unwrap();
    assert_refused(&path, &["corrupt", "byte 8", "18446744073709551615"]);
    match read_log(&path) {
        Err(LogReadError::Corrupt {
            offset: 8,
            damage:
                Damage::LengthPastEnd {
                    opcode: 0x01,
                    length: u64::MAX,
                    ..
                },
            ..
        }) => {}
        other => panic!("expected a corrupt header length at byte 8, got {other:?}"),
    }
    // The same in the last record of the data section (the data end record).
    let (at, opcode, _) = *top_level_records(&good)
        .iter()
        .find(|(_, op, _)| *op == 0x0f)
        .expect("a data end record");
    assert_eq!(opcode, 0x0f);
    std::fs::write(&path, with_length(&good, at, u64::MAX / 2)).unwrap();
    assert_refused(&path, &["corrupt", &format!("byte {at}")]);
}

#[test]
fn an_empty_or_magic_only_file_is_an_error_not_an_empty_log() {
    let dir = scratch("empty");
    let path = dir.join("empty.mcap");
    for bytes in [&b""[..], &MAGIC[..3], &MAGIC[..]] {
        std::fs::write(&path, bytes).unwrap();
        assert_refused(&path, &["empty log", &format!("{} bytes", bytes.len())]);
        assert!(
            matches!(read_log(&path), Err(LogReadError::Empty { size, .. }) if size == bytes.len() as u64)
        );
    }
}

#[test]
fn a_flipped_byte_in_a_finished_log_is_corruption_not_truncation() {
    let dir = scratch("flip");
    let good = write_log(&dir.join("flip-src.mcap"), 300, 0);
    let path = dir.join("flip.mcap");
    for at in [good.len() / 2, good.len() / 3, 20, good.len() - 20] {
        let mut bad = good.clone();
        bad[at] ^= 0x10;
        std::fs::write(&path, &bad).unwrap();
        assert_refused(&path, &["corrupt"]);
        assert!(
            matches!(read_log(&path), Err(LogReadError::Corrupt { .. })),
            "flip at {at}"
        );
        let out = upright(&["log".as_ref(), "info".as_ref(), path.as_os_str()]);
        assert!(
            !text(&out.stderr).contains("did not finish"),
            "flip at {at}: {}",
            text(&out.stderr)
        );
    }
}

#[test]
fn a_file_cut_short_is_truncated_and_readable_not_corrupt() {
    let dir = scratch("cut");
    let good = write_log(&dir.join("cut-src.mcap"), 3000, 3);
    let path = dir.join("cut.mcap");
    std::fs::write(&path, &good[..good.len() * 3 / 4]).unwrap();
    let out = upright(&["log".as_ref(), "info".as_ref(), path.as_os_str()]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        stdout.contains("truncated") && stdout.contains("did not finish"),
        "{stdout}"
    );
    assert!(!stdout.contains("corrupt"), "{stdout}");
    let log = read_log(&path).expect("a cut file reads");
    assert!(log.truncated.is_some());
    let n = log.channels["/timing"].messages.len();
    assert!(n > 0 && n < 3000, "{n} of 3000 cycles before the cut");
}

/// A finished log whose summary says 2000 cycles were logged, with five `/timing` messages
/// missing: structurally valid (every CRC checks), so only the counts tell.
fn log_missing_five_timing_messages(path: &Path) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("upright")
        .compression(None)
        .create(file)
        .unwrap();
    let schema =
        br#"{"type":"object","properties":{"t":{"type":"number"},"cycle":{"type":"number"}}}"#;
    let id = w
        .add_schema("upright.timing", "jsonschema", schema)
        .unwrap();
    let channel = w
        .add_channel(id, "/timing", "json", &BTreeMap::new())
        .unwrap();
    for k in (0..2000u64).filter(|k| k % 400 != 7) {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: k as u32,
            log_time: k * 1_000_000,
            publish_time: k * 1_000_000,
        };
        let data = format!("{{\"t\":{},\"cycle\":{k}}}", k as f64 * 1e-3);
        w.write_to_known_channel(&header, data.as_bytes()).unwrap();
    }
    let summary =
        [("records", "2000"), ("dropped", "0")].map(|(k, v)| (k.to_string(), v.to_string()));
    w.write_metadata(&mcap::records::Metadata {
        name: "upright.summary".into(),
        metadata: summary.into_iter().collect(),
    })
    .unwrap();
    w.finish().unwrap();
}

#[test]
fn messages_missing_from_a_log_are_reported_by_log_info() {
    let dir = scratch("missing");
    let path = dir.join("missing.mcap");
    log_missing_five_timing_messages(&path);
    let out = upright(&["log".as_ref(), "info".as_ref(), path.as_os_str()]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        stdout.contains("warning")
            && stdout.contains("/timing")
            && stdout.contains("1995")
            && stdout.contains("2000")
            && stdout.contains("5 missing"),
        "{stdout}"
    );
}

#[test]
fn cycles_a_full_queue_dropped_are_reported_by_log_info_and_the_run_summary() {
    let dir = scratch("drops");
    let path = dir.join("drops.mcap");
    let mut log = LogHandle::start_with_capacity(&path, layout(), "", "[]", 4).unwrap();
    for k in 0..20_000 {
        log.push(record(k));
    }
    let summary = log.finish().unwrap();
    assert!(
        summary.dropped > 0,
        "a 4-record queue fed 20,000 records at once drops some"
    );
    let warning = summary.warning().expect("the run summary's warning");
    assert_eq!(
        warning,
        LogWarning::QueueDrops {
            dropped: summary.dropped,
            cycles: 20_000
        }
    );
    let out = upright(&["log".as_ref(), "info".as_ref(), path.as_os_str()]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        stdout.contains(&format!("warning: {warning}"))
            && stdout.contains("of 20000 cycles were not logged: the log queue was full"),
        "{stdout}"
    );
    // The messages match the writer's count: only the queue's drops are reported.
    assert_eq!(stdout.matches("warning").count(), 1, "{stdout}");
}

/// A finished, uncompressed log (every CRC right) with one `/timing` channel in protobuf whose
/// schema is `schema` and whose one message is `message`.
fn protobuf_log(path: &Path, schema: &[u8], message: &[u8]) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("upright")
        .compression(None)
        .create(file)
        .unwrap();
    let id = w.add_schema("upright.timing", "protobuf", schema).unwrap();
    let channel = w
        .add_channel(id, "/timing", "protobuf", &BTreeMap::new())
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 1,
        log_time: 0,
        publish_time: 0,
    };
    w.write_to_known_channel(&header, message).unwrap();
    w.finish().unwrap();
}

#[test]
fn a_protobuf_message_or_schema_that_does_not_decode_is_a_typed_error_naming_it() {
    let dir = scratch("protobuf");
    use upright::log::MessageEncoding;
    let (_, encoding, schema) = MessageEncoding::Protobuf.schema(&layout(), "/timing");
    assert_eq!(encoding, "protobuf");
    // `t` = 1.5 (field 1, fixed64), `cycle` = 5 (field 2, varint).
    let good = [0x09, 0, 0, 0, 0, 0, 0, 0xF8, 0x3F, 0x10, 0x05];
    let path = dir.join("protobuf.mcap");
    protobuf_log(&path, &schema, &good);
    let log = read_log(&path).expect("a good message reads");
    let timing = &log.channels["/timing"];
    assert_eq!(timing.column("t").unwrap(), [1.5]);
    assert_eq!(timing.messages[0]["cycle"], 5);
    assert_eq!(timing.messages[0]["overrun"], false, "absent: its default");
    // `cycle` as a double, the message cut inside `t`, and a schema that is not a descriptor.
    let mut wrong_type = good[..9].to_vec();
    wrong_type.extend([0x11, 0, 0, 0, 0, 0, 0, 0, 0]);
    let cases: [(&[u8], &[u8], &[&str]); 3] = [
        (
            &schema,
            &wrong_type,
            &["a message on `/timing`", "field `cycle`"],
        ),
        (
            &schema,
            &good[..5],
            &["a message on `/timing`", "ends inside a field"],
        ),
        (
            &[0x0A, 0x20, 0x01],
            &good,
            &["schema `upright.timing`", "FileDescriptorSet"],
        ),
    ];
    for (schema, message, expected) in cases {
        protobuf_log(&path, schema, message);
        match read_log(&path) {
            Err(LogReadError::Corrupt {
                damage: Damage::BadProtobuf { what, .. },
                ..
            }) => assert!(what.contains(expected[0]), "{what}"),
            other => panic!("expected a protobuf error for {expected:?}, got {other:?}"),
        }
        let mut all = vec!["corrupt", "at byte", "protobuf"];
        all.extend_from_slice(expected);
        assert_refused(&path, &all);
    }
}
