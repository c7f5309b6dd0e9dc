//! Rewrites the cycles of an upright log with this crate's writer and says what it cost:
//! `cargo run --release -p upright-log --example rewrite_log -- IN.mcap OUT.mcap [json|protobuf]
//! [REPEAT]`. The records are rebuilt from IN's channels (either encoding), written REPEAT times
//! over (default 1) as fast as the writer takes them, with IN's robot config and effects as
//! metadata; the file's size and the process's CPU time per cycle (user + system, from
//! /proc/self/stat: Linux) are printed. The figures of BENCHMARKS.md, "Log size".

use std::path::Path;
use upright_log::{read_log, CycleRecord, LogContents, LogHandle, LogLayout, MessageEncoding};

/// The sensor, state and actuator names IN's channels carry.
fn layout_of(log: &LogContents) -> LogLayout {
    let fields = |topic: &str| -> Vec<String> {
        log.channels
            .get(topic)
            .map_or_else(Vec::new, |c| c.fields[1..].to_vec())
    };
    let sensors = fields("/sensors")
        .into_iter()
        .filter(|f| !f.ends_with("_fresh"))
        .collect();
    let actuators = fields("/command")
        .iter()
        .filter_map(|f| f.strip_prefix("requested_").map(String::from))
        .collect();
    LogLayout {
        robot: "rewrite".into(),
        sensors,
        states: fields("/estimate"),
        actuators,
    }
}

/// Cycle `k`'s record, from the k-th message of each per-cycle channel.
fn records(log: &LogContents, layout: &LogLayout) -> Vec<CycleRecord> {
    let col = |topic: &str, field: &str| log.channels[topic].column(field).unwrap_or_default();
    let n = log.channels["/timing"].messages.len();
    let timing = |f: &str| col("/timing", f);
    let (t, cycle, period, compute) = (
        timing("t"),
        timing("cycle"),
        timing("period_ns"),
        timing("compute_ns"),
    );
    let (overrun, rejected, readmitted) =
        (timing("overrun"), timing("rejected"), timing("readmitted"));
    let enabled = col("/command", "enabled");
    let sensors: Vec<_> = layout.sensors.iter().map(|s| col("/sensors", s)).collect();
    let fresh: Vec<_> = layout
        .sensors
        .iter()
        .map(|s| col("/sensors", &format!("{s}_fresh")))
        .collect();
    let states: Vec<_> = layout.states.iter().map(|s| col("/estimate", s)).collect();
    let cmd = |pre: &str| -> Vec<Vec<f64>> {
        let names = layout.actuators.iter();
        names
            .map(|a| col("/command", &format!("{pre}{a}")))
            .collect()
    };
    let (requested, applied) = (cmd("requested_"), cmd("applied_"));
    (0..n)
        .map(|k| {
            let mut r = CycleRecord {
                cycle: cycle[k] as u64,
                t_ns: (t[k] * 1e9).round() as u64,
                period_ns: period[k] as u64,
                compute_ns: compute[k] as u64,
                overrun: overrun[k] != 0.0,
                rejected: rejected[k] as u32,
                readmitted: readmitted[k] as u32,
                enabled: enabled[k] != 0.0,
                ..CycleRecord::default()
            };
            for (i, v) in sensors.iter().enumerate() {
                r.sensors[i] = v[k];
                r.fresh[i] = fresh[i][k] != 0.0;
            }
            for (i, v) in states.iter().enumerate() {
                r.estimate[i] = v[k];
            }
            for i in 0..layout.actuators.len() {
                r.requested[i] = requested[i][k];
                r.applied[i] = applied[i][k];
            }
            r
        })
        .collect()
}

/// User + system CPU time of this process so far, s.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after_name = stat.rsplit(')').next().unwrap_or_default();
    let f: Vec<&str> = after_name.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 of the file (utime, stime), in clock ticks of 1/100 s.
    (ticks(11) + ticks(12)) / 100.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(input), Some(output)) = (args.get(1), args.get(2)) else {
        return Err("usage: rewrite_log IN.mcap OUT.mcap [json|protobuf] [REPEAT]".into());
    };
    let encoding = match args.get(3).map(String::as_str) {
        Some("json") => MessageEncoding::Json,
        _ => MessageEncoding::Protobuf,
    };
    let repeat: u64 = args.get(4).map_or(Ok(1), |r| r.parse())?;
    let log = read_log(Path::new(input))?;
    let layout = layout_of(&log);
    let records = records(&log, &layout);
    let n = records.len() as u64;
    let span_ns = records.last().map_or(0, |r| r.t_ns) + 1_000_000;
    let capacity = usize::try_from(n * repeat + 1)?;
    let (cpu0, wall0) = (cpu_seconds(), std::time::Instant::now());
    // The robot config and the effects ride along, as in the run's own log.
    let meta = |name: &str, key: &str| {
        let entry = log.metadata.get(name).and_then(|m| m.get(key));
        entry.cloned().unwrap_or_default()
    };
    let (config, effects) = (
        meta("upright.config", "robot.toml"),
        meta("upright.effects", "effects.json"),
    );
    let out_path = Path::new(output);
    let mut out =
        LogHandle::start_encoded(out_path, layout, &config, &effects, capacity, encoding)?;
    for rep in 0..repeat {
        for r in &records {
            let mut r = *r;
            r.t_ns += rep * span_ns;
            r.cycle += rep * n;
            out.push(r);
        }
    }
    let summary = out.finish()?;
    let cpu = cpu_seconds() - cpu0;
    println!(
        "{} cycles, {} bytes ({}), writer CPU {:.2} s = {:.1} us per cycle, wall {:.2} s",
        summary.records,
        summary.bytes,
        summary.size_text(),
        cpu,
        cpu * 1e6 / summary.records.max(1) as f64,
        wall0.elapsed().as_secs_f64()
    );
    Ok(())
}
