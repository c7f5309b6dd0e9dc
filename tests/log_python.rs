//! upright's protobuf logs read by independent code: the official `mcap` reader with
//! `mcap-protobuf-support`'s decoder (PyPI; tests/log_python/run.sh installs them, scripts/test.sh
//! sets `UPRIGHT_LOG_PYTHON`), whose message classes `protobuf` builds from the
//! `FileDescriptorSet` in the file. Every field of every message must come back bit for bit:
//! against the records the test wrote (NaN payloads, -0.0, infinities and subnormals included),
//! and against upright's own reader on a real `upright run`.
//!
//! Without a Python that imports them the tests print why and pass without running, unless
//! `UPRIGHT_REQUIRE_PEERS` is set (as scripts/test.sh does), when they fail.

mod common_cli;

use common_cli::python_peer::PythonPeer;
use common_cli::{only_log, text, upright, Scratch};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use upright::log::reader::number;
use upright::log::{read_log, CycleRecord, FieldKind, LogContents, LogHandle, LogLayout, TOPICS};
use upright_core::TripReason;

/// The official MCAP reader and its protobuf decoder (tests/log_python/run.sh installs them).
const READER: PythonPeer = PythonPeer {
    env: "UPRIGHT_LOG_PYTHON",
    venv: "target/venv-log",
    imports: "mcap.reader, mcap_protobuf.decoder",
    setup: "tests/log_python/run.sh",
};

/// The Python that can decode, or a skip (a failure when peers are required).
fn decoder_ready(test: &str) -> Option<PathBuf> {
    READER.ready(test)
}

/// What the Python reader found in `path` (tests/log_python/decode_log.py's JSON).
fn decode_in_python(python: &Path, path: &Path) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/log_python/decode_log.py");
    let out = Command::new(python)
        .arg(script)
        .arg(path)
        .output()
        .expect("run the Python reader");
    assert!(
        out.status.success(),
        "Python reader: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the reader's JSON")
}

/// A deterministic stream of 64-bit words (xorshift64*).
struct Bits(u64);

impl Bits {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Any double: random bits, or one of the values an encoder gets wrong.
    fn double(&mut self) -> f64 {
        const SPECIAL: [u64; 9] = [
            0x0000_0000_0000_0000, // +0.0 (the protobuf default: left out of the message)
            0x8000_0000_0000_0000, // -0.0
            0x7FF0_0000_0000_0000, // +inf
            0xFFF0_0000_0000_0000, // -inf
            0x7FF8_0000_0000_0ABC, // a quiet NaN with a payload
            0xFFF8_0000_0000_0001, // a negative NaN
            0x0000_0000_0000_0001, // the smallest subnormal
            0x7FEF_FFFF_FFFF_FFFF, // the largest finite
            0x3F50_624D_D2F1_A9FC, // 0.001
        ];
        let pick = self.next();
        if pick % 4 == 0 {
            f64::from_bits(SPECIAL[(pick >> 8) as usize % SPECIAL.len()])
        } else {
            f64::from_bits(self.next())
        }
    }
}

fn layout() -> LogLayout {
    let names = |n: &[&str]| n.iter().map(|s| s.to_string()).collect();
    LogLayout {
        robot: "bits".into(),
        sensors: names(&["pitch", "rate", "yaw_rate"]),
        states: names(&["x", "pitch", "v", "pitch_rate"]),
        actuators: names(&["left", "right"]),
    }
}

