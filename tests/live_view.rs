//! `upright run --live`, watched by an independent client: tests/live/foxglove_client.py, a
//! Foxglove WebSocket client written from the protocol's specification on the `websockets`
//! package (tests/live/run.sh installs it; scripts/test.sh sets `UPRIGHT_LIVE_PYTHON`).
//!
//! Nothing here depends on timing: `--live-wait 1` holds the loop until the client has
//! subscribed, the client's queue holds the whole run (so a reading client, however slowly it
//! is scheduled, gets every message), and the stalled client's losses follow from sizes
//! alone (a 64-cycle queue and a small socket buffer against a 6000-cycle run).
//!
//! Without a Python that imports `websockets` the tests print why and pass without running,
//! unless `UPRIGHT_REQUIRE_PEERS` is set (as scripts/test.sh does), when they fail.

use serde_json::Value;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

const UPRIGHT: &str = env!("CARGO_BIN_EXE_upright");
/// The per-cycle channels of the log; `/log_stats` is written once as the file closes.
const CYCLE_TOPICS: [&str; 5] = ["/sensors", "/estimate", "/command", "/timing", "/safety"];

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("UPRIGHT_LIVE_PYTHON") {
        return p.into();
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/venv-live/bin/python");
    if venv.exists() {
        venv
    } else {
        "python3".into()
    }
}

/// Whether the client can run; without it, a skip unless peers are required.
fn client_ready(test: &str) -> Option<PathBuf> {
    let python = python();
    let ok = Command::new(&python)
        .args(["-c", "import websockets"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("UPRIGHT_REQUIRE_PEERS").is_none(),
            "UPRIGHT_REQUIRE_PEERS is set but {} cannot import websockets",
            python.display()
        );
        eprintln!(
            "SKIPPED {test}: {} cannot import websockets; run tests/live/run.sh",
            python.display()
        );
        return None;
    }
    Some(python)
}

fn client_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/live/foxglove_client.py")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("upright-live-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Starts `upright run` on the cart-pole in lockstep with `extra` flags; with `--live`, returns
/// the port it says it listens on. Its stderr is drained by a thread from then on.
fn start_run(logs: &Path, extra: &[&str]) -> (Child, Option<u16>) {
    let mut child = Command::new(UPRIGHT)
        .args(["run", "--robot", "robots/cartpole.toml", "--log"])
        .arg(logs)
        .args(extra)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start upright run");
    let mut port = None;
    if extra.contains(&"--live") {
        let mut stderr = BufReader::new(child.stderr.take().expect("stderr"));
        let mut line = String::new();
        while stderr.read_line(&mut line).expect("read stderr") > 0 {
            if let Some(at) = line.find("live view on ws://") {
                let addr = line[at + "live view on ws://".len()..].split(' ').next();
                port = addr.and_then(|a| a.rsplit(':').next()?.parse().ok());
                break;
            }
            line.clear();
        }
        std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    }
    (child, port)
}

fn finish(child: Child) -> String {
    let out = child.wait_with_output().expect("wait for upright run");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "upright run failed: {stdout}");
    stdout
}

/// Per topic: message encoding, schema (name, encoding, text), message count, last message
/// and its log time, read from the MCAP file with the `mcap` crate.
struct LogChannel {
    encoding: String,
    schema: (String, String, String),
    count: u64,
    last: Value,
    last_time: u64,
}

fn read_mcap(logs: &Path) -> BTreeMap<String, LogChannel> {
    let file = std::fs::read_dir(logs)
        .expect("log dir")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "mcap"))
        .expect("one log file");
    let bytes = std::fs::read(file).expect("read log");
    let mut channels = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).expect("mcap") {
        let message = message.expect("message");
        let c = &message.channel;
        let schema = c.schema.as_ref().expect("schema");
        let entry = channels
            .entry(c.topic.clone())
            .or_insert_with(|| LogChannel {
                encoding: c.message_encoding.clone(),
                schema: (
                    schema.name.clone(),
                    schema.encoding.clone(),
                    String::from_utf8_lossy(&schema.data).into_owned(),
                ),
                count: 0,
                last: Value::Null,
                last_time: 0,
            });
        entry.count += 1;
        entry.last = serde_json::from_slice(&message.data).expect("json message");
        entry.last_time = message.log_time;
    }
    channels
}

/// The summary's `live` line.
fn live_line(stdout: &str) -> &str {
    stdout
        .lines()
        .find_map(|l| l.trim_start().strip_prefix("live "))
        .map(str::trim)
        .unwrap_or_else(|| panic!("no live line in {stdout}"))
}

/// The number before `word` in `text` (`"3 lost"` -> 3).
fn count_before(text: &str, word: &str) -> u64 {
    let at = text
        .find(word)
        .unwrap_or_else(|| panic!("{word} in {text}"));
    text[..at]
        .split_whitespace()
        .last()
        .and_then(|n| n.trim_end_matches(',').parse().ok())
        .unwrap_or_else(|| panic!("a count before {word} in {text}"))
}

