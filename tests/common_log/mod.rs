//! Real logs for the MCAP reader's tests, written by upright's own writer (`LogHandle`), and the
//! byte surgery the tests do on them.

#![allow(dead_code)] // each test file uses part of this

use std::path::Path;
use upright::log::{CycleRecord, LogHandle, LogLayout};

/// The MCAP magic, at both ends of a finished file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// One sensor, one state, one actuator: what `upright sysid` needs (`command.applied_left`,
/// `sensors.pitch`).
pub fn layout() -> LogLayout {
    LogLayout {
        robot: "test".into(),
        sensors: vec!["pitch".into()],
        states: vec!["pitch".into()],
        actuators: vec!["left".into()],
    }
}

/// Cycle `k` of a run at 1 kHz with a varying command, so identification has something to fit.
pub fn record(k: u64) -> CycleRecord {
    let mut r = CycleRecord {
        cycle: k,
        t_ns: k * 1_000_000,
        enabled: true,
        period_ns: 1_000_000,
        ..CycleRecord::default()
    };
    let u = ((k * 7919) % 13) as f64 - 6.0;
    r.requested[0] = u;
    r.applied[0] = u;
    r.sensors[0] = 0.01 * k as f64;
    r.fresh[0] = true;
    r.estimate[0] = 0.01 * k as f64;
    r
}

/// Writes a finished log of `cycles` cycles at `path`; `pauses` times along the way the writer
/// is given a flush interval, so the file holds several chunks (as a running loop's log does).
/// The queue holds every record: nothing is dropped. Returns the file's bytes (the file is
/// removed).
pub fn write_log(path: &Path, cycles: u64, pauses: u64) -> Vec<u8> {
    let capacity = usize::try_from(cycles).unwrap_or(usize::MAX) + 1;
    let mut log =
        LogHandle::start_with_capacity(path, layout(), "name = \"test\"\n", "[]", capacity)
            .expect("start the log");
    let every = cycles / (pauses + 1) + 1;
    for k in 0..cycles {
        assert!(log.push(record(k)));
        if pauses > 0 && k % every == every - 1 {
            std::thread::sleep(upright::log::FLUSH_INTERVAL + std::time::Duration::from_millis(20));
        }
    }
    let summary = log.finish().expect("finish the log");
    assert_eq!((summary.records, summary.dropped), (cycles, 0));
    let bytes = std::fs::read(path).expect("read the log back");
    std::fs::remove_file(path).ok();
    bytes
}

/// Offsets of the records of the file's data section, walked by their length fields (the file
/// must be intact): `(offset, opcode, length)`.
pub fn top_level_records(bytes: &[u8]) -> Vec<(usize, u8, u64)> {
    let mut out = Vec::new();
    let mut at = MAGIC.len();
    while at + 9 <= bytes.len() - MAGIC.len() {
        let opcode = bytes[at];
        let length = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap());
        out.push((at, opcode, length));
        at += 9 + usize::try_from(length).unwrap();
    }
    out
}

/// `bytes` with the length field of the record at `offset` set to `length`.
pub fn with_length(bytes: &[u8], offset: usize, length: u64) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[offset + 1..offset + 9].copy_from_slice(&length.to_le_bytes());
    b
}