fn records(n: u64) -> Vec<CycleRecord> {
    let mut bits = Bits(0x9E37_79B9_7F4A_7C15);
    (0..n)
        .map(|k| {
            let mut r = CycleRecord {
                cycle: k,
                t_ns: k * 1_000_000 + bits.next() % 1000,
                period_ns: bits.next() >> (bits.next() % 64),
                compute_ns: bits.next(),
                overrun: bits.next() % 2 == 0,
                enabled: bits.next() % 3 != 0,
                rejected: bits.next() as u32,
                readmitted: (bits.next() % 3) as u32,
                // The safety state changes a few times: armed, tilted, a stop, armed again.
                trip: match k * 4 / n {
                    1 => Some(TripReason::Tilt { angle: 0.7 }),
                    2 => Some(TripReason::EStop),
                    _ => None,
                },
                // A solve every cycle: `/solver` is read by both readers and compared.
                solver: Some(upright::log::SolverSample {
                    iterations: (bits.next() % 200) as u32,
                    primal_residual: bits.double(),
                    dual_residual: bits.double(),
                    fallback: bits.next() % 5 == 0,
                }),
                ..CycleRecord::default()
            };
            for v in r.sensors.iter_mut().chain(r.estimate.iter_mut()) {
                *v = bits.double();
            }
            for v in r.requested.iter_mut().chain(r.applied.iter_mut()) {
                *v = bits.double();
            }
            for f in r.fresh.iter_mut() {
                *f = bits.next() % 2 == 0;
            }
            r
        })
        .collect()
}

/// One field of a record as the Python reader gives it: doubles as their bits.
fn expected_field(r: &CycleRecord, l: &LogLayout, topic: &str, i: usize) -> Value {
    let (ns, na) = (l.sensors.len(), l.actuators.len());
    let t = r.t_ns as f64 * 1e-9;
    let d = |v: f64| Value::from(v.to_bits());
    let trip = r.trip.as_ref().map(|t| match t {
        TripReason::EStop => "estop".to_string(),
        TripReason::Tilt { angle } => format!("tilt={angle}"),
        other => panic!("no name for {other:?} here"),
    });
    if i == 0 {
        return d(t);
    }
    let i = i - 1;
    match topic {
        "/sensors" if i < ns => d(r.sensors[i]),
        "/sensors" => Value::Bool(r.fresh[i - ns]),
        "/estimate" => d(r.estimate[i]),
        "/command" if i < na => d(r.requested[i]),
        "/command" if i < 2 * na => d(r.applied[i - na]),
        "/command" => Value::Bool(r.enabled),
        "/timing" => [
            Value::from(r.cycle),
            Value::from(r.period_ns),
            Value::from(r.compute_ns),
            Value::Bool(r.overrun),
            Value::from(r.rejected),
            Value::from(r.readmitted),
        ][i]
            .clone(),
        "/safety" => [
            Value::from(r.cycle),
            Value::Bool(trip.is_some()),
            Value::from(trip.unwrap_or_default()),
        ][i]
            .clone(),
        other => panic!("unexpected topic {other}"),
    }
}

/// The protobuf type name the schema must give a field of `kind`.
fn type_name(kind: FieldKind) -> &'static str {
    match kind {
        FieldKind::Double => "double",
        FieldKind::UInt => "uint64",
        FieldKind::Bool => "bool",
        FieldKind::Text => "string",
    }
}

/// Every channel the Python reader found equals upright's reader's, field for field; doubles
/// bit for bit where upright's reader keeps the bits (a finite value), else by class.
fn assert_same_as_upright(python: &Value, upright: &LogContents) {
    for (topic, ch) in &upright.channels {
        let py = &python["channels"][topic];
        let names: Vec<&str> = py["fields"]
            .as_array()
            .expect("fields")
            .iter()
            .map(|f| f[0].as_str().expect("name"))
            .collect();
        assert_eq!(names, ch.fields, "{topic}: fields");
        let rows = py["rows"].as_array().expect("rows");
        assert_eq!(rows.len(), ch.messages.len(), "{topic}: messages");
        for (k, (row, message)) in rows.iter().zip(&ch.messages).enumerate() {
            let fields = py["fields"].as_array().expect("fields");
            for (field, got) in fields.iter().zip(row.as_array().expect("row")) {
                let name = field[0].as_str().unwrap();
                let ours = &message[name];
                if kind_is_double(&field[1]) {
                    let bits = got.as_u64().expect("double bits");
                    let py_v = f64::from_bits(bits);
                    let our_v = number(ours).expect("a number");
                    let same = bits == our_v.to_bits() || (py_v.is_nan() && our_v.is_nan());
                    assert!(same, "{topic}[{k}].{name}: {py_v:e} vs {our_v:e}");
                } else {
                    assert_eq!(got, ours, "{topic}[{k}].{name}");
                }
            }
        }
    }
}

fn kind_is_double(kind: &Value) -> bool {
    kind.as_str() == Some("double")
}

