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

mod common_cli;
mod common_live;

use common_cli::{only_log, text, upright, Scratch};
use common_live::{
    client_run, client_script, log_messages, note, number, spawn_run, start_live_run,
};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};

/// The per-cycle channels of the log; `/log_stats` is written once as the file closes.
const CYCLE_TOPICS: [&str; 5] = ["/sensors", "/estimate", "/command", "/timing", "/safety"];
const CARTPOLE: &str = "robots/cartpole.toml";

/// A fresh folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("live", name)
}

fn finish(child: Child) -> String {
    let out = child.wait_with_output().expect("wait for upright run");
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "upright run failed: {stdout}");
    stdout
}

/// Per topic: schema name, message count and the last message's log time, read from the MCAP
/// file with the `mcap` crate; the fields (schema order) and the last message decoded from the
/// file's protobuf by upright's reader. The live view serves the same fields as JSON.
struct LogChannel {
    schema_name: String,
    fields: Vec<String>,
    count: u64,
    last: Value,
    last_time: u64,
}

fn read_mcap(logs: &Path) -> BTreeMap<String, LogChannel> {
    let file = only_log(logs);
    let bytes = std::fs::read(&file).expect("read log");
    let decoded = upright::log::read_log(&file).expect("upright reads its log");
    let mut channels = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).expect("mcap") {
        let message = message.expect("message");
        let c = &message.channel;
        let schema = c.schema.as_ref().expect("schema");
        let entry = channels
            .entry(c.topic.clone())
            .or_insert_with(|| LogChannel {
                schema_name: schema.name.clone(),
                fields: decoded.channels[&c.topic].fields.clone(),
                count: 0,
                last: Value::Null,
                last_time: 0,
            });
        entry.count += 1;
        entry.last_time = message.log_time;
    }
    for (topic, channel) in channels.iter_mut() {
        let last = decoded.channels[topic].messages.last().cloned();
        channel.last = last.map_or(Value::Null, Value::Object);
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
    let logs = scratch("read");
    // The client's queue holds the whole run (2000 cycles): however slowly the client is
    // scheduled, nothing is dropped for it.
    let Some((live, run)) = client_run("read", CARTPOLE, &logs, &["--live-backlog", "2000"]) else {
        return;
    };
    let stdout = text(&run.stdout);
    assert!(run.status.success(), "upright run failed: {stdout}");
    let log = read_mcap(&logs);
    assert_eq!(live["server"], "upright cartpole");
    for topic in CYCLE_TOPICS {
        let (got, want) = (&live["channels"][topic], &log[topic]);
        // Live is JSON, the file protobuf: the same schema name and fields, in the same order.
        assert_eq!(got["encoding"], "json", "{topic}");
        assert_eq!(got["schemaName"], want.schema_name.as_str(), "{topic}");
        assert_eq!(got["schemaEncoding"], "jsonschema", "{topic}");
        let schema: Value =
            serde_json::from_str(got["schema"].as_str().expect("schema text")).expect("schema");
        let live_fields: Vec<&String> = schema["properties"]
            .as_object()
            .expect("properties")
            .keys()
            .collect();
        assert_eq!(
            live_fields,
            want.fields.iter().collect::<Vec<_>>(),
            "{topic}"
        );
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
    let Some(python) = common_live::client_ready("live_view") else {
        return;
    };
    let logs = scratch("stall");
    let alone = finish(spawn_run(
        CARTPOLE,
        &logs.join("alone"),
        &["--duration", "30"],
    ));
    let (run, port) = start_live_run(
        CARTPOLE,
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
}

#[test]
fn a_bad_live_address_is_refused_naming_the_flag() {
    for (flags, expected) in [
        (
            &["--live", "localhost"][..],
            "--live: localhost: invalid socket address syntax; expected ADDR:PORT",
        ),
        (&["--live-wait", "1"][..], "--live-wait: needs --live"),
        (&["--live-read-only"][..], "--live-read-only: needs --live"),
        (
            &["--live", "127.0.0.1:0", "--live-backlog", "0"][..],
            "--live-backlog: 0: expected at least 1 cycle",
        ),
    ] {
        let out = upright()
            .args(["run", "--robot", CARTPOLE])
            .args(flags)
            .output()
            .expect("run upright");
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{flags:?}: {stderr}");
        assert!(stderr.contains(expected), "{flags:?}: {stderr}");
    }
}

/// Runs the client in `mode` against a cart-pole run started with `flags` (the run's
/// `--live-wait 1` holds the loop until the client subscribed); returns the client's JSON, the
/// run's exit code and its stdout.
fn tuning_run(mode: &str, logs: &Path, flags: &[&str]) -> Option<(Value, Option<i32>, String)> {
    let (json, out) = client_run(mode, CARTPOLE, logs, flags)?;
    Some((json, out.status.code(), text(&out.stdout)))
}

#[test]
fn a_client_sets_a_weight_and_a_limit_between_cycles_and_the_stop_latch_ends_the_run() {
    let logs = scratch("tune");
    // A long run (600,000 cycles): the client's stop ends it long before.
    let Some((client, code, stdout)) = tuning_run("tune", &logs, &["--duration", "3000"]) else {
        return;
    };
    let names = common_live::offered_parameters(&client);
    assert_eq!(
        names,
        [
            "lqr.q_diag[0]",
            "lqr.q_diag[1]",
            "lqr.q_diag[2]",
            "lqr.q_diag[3]",
            "lqr.r_diag[0]",
            "safety.tilt_limit",
            "actuators.belt_current.limit",
            "stop"
        ]
    );
    // Bad values are refused with what the config key takes; a refused request changes nothing.
    let refusals: Vec<&str> = client["refusals"]
        .as_array()
        .expect("refusals")
        .iter()
        .map(|r| {
            assert_eq!(
                (&r["op"], &r["level"]),
                (&"status".into(), &2.into()),
                "{r}"
            );
            r["message"].as_str().expect("message")
        })
        .collect();
    assert_eq!(
        refusals,
        [
            "setParameters refused: lqr.q_diag[0]: -1: expected a finite number >= 0",
            "setParameters refused: safety.tilt_limit: 0.6: expected a finite number in (0, 0.5] (rad), at most the robot file's",
            "setParameters refused: no parameter `no.such` (parameters: lqr.q_diag[0], lqr.q_diag[1], lqr.q_diag[2], lqr.q_diag[3], lqr.r_diag[0], safety.tilt_limit, actuators.belt_current.limit, stop)",
            "setParameters refused: stop: expected true (a boolean)",
            "setParameters refused: lqr.r_diag[0]: 0: expected a finite number > 0",
        ]
    );
    assert_eq!(
        client["after_refusals"]["parameters"][0]["value"], 10.0,
        "{client}"
    );
    assert_eq!(client["set"]["id"], "weight");
    assert_eq!(client["set"]["parameters"][0]["value"], 1000.0);
    assert_eq!(client["stop"]["parameters"][0]["value"], true);

    // The stop latch: exit 5, the summary says so.
    assert_eq!(code, Some(5), "{stdout}");
    assert!(
        stdout.contains("stopped by the live stop parameter"),
        "{stdout}"
    );

    // The log: the starting values at cycle 0, then the client's change at one cycle, the gain
    // in force with each.
    let notes = log_messages(&logs, "/parameters");
    let at = |name: &str, from_config: bool| note(&notes, name, from_config);
    let initial = at("lqr.q_diag[0]", true);
    assert_eq!(
        (number(&initial["cycle"]), number(&initial["value"])),
        (0.0, 10.0)
    );
    let changed = at("lqr.q_diag[0]", false);
    let limit = at("actuators.belt_current.limit", false);
    let stop = at("stop", false);
    let c = number(&changed["cycle"]) as usize;
    assert_eq!(number(&changed["value"]), 1000.0);
    assert_eq!(number(&changed["previous"]), 10.0);
    assert_eq!(limit["cycle"], changed["cycle"], "one request, one cycle");
    assert_eq!(number(&limit["value"]), 0.5);
    let gain = |n: &Value| -> Vec<f64> {
        n["gain"]
            .as_array()
            .expect("gain")
            .iter()
            .map(number)
            .collect()
    };
    let (old, new) = (gain(initial), gain(changed));
    assert_eq!(old.len(), 4);
    // A heavier cart-position weight asks for a stronger cart-position feedback.
    assert!(new[0].abs() > 2.0 * old[0].abs(), "{old:?} -> {new:?}");

    // Every cycle's command is -K x̂ with the gain of its side of the change: before cycle c the
    // designed gain, from c on the re-designed one (never a mix within a cycle).
    let estimates = log_messages(&logs, "/estimate");
    let commands = log_messages(&logs, "/command");
    let states = ["cart_position", "pole_angle", "cart_velocity", "pole_rate"];
    let s = number(&stop["cycle"]) as usize;
    // The client sends the stop after 20 more frames, but those may have waited in its socket
    // from before the change was applied: on a loaded machine the loop can take both requests
    // before one cycle. The stop's own cycle still runs, so cycle c runs on the new gain either way.
    assert!(c >= 1 && s >= c, "change at {c}, stop at {s}");
    assert_eq!(commands.len(), s + 1, "the run ends with the stop's cycle");
    for (k, (x, u)) in estimates.iter().zip(&commands).enumerate() {
        let k_in_force = if k < c { &old } else { &new };
        let expected: f64 = -states
            .iter()
            .zip(k_in_force)
            .map(|(name, g)| g * number(&x[*name]))
            .sum::<f64>();
        let requested = number(&u["requested_belt_current"]);
        assert!(
            (requested - expected).abs() <= 1e-9 * (1.0 + expected.abs()),
            "cycle {k} (change at {c}): requested {requested}, -K x = {expected}"
        );
        if k >= c {
            assert!(number(&u["applied_belt_current"]).abs() <= 0.5 + 1e-12);
        }
    }
    // The stop trips the safety layer at its cycle.
    let safety = log_messages(&logs, "/safety");
    let last = safety.last().expect("a safety message");
    assert_eq!(
        (number(&last["cycle"]) as usize, &last["reason"]),
        (s, &"estop".into())
    );
}

#[test]
fn a_read_only_live_server_offers_no_parameters_and_refuses_sets() {
    let logs = scratch("readonly");
    let Some((client, code, stdout)) = tuning_run("readonly", &logs, &["--live-read-only"]) else {
        return;
    };
    assert_eq!(client["capabilities"], serde_json::json!([]));
    for reply in [&client["get"], &client["set"]] {
        assert_eq!(reply["op"], "status", "{reply}");
        assert_eq!(reply["level"], 2, "{reply}");
        let message = reply["message"].as_str().expect("message");
        assert!(message.contains("read-only (--live-read-only"), "{message}");
    }
    // The run went its whole length; only the starting values are in the log.
    assert_eq!(code, Some(0), "{stdout}");
    assert_eq!(log_messages(&logs, "/timing").len(), 2000);
    let notes = log_messages(&logs, "/parameters");
    assert!(!notes.is_empty());
    assert!(
        notes
            .iter()
            .all(|n| n["source"] == "config" && n["cycle"] == 0),
        "{notes:?}"
    );
}
