//! `upright monitor --transport zenoh` against `upright run --transport zenoh`: the fields it
//! prints are the run's (checked against the MCAP log at the cycle it printed), the plain mode
//! follows the run to its last published cycle with none lost, another robot is refused and an
//! endpoint without telemetry is reported. No timing is involved in what is asserted:
//! `--zenoh-telemetry-wait` holds the run's loop until the monitor has subscribed, the run is in
//! lockstep, and Zenoh over TCP delivers in order.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

const UPRIGHT: &str = env!("CARGO_BIN_EXE_upright");

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("upright-mzenoh-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// A loopback endpoint on a port that was free a moment ago.
fn free_endpoint() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    format!("tcp/127.0.0.1:{}", l.local_addr().expect("addr").port())
}

/// A 5 s cart-pole run (1000 cycles at 200 Hz) in lockstep over Zenoh, its hardware node also
/// listening on `endpoint` and holding its loop until the telemetry has a subscriber.
fn start_run(logs: &Path, endpoint: &str) -> Child {
    Command::new(UPRIGHT)
        .args(["run", "--robot", "robots/cartpole.toml", "--log"])
        .arg(logs)
        .args(["--duration", "5", "--transport", "zenoh", "--zenoh-listen"])
        .arg(endpoint)
        .arg("--zenoh-telemetry-wait")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start upright run")
}

fn monitor(endpoint: &str, flags: &[&str]) -> Output {
    Command::new(UPRIGHT)
        .args([
            "monitor",
            "--transport",
            "zenoh",
            "--zenoh-connect",
            endpoint,
        ])
        .args(flags)
        .output()
        .expect("run upright monitor")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The `key=value` words of a monitor line (`pitch(NAME)=v` as `pitch(NAME)`).
fn fields(line: &str) -> BTreeMap<String, String> {
    line.split_whitespace()
        .filter_map(|w| w.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

fn number(fields: &BTreeMap<String, String>, key: &str) -> f64 {
    fields
        .get(key)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("a number {key} in {fields:?}"))
}

/// The run's log (the hardware node writes it), read by upright's reader.
fn log_of(logs: &Path) -> upright::log::LogContents {
    let file = std::fs::read_dir(logs)
        .expect("log dir")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "mcap"))
        .expect("one log file");
    upright::log::read_log(&file).expect("read log")
}

fn value_at(log: &upright::log::LogContents, topic: &str, field: &str, cycle: usize) -> f64 {
    log.channels[topic]
        .column(field)
        .unwrap_or_else(|| panic!("{topic}.{field}"))[cycle]
}

fn finished(run: Child) -> Output {
    let out = run.wait_with_output().expect("wait for the run");
    assert!(
        out.status.success(),
        "the run: {}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    out
}

#[test]
fn monitor_once_over_zenoh_prints_the_runs_rate_pitch_command_and_safety() {
    let (logs, endpoint) = (scratch("once"), free_endpoint());
    let run = start_run(&logs, &endpoint);
    let out = monitor(&endpoint, &["--once", "--robot", "cartpole"]);
    finished(run);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout} {}", text(&out.stderr));
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{stdout}");
    let f = fields(lines[0]);
    assert_eq!(f["robot"], "cartpole");
    // Lockstep: cycles per second of run time is the config's 200 Hz exactly, though only
    // every 10th cycle is published.
    assert_eq!(f["rate_hz"], "200.0");
    assert_eq!(f["safety"], "armed");
    assert_eq!(f["lost"], "0", "the decimation is not a loss: {stdout}");
    assert!(lines[0].contains(" enabled "), "{stdout}");
    let cycle = number(&f, "cycle") as usize;
    // The 10th /timing message of a stream of every 10th cycle from cycle 0.
    assert_eq!(cycle, 90, "{stdout}");
    let log = log_of(&logs);
    let t = value_at(&log, "/timing", "t", cycle);
    assert!((number(&f, "t") - t).abs() <= 5e-4, "{stdout}: t {t}");
    let pitch = value_at(&log, "/estimate", "pole_angle", cycle);
    assert!(
        (number(&f, "pitch(pole_angle)") - pitch).abs() <= 5e-6,
        "{stdout}: pole_angle {pitch}"
    );
    let applied = value_at(&log, "/command", "applied_belt_current", cycle);
    assert!(
        (number(&f, "belt_current") - applied).abs() <= 5e-5,
        "{stdout}: applied {applied}"
    );
    let _ = std::fs::remove_dir_all(&logs);
}

#[test]
fn monitor_plain_over_zenoh_follows_the_run_to_its_last_published_cycle() {
    let (logs, endpoint) = (scratch("plain"), free_endpoint());
    let run = start_run(&logs, &endpoint);
    let out = monitor(&endpoint, &["--plain"]);
    let run = finished(run);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout} {}", text(&out.stderr));
    let last = fields(stdout.lines().last().expect("a line"));
    // 1000 cycles, every 10th published: the last is 990, and none of the 100 went missing.
    assert_eq!(
        (
            last["robot"].as_str(),
            last["cycle"].as_str(),
            last["lost"].as_str()
        ),
        ("cartpole", "990", "0"),
        "{stdout}"
    );
    let summary = text(&run.stdout);
    assert!(
        summary.contains("telemetry: 100 records queued, 0 dropped"),
        "{summary}"
    );
    let _ = std::fs::remove_dir_all(&logs);
}

#[test]
fn monitor_over_zenoh_refuses_another_robot_and_reports_no_telemetry() {
    let (logs, endpoint) = (scratch("other"), free_endpoint());
    let run = start_run(&logs, &endpoint);
    let out = monitor(&endpoint, &["--once", "--robot", "bbot"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("serves `cartpole`, not `bbot` (--robot)"),
        "{stderr}"
    );
    // The refused monitor never subscribed to the channels: a second one lets the run go.
    let out = monitor(&endpoint, &["--once"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).starts_with("robot=cartpole "));
    finished(run);
    let _ = std::fs::remove_dir_all(&logs);
    // Nothing publishes there once the run is over.
    let out = monitor(&endpoint, &["--once"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no robot's telemetry reached"), "{stderr}");
}
