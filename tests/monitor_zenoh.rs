//! `upright monitor --transport zenoh` against `upright run --transport zenoh`: the fields it
//! prints are the run's (checked against the MCAP log at the cycle it printed), the plain mode
//! follows the run to its last published cycle with none lost, another robot is refused and an
//! endpoint without telemetry is reported. No timing is involved in what is asserted:
//! `--zenoh-telemetry-wait` holds the run's loop until the monitor has subscribed, the run is in
//! lockstep, and Zenoh over TCP delivers in order.

mod common_cli;
mod common_live;

use common_cli::{text, upright, Scratch};
use common_live::{
    assert_cartpole_line_is_the_logs, cartpole_once_line, fields, log_of, spawn_run,
};
use std::path::Path;
use std::process::{Child, Output};

/// A fresh folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("mzenoh", name)
}

/// A loopback endpoint on a port that was free a moment ago.
fn free_endpoint() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    format!("tcp/127.0.0.1:{}", l.local_addr().expect("addr").port())
}

/// A 5 s cart-pole run (1000 cycles at 200 Hz) in lockstep over Zenoh, its hardware node also
/// listening on `endpoint` and holding its loop until the telemetry has a subscriber.
fn start_run(logs: &Path, endpoint: &str) -> Child {
    spawn_run(
        "robots/cartpole.toml",
        logs,
        &[
            "--duration",
            "5",
            "--transport",
            "zenoh",
            "--zenoh-listen",
            endpoint,
            "--zenoh-telemetry-wait",
        ],
    )
}

fn monitor(endpoint: &str, flags: &[&str]) -> Output {
    upright()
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
    // Lockstep: cycles per second of run time is the config's 200 Hz exactly, though only
    // every 10th cycle is published (and the decimation is not a loss).
    let (f, cycle, stdout) = cartpole_once_line(&out);
    // The 10th /timing message of a stream of every 10th cycle from cycle 0.
    assert_eq!(cycle, 90, "{stdout}");
    assert_cartpole_line_is_the_logs(&f, &log_of(&logs), cycle, &stdout);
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
    // Nothing publishes there once the run is over.
    let out = monitor(&endpoint, &["--once"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no robot's telemetry reached"), "{stderr}");
}