#[test]
fn a_live_client_receives_every_channel_with_the_logs_schemas_and_counts() {
    let Some(python) = client_ready("live_view") else {
        return;
    };
    let logs = scratch("read");
    // The client's queue holds the whole run (2000 cycles): however slowly the client is
    // scheduled, nothing is dropped for it.
    let (run, port) = start_run(
        &logs,
        &[
            "--live",
            "127.0.0.1:0",
            "--live-wait",
            "1",
            "--live-backlog",
            "2000",
        ],
    );
    let port = port.expect("upright says where it listens");
    let client = Command::new(python)
        .arg(client_script())
        .args(["read", &port.to_string()])
        .output()
        .expect("run the client");
    let stdout = finish(run);
    assert!(
        client.status.success(),
        "client: {}",
        String::from_utf8_lossy(&client.stderr)
    );
    let live: Value = serde_json::from_slice(&client.stdout).expect("client's JSON");
    let log = read_mcap(&logs);
    assert_eq!(live["server"], "upright cartpole");
    for topic in CYCLE_TOPICS {
        let (got, want) = (&live["channels"][topic], &log[topic]);
        assert_eq!(got["encoding"], want.encoding.as_str(), "{topic}");
        assert_eq!(got["schemaName"], want.schema.0.as_str(), "{topic}");
        assert_eq!(got["schemaEncoding"], want.schema.1.as_str(), "{topic}");
        assert_eq!(got["schema"], want.schema.2.as_str(), "{topic}");
        let count = got["count"].as_u64().expect("count");
        assert!(
            count.abs_diff(want.count) * 100 <= want.count,
            "{topic}: {count} live, {} in the log",
            want.count
        );
        assert_eq!(count, want.count, "{topic}: nothing may be lost here");
        assert_eq!(
            got["bad_fields"], 0,
            "{topic}: fields differ from the schema"
        );
        assert_eq!(got["last"], want.last, "{topic}: last message");
        assert_eq!(got["last_time"], want.last_time, "{topic}: last log time");
    }
    assert_eq!(log["/timing"].count, 2000);
    let line = live_line(&stdout);
    assert_eq!(count_before(line, "records"), 2000, "{line}");
    assert_eq!(count_before(line, "dropped"), 0, "{line}");
    assert_eq!(count_before(line, "lost"), 0, "{line}");
    let _ = std::fs::remove_dir_all(&logs);
}

/// The lines of a summary that the run's physics and controller decide (not its wall time,
/// its log's name or its live view).
fn figures(stdout: &str) -> Vec<String> {
    let keep = ["tilt", "peak", "recovered", "safety events"];
    let mut lines: Vec<String> = stdout
        .lines()
        .map(str::trim)
        .filter(|l| keep.iter().any(|k| l.starts_with(k)))
        .map(String::from)
        .collect();
    let cycles = stdout
        .lines()
        .map(str::trim)
        .find_map(|l| l.strip_prefix("cycles"))
        .and_then(|l| l.split_whitespace().next())
        .expect("cycles line");
    lines.push(format!("cycles {cycles}"));
    lines
}

#[test]
fn a_stalled_client_loses_messages_counted_and_the_loop_does_not_notice() {
    let Some(python) = client_ready("live_view") else {
        return;
    };
    let logs = scratch("stall");
    let alone = finish(start_run(&logs.join("alone"), &["--duration", "30"]).0);
    let (run, port) = start_run(
        &logs.join("watched"),
        &[
            "--duration",
            "30",
            "--live",
            "127.0.0.1:0",
            "--live-wait",
            "1",
            "--live-backlog",
            "64",
        ],
    );
    let port = port.expect("upright says where it listens");
    let mut stalled = Command::new(python)
        .arg(client_script())
        .args(["stall", &port.to_string()])
        .stdout(Stdio::null())
        .spawn()
        .expect("start the stalled client");
    let watched = finish(run);
    let _ = stalled.kill();
    let _ = stalled.wait();
    assert_eq!(figures(&watched), figures(&alone));
    assert_eq!(
        figures(&alone).last().map(String::as_str),
        Some("cycles 6000")
    );
    let line = live_line(&watched);
    let lost = count_before(line, "lost");
    let (got, of) = {
        let after = line.split(" got ").nth(1).expect("the client's deliveries");
        let mut words = after
            .split(|c: char| !c.is_ascii_digit())
            .filter(|w| !w.is_empty());
        let got: u64 = words.next().and_then(|w| w.parse().ok()).expect("got");
        let of: u64 = words.next().and_then(|w| w.parse().ok()).expect("of");
        (got, of)
    };
    // The loop's queue holds 4096 of the 6000 records at least: 16,384 messages or more were
    // offered against a 320-message queue and a socket buffer of a few hundred kB.
    assert!(of >= 4 * 4096, "{line}");
    assert!(lost > of / 2, "{line}");
    assert_eq!(lost, of - got, "{line}");
    let _ = std::fs::remove_dir_all(&logs);
}

#[test]
fn a_bad_live_address_is_refused_naming_the_flag() {
    for (flags, expected) in [
        (
            &["--live", "localhost"][..],
            "--live: localhost: invalid socket address syntax; expected ADDR:PORT",
        ),
        (&["--live-wait", "1"][..], "--live-wait: needs --live"),
        (
            &["--live", "127.0.0.1:0", "--live-backlog", "0"][..],
            "--live-backlog: 0: expected at least 1 cycle",
        ),
    ] {
        let out = Command::new(UPRIGHT)
            .args(["run", "--robot", "robots/cartpole.toml"])
            .args(flags)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("run upright");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{flags:?}: {stderr}");
        assert!(stderr.contains(expected), "{flags:?}: {stderr}");
    }
}
