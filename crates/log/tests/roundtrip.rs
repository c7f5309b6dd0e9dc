//! MCAP logs: every record comes back, drops are counted, a crash-truncated file still reads.

use std::path::PathBuf;
use upright_core::TripReason;
use upright_log::{
    read_log, CycleRecord, LogHandle, LogLayout, MessageEncoding, MAX_ACTUATORS, MAX_CHANNELS,
};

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

/// A deterministic stream of 64-bit words (xorshift64*).
struct Bits(u64);

impl Bits {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Random bits, a quarter of the time one of the doubles an encoder gets wrong.
    fn double(&mut self) -> f64 {
        const SPECIAL: [f64; 8] = [
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE / 4.0, // subnormal
            f64::MAX,
            0.1,
        ];
        let pick = self.next();
        if pick % 4 == 0 {
            SPECIAL[(pick >> 8) as usize % SPECIAL.len()]
        } else {
            f64::from_bits(self.next())
        }
    }
}

fn random_records(n: u64, seed: u64) -> Vec<CycleRecord> {
    let mut bits = Bits(seed);
    (0..n)
        .map(|k| {
            let mut r = CycleRecord {
                cycle: k,
                t_ns: k * 1_000_000 + bits.next() % 1000,
                period_ns: bits.next(),
                compute_ns: bits.next() >> 20,
                overrun: bits.next() % 2 == 0,
                enabled: bits.next() % 2 == 0,
                rejected: bits.next() as u32,
                readmitted: bits.next() as u32,
                ..Default::default()
            };
            let doubles = r.sensors.iter_mut().chain(r.estimate.iter_mut());
            for v in doubles
                .chain(r.requested.iter_mut())
                .chain(r.applied.iter_mut())
            {
                *v = bits.double();
            }
            for f in r.fresh.iter_mut() {
                *f = bits.next() % 2 == 0;
            }
            r
        })
        .collect()
}

/// Whether `got` is `want` as the encoding keeps it: protobuf every bit of a finite value and
/// the sign of an infinity (upright's reader gives NaN for any NaN), JSON the same for finite
/// values and NaN for the non-finite ones (JSON has no number for them: the writer puts null).
fn kept(want: f64, got: f64, encoding: MessageEncoding) -> bool {
    match (want.is_finite(), encoding) {
        (true, _) => want.to_bits() == got.to_bits(),
        (false, MessageEncoding::Json) => got.is_nan(),
        (false, MessageEncoding::Protobuf) if want.is_nan() => got.is_nan(),
        (false, MessageEncoding::Protobuf) => want == got,
    }
}

#[test]
fn every_bit_of_random_records_reads_back_in_either_encoding() {
    let layout = LogLayout {
        robot: "bits".into(),
        sensors: (0..MAX_CHANNELS).map(|i| format!("s{i}")).collect(),
        states: (0..MAX_CHANNELS).map(|i| format!("x{i}")).collect(),
        actuators: (0..MAX_ACTUATORS).map(|i| format!("u{i}")).collect(),
    };
    for (seed, encoding) in [
        (1, MessageEncoding::Protobuf),
        (2, MessageEncoding::Protobuf),
        (3, MessageEncoding::Json),
    ] {
        let records = random_records(1500, seed);
        let path = temp(&format!("bits-{seed}.mcap"));
        let mut log =
            LogHandle::start_encoded(&path, layout.clone(), "", "[]", 2000, encoding).unwrap();
        for r in &records {
            assert!(log.push(*r));
        }
        assert_eq!(log.finish().unwrap().records, 1500);
        let contents = read_log(&path).unwrap();
        let column = |topic: &str, field: &str| contents.channels[topic].column(field).unwrap();
        let check = |topic: &str, field: String, want: &dyn Fn(&CycleRecord) -> f64| {
            let got = column(topic, &field);
            assert_eq!(got.len(), records.len(), "{topic}.{field}");
            for (k, (r, g)) in records.iter().zip(got).enumerate() {
                let w = want(r);
                assert!(
                    kept(w, g, encoding),
                    "{encoding:?} {topic}.{field}[{k}]: {w:e} read as {g:e}"
                );
            }
        };
        for i in 0..MAX_CHANNELS {
            check("/sensors", format!("s{i}"), &|r| r.sensors[i]);
            check("/sensors", format!("s{i}_fresh"), &|r| {
                f64::from(u8::from(r.fresh[i]))
            });
            check("/estimate", format!("x{i}"), &|r| r.estimate[i]);
        }
        for i in 0..MAX_ACTUATORS {
            check("/command", format!("requested_u{i}"), &|r| r.requested[i]);
            check("/command", format!("applied_u{i}"), &|r| r.applied[i]);
        }
        check("/command", "enabled".into(), &|r| {
            f64::from(u8::from(r.enabled))
        });
        for topic in ["/sensors", "/estimate", "/command", "/timing"] {
            check(topic, "t".into(), &|r| r.t_ns as f64 * 1e-9);
        }
        check("/timing", "overrun".into(), &|r| {
            f64::from(u8::from(r.overrun))
        });
        check("/timing", "rejected".into(), &|r| f64::from(r.rejected));
        check("/timing", "readmitted".into(), &|r| f64::from(r.readmitted));
        // Counts above 2^53 are exact as integers, not as f64 columns.
        let timing = &contents.channels["/timing"].messages;
        for (r, m) in records.iter().zip(timing) {
            assert_eq!(m["cycle"].as_u64(), Some(r.cycle));
            assert_eq!(m["period_ns"].as_u64(), Some(r.period_ns));
            assert_eq!(m["compute_ns"].as_u64(), Some(r.compute_ns));
        }
        std::fs::remove_file(&path).ok();
    }
}

