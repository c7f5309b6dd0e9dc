//! MCAP logs: every record comes back, drops are counted, a crash-truncated file still reads.

use std::path::PathBuf;
use upright_core::TripReason;
use upright_log::{read_log, CycleRecord, LogHandle, LogLayout};

fn layout() -> LogLayout {
    LogLayout {
        robot: "test".into(),
        sensors: vec!["pitch".into(), "pitch_rate".into()],
        states: vec!["x".into(), "v".into(), "pitch".into()],
        actuators: vec!["left".into(), "right".into()],
    }
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("upright-log-{}-{name}", std::process::id()))
}

fn record(k: u64) -> CycleRecord {
    let mut r = CycleRecord {
        cycle: k,
        t_ns: k * 1_000_000,
        enabled: true,
        ..Default::default()
    };
    r.sensors[0] = k as f64 * 0.001;
    r.fresh[0] = true;
    r.estimate[2] = -(k as f64);
    r.applied[1] = 2.0 * k as f64;
    r.requested[1] = 3.0 * k as f64;
    r.period_ns = 1_000_000;
    if k >= 500 {
        r.trip = Some(TripReason::Tilt { angle: 0.9 });
        r.enabled = false;
    }
    r
}

#[test]
fn every_record_reads_back_with_names_and_metadata() {
    let path = temp("full.mcap");
    let mut log = LogHandle::start(
        &path,
        layout(),
        "name = \"test\"\n",
        "{\"deadband\": false}",
    )
    .unwrap();
    for k in 0..1000 {
        assert!(log.push(record(k)));
        if k % 100 == 0 {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
    let summary = log.finish().unwrap();
    assert_eq!((summary.records, summary.dropped), (1000, 0));
    let contents = read_log(&path).unwrap();
    assert!(contents.truncated.is_none());
    let sensors = &contents.channels["/sensors"];
    assert_eq!(sensors.messages.len(), 1000);
    assert_eq!(
        sensors.fields[..3],
        ["t".to_string(), "pitch".into(), "pitch_rate".into()]
    );
    let pitch = sensors.column("pitch").unwrap();
    assert_eq!(pitch[250], 0.25);
    assert_eq!(
        contents.channels["/command"]
            .column("applied_right")
            .unwrap()[7],
        14.0
    );
    assert_eq!(
        contents.channels["/estimate"].column("pitch").unwrap()[999],
        -999.0
    );
    // Safety events only on change: armed at cycle 0, tripped at cycle 500.
    let safety = &contents.channels["/safety"];
    assert_eq!(safety.messages.len(), 2);
    assert_eq!(safety.column("cycle").unwrap(), vec![0.0, 500.0]);
    assert_eq!(
        contents.metadata["upright.config"]["robot.toml"],
        "name = \"test\"\n"
    );
    assert_eq!(contents.metadata["upright.summary"]["records"], "1000");
    assert_eq!(
        contents.channels["/log_stats"].column("dropped").unwrap(),
        vec![0.0]
    );
    std::fs::remove_file(&path).ok();
}

#[test]
fn a_full_queue_drops_and_counts_never_blocks() {
    let path = temp("drops.mcap");
    let mut log = LogHandle::start_with_capacity(&path, layout(), "", "{}", 4).unwrap();
    let mut accepted = 0u64;
    for k in 0..20_000 {
        if log.push(record(k)) {
            accepted += 1;
        }
    }
    let dropped = log.dropped();
    let summary = log.finish().unwrap();
    assert_eq!(summary.records, accepted);
    assert_eq!(summary.dropped, dropped);
    assert_eq!(accepted + dropped, 20_000);
    assert!(
        dropped > 0,
        "a 4-record queue fed 20,000 records at once must drop some"
    );
    let contents = read_log(&path).unwrap();
    assert_eq!(contents.channels["/timing"].messages.len() as u64, accepted);
    assert_eq!(
        contents.metadata["upright.summary"]["dropped"],
        dropped.to_string()
    );
    std::fs::remove_file(&path).ok();
}

#[test]
fn a_file_cut_short_reads_up_to_its_last_complete_chunk() {
    let path = temp("cut.mcap");
    let mut log = LogHandle::start(&path, layout(), "", "{}").unwrap();
    for k in 0..3000 {
        log.push(record(k));
        if k % 500 == 0 {
            // Give the writer time to pass a flush interval, as a running loop would.
            std::thread::sleep(std::time::Duration::from_millis(120));
        }
    }
    log.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // Drop the footer, the summary and part of the data, as `kill -9` would.
    let cut = temp("cut-short.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let contents = read_log(&cut).unwrap();
    assert!(
        contents.truncated.is_some(),
        "a cut file must say it is truncated"
    );
    let n = contents.channels["/sensors"].messages.len();
    assert!(n > 500 && n < 3000, "recovered {n} messages");
    // What was recovered is a prefix, in order.
    let cycles = contents.channels["/timing"].column("cycle").unwrap();
    assert!(cycles.iter().enumerate().all(|(i, c)| *c == i as f64));
    std::fs::remove_file(&path).ok();
    std::fs::remove_file(&cut).ok();
}

#[test]
fn not_an_mcap_file_is_an_error() {
    let path = temp("garbage.mcap");
    std::fs::write(&path, b"this is not mcap").unwrap();
    assert!(read_log(&path).is_err());
    std::fs::remove_file(&path).ok();
}