#[test]
fn the_official_reader_decodes_every_field_of_every_record_bit_for_bit() {
    let Some(python) = decoder_ready("log_python") else {
        return;
    };
    let (layout, records) = (layout(), records(3000));
    let dir = Scratch::new("logtest", "python-bits");
    let path = dir.join("python-bits.mcap");
    let mut log = LogHandle::start_with_capacity(&path, layout.clone(), "", "[]", 4000)
        .expect("start the log");
    for (k, r) in records.iter().enumerate() {
        assert!(log.push(*r));
        if k % 1000 == 999 {
            // A flush interval: the file gets several chunks.
            std::thread::sleep(upright::log::FLUSH_INTERVAL + std::time::Duration::from_millis(20));
        }
    }
    let summary = log.finish().expect("finish the log");
    assert_eq!((summary.records, summary.dropped), (3000, 0));
    let py = decode_in_python(&python, &path);
    let chunks = py["chunks"].as_array().expect("chunks");
    assert!(chunks.len() >= 3, "{chunks:?}");
    assert!(chunks.iter().all(|c| c == "zstd"), "{chunks:?}");
    for topic in TOPICS {
        let ch = &py["channels"][topic];
        assert_eq!(ch["message_encoding"], "protobuf", "{topic}");
        assert_eq!(ch["schema_encoding"], "protobuf", "{topic}");
        let name = format!("upright{}", topic.replace('/', "."));
        assert_eq!(ch["schema_name"], name.as_str(), "{topic}");
        assert_eq!(ch["full_name"], name.as_str(), "{topic}");
        let typed = layout.typed_fields(topic);
        let fields: Vec<(String, String)> = ch["fields"]
            .as_array()
            .expect("fields")
            .iter()
            .map(|f| (f[0].as_str().unwrap().into(), f[1].as_str().unwrap().into()))
            .collect();
        let want: Vec<(String, String)> = typed
            .iter()
            .map(|(n, k)| (n.clone(), type_name(*k).to_string()))
            .collect();
        assert_eq!(fields, want, "{topic}");
        // `/safety` has a message on the first record and on each change only.
        let cycles: Vec<&CycleRecord> = if topic == "/safety" {
            [0, 750, 1500, 2250].map(|k| &records[k]).to_vec()
        } else {
            records.iter().collect()
        };
        let rows = ch["rows"].as_array().expect("rows");
        assert_eq!(rows.len(), cycles.len(), "{topic}");
        let times = ch["log_times"].as_array().expect("log times");
        for (k, (row, r)) in rows.iter().zip(&cycles).enumerate() {
            assert_eq!(times[k], r.t_ns, "{topic}[{k}] log time");
            for (i, got) in row.as_array().expect("row").iter().enumerate() {
                let want = expected_field(r, &layout, topic, i);
                assert_eq!(got, &want, "{topic}[{k}].{}", typed[i].0);
            }
        }
    }
    assert_eq!(
        py["channels"]["/solver"]["rows"].as_array().map(Vec::len),
        Some(3000)
    );
    let stats = &py["channels"]["/log_stats"]["rows"][0];
    assert_eq!(stats[1], 3000);
    assert_eq!(stats[2], 0);
    assert_same_as_upright(&py, &read_log(&path).expect("upright reads it"));
}

#[test]
fn a_real_run_reads_the_same_in_python_and_in_upright() {
    let Some(python) = decoder_ready("log_python") else {
        return;
    };
    let dir = Scratch::new("logtest", "python-run");
    let out = upright()
        .args(["run", "--robot", "robots/bbot.toml", "--duration", "0.3"])
        .arg("--log")
        .arg(&dir)
        .output()
        .expect("run upright");
    assert!(out.status.success(), "upright run: {}", text(&out.stderr));
    let path = only_log(&dir);
    let py = decode_in_python(&python, &path);
    let ours = read_log(&path).expect("upright reads it");
    assert_eq!(ours.channels["/timing"].messages.len(), 300);
    for topic in TOPICS {
        assert_eq!(py["channels"][topic]["message_encoding"], "protobuf");
    }
    assert_same_as_upright(&py, &ours);
}