#[test]
fn a_name_protobuf_cannot_hold_keeps_the_log_in_json() {
    let mut layout = layout();
    assert_eq!(
        MessageEncoding::for_layout(&layout),
        MessageEncoding::Protobuf
    );
    layout.sensors[1] = "pitch rate (rad/s)".into();
    assert_eq!(MessageEncoding::for_layout(&layout), MessageEncoding::Json);
    let path = temp("json-names.mcap");
    let mut log = LogHandle::start(&path, layout, "", "[]").unwrap();
    for k in 0..10 {
        log.push(record(k));
    }
    log.finish().unwrap();
    let contents = read_log(&path).unwrap();
    let sensors = &contents.channels["/sensors"];
    assert!(sensors.fields.iter().any(|f| f == "pitch rate (rad/s)"));
    assert_eq!(sensors.column("pitch").unwrap()[9], 9.0 * 0.001);
    std::fs::remove_file(&path).ok();
}

#[test]
fn solves_read_back_on_their_own_channel_in_either_encoding_and_only_when_logged() {
    use upright_log::SolverSample;
    for encoding in [MessageEncoding::Protobuf, MessageEncoding::Json] {
        let path = temp(&format!("solver-{encoding:?}.mcap"));
        let mut log = LogHandle::start_encoded(&path, layout(), "", "[]", 2000, encoding).unwrap();
        // Cycle 0 has no solve (the channel starts with the first one); 1.. alternate fallbacks.
        for k in 0..10u64 {
            let solver = (k > 0).then(|| SolverSample {
                iterations: k as u32,
                primal_residual: 1e-3 / k as f64,
                dual_residual: -0.0,
                fallback: k % 2 == 0,
            });
            assert!(log.push(CycleRecord {
                solver,
                ..record(k)
            }));
        }
        log.finish().unwrap();
        let contents = read_log(&path).unwrap();
        let ch = &contents.channels["/solver"];
        let col = |f: &str| ch.column(f).unwrap();
        let ks: Vec<f64> = (1..10).map(|k| k as f64).collect();
        assert_eq!(col("cycle"), ks, "{encoding:?}");
        assert_eq!(col("iterations"), ks);
        let primal: Vec<f64> = (1..10).map(|k| 1e-3 / k as f64).collect();
        assert_eq!(col("primal_residual"), primal);
        assert_eq!(col("dual_residual"), vec![0.0; 9]);
        let fallbacks: Vec<f64> = (1..10).map(|k| f64::from(u8::from(k % 2 == 0))).collect();
        assert_eq!(col("fallback"), fallbacks);
        assert_eq!(contents.channels["/timing"].messages.len(), 10);
        let _ = std::fs::remove_file(&path);
    }
    let path = temp("no-solver.mcap");
    let mut log = LogHandle::start(&path, layout(), "", "[]").unwrap();
    assert!(log.push(record(0)));
    log.finish().unwrap();
    assert!(!read_log(&path).unwrap().channels.contains_key("/solver"));
    let _ = std::fs::remove_file(&path);
}
