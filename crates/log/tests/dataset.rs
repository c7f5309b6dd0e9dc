//! A log's `channel.field` columns as a data set: channels aligned on the first column's time,
//! and a bad column named with what the log has instead.

use serde_json::{json, Map, Value};
use std::path::Path;
use upright_log::reader::ChannelData;
use upright_log::{log_dataset, LogContents};

fn channel(fields: &[&str], rows: &[Vec<f64>]) -> ChannelData {
    ChannelData {
        fields: fields.iter().map(|f| f.to_string()).collect(),
        messages: rows
            .iter()
            .map(|r| {
                fields
                    .iter()
                    .zip(r)
                    .map(|(f, v)| (f.to_string(), json!(v)))
                    .collect::<Map<String, Value>>()
            })
            .collect(),
    }
}

fn log() -> LogContents {
    let mut log = LogContents::default();
    // Commands at 0, 0.1, ..., 0.9; sensors at 0.05, 0.15, ... (offset by half a step).
    let command: Vec<Vec<f64>> = (0..10).map(|k| vec![0.1 * k as f64, k as f64]).collect();
    let sensors: Vec<Vec<f64>> = (0..10)
        .map(|k| vec![0.1 * k as f64 + 0.05, 2.0 * (0.1 * k as f64 + 0.05)])
        .collect();
    log.channels
        .insert("/command".into(), channel(&["t", "applied_left"], &command));
    log.channels
        .insert("/sensors".into(), channel(&["t", "pitch"], &sensors));
    log
}

#[test]
fn channels_are_aligned_on_the_input_time() {
    let path = Path::new("run.mcap");
    let ds = log_dataset(
        path,
        &log(),
        &["command.applied_left", "sensors.pitch"],
        None,
    )
    .unwrap();
    // The overlap [0.05, 0.95] keeps commands 0.1 ..= 0.9; pitch = 2 t interpolates exactly.
    assert_eq!(ds.len(), 9);
    let u = ds.column("command.applied_left").unwrap();
    let y = ds.column("sensors.pitch").unwrap();
    assert_eq!(u[0], 1.0);
    for (k, v) in y.iter().enumerate() {
        assert!((v - 0.2 * (k + 1) as f64).abs() < 1e-12, "{k}: {v}");
    }
}

#[test]
fn bad_columns_say_what_the_log_has() {
    let path = Path::new("run.mcap");
    let err = |c: &str| {
        log_dataset(path, &log(), &[c], None)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default()
    };
    let e = err("sensors.roll");
    assert!(
        e.contains("run.mcap") && e.contains("no field `roll`") && e.contains("pitch"),
        "{e}"
    );
    let e = err("imu.gyro");
    assert!(
        e.contains("no channel `imu`") && e.contains("command (t, applied_left)"),
        "{e}"
    );
    assert!(err("pitch").contains("not channel.field"));
    let mut broken = log();
    if let Some(ch) = broken.channels.get_mut("/sensors") {
        ch.messages[3].insert("pitch".into(), Value::Null);
    }
    let e = log_dataset(path, &broken, &["sensors.pitch"], None)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("message 4 of 10"), "{e}");
}
