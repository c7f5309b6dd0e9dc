//! `upright monitor` against a lockstep run's live view: the fields it prints are the run's
//! (checked against the MCAP log at the cycle it printed), another robot is refused, and the
//! plain mode follows the run to its last cycle. No timing is involved: `--live-wait 1` holds
//! the loop until the monitor has subscribed, and its queue holds the whole run.

mod common_cli;
mod common_live;

use common_cli::{text, upright, Scratch};
use common_live::{
    assert_cartpole_line_is_the_logs, cartpole_once_line, fields, live_port, log_of, spawn_run,
};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};

/// A fresh folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("monitor", name)
}

/// A cart-pole run in lockstep serving its live view on a free port, held until a client
/// subscribed; returns it and the port.
fn start_run(logs: &Path) -> (Child, u16) {
    common_live::start_live_run(
        "robots/cartpole.toml",
        logs,
        &["--live", "127.0.0.1:0", "--live-wait", "1"],
    )
}

fn monitor(port: u16, flags: &[&str]) -> Output {
    upright()
        .args(["monitor", "--live", &format!("127.0.0.1:{port}")])
        .args(flags)
        .output()
        .expect("run upright monitor")
}

#[test]
fn monitor_once_prints_the_runs_rate_pitch_command_and_safety() {
    let logs = scratch("once");
    let (run, port) = start_run(&logs);
    let out = monitor(port, &["--once", "--robot", "cartpole"]);
    let run = run.wait_with_output().expect("wait for the run");
    assert!(run.status.success());
    // Lockstep: cycles per second of run time is the config's 200 Hz exactly.
    let (f, cycle, stdout) = cartpole_once_line(&out);
    assert!(cycle >= 9, "{stdout}");
    // What it printed is the log's at that cycle.
    assert_cartpole_line_is_the_logs(&f, &log_of(&logs), cycle, &stdout);
}

#[test]
fn monitor_plain_follows_the_run_to_its_last_cycle() {
    let logs = scratch("plain");
    let (run, port) = start_run(&logs);
    // No --plain: its output is a pipe, not a terminal, so it prints plain lines.
    let out = monitor(port, &[]);
    assert!(run.wait_with_output().expect("wait").status.success());
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(
        !stdout.contains('\x1b'),
        "no escapes in plain mode: {stdout:?}"
    );
    let last = fields(stdout.lines().last().expect("a line"));
    // The run's 2000 cycles, every one seen (its queue held the whole run).
    assert_eq!(
        (last["cycle"].as_str(), last["lost"].as_str()),
        ("1999", "0")
    );
}

#[test]
fn monitor_refuses_another_robot_and_an_absent_server() {
    let logs = scratch("other");
    let (run, port) = start_run(&logs);
    let out = monitor(port, &["--once", "--robot", "bbot"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("serves `cartpole`, not `bbot` (--robot)"),
        "{stderr}"
    );
    // The refused monitor never subscribed: a second one lets the run go.
    let out = monitor(port, &["--once"]);
    assert!(out.status.success());
    assert!(run.wait_with_output().expect("wait").status.success());
    // Nothing listens on the port once the run is over.
    let out = monitor(port, &["--once"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot connect to 127.0.0.1:"), "{stderr}");
}

#[test]
fn ctrl_c_ends_the_monitor_cleanly_with_its_last_line() {
    let logs = scratch("sigint");
    // A long run: it waits for the monitor, then runs until this test stops it.
    let mut run = spawn_run(
        "robots/cartpole.toml",
        &logs,
        &[
            "--duration",
            "3000",
            "--live",
            "127.0.0.1:0",
            "--live-wait",
            "1",
        ],
    );
    let port = live_port(&mut run).expect("no live line");
    let mut watcher = upright()
        .args(["monitor", "--plain", "--live", &format!("127.0.0.1:{port}")])
        .stdout(Stdio::piped())
        .spawn()
        .expect("start upright monitor");
    let mut out = BufReader::new(watcher.stdout.take().expect("stdout"));
    let mut first = String::new();
    assert!(out.read_line(&mut first).expect("a line") > 0);
    let interrupt = |pid: u32| {
        let status = Command::new("kill")
            .args(["-INT", &pid.to_string()])
            .status()
            .expect("kill");
        assert!(status.success());
    };
    interrupt(watcher.id());
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut out, &mut rest).expect("the rest");
    let status = watcher.wait().expect("monitor exits");
    assert_eq!(status.code(), Some(0), "{first}{rest}");
    let last = fields(rest.lines().last().unwrap_or(&first));
    assert_eq!(last["robot"], "cartpole");
    interrupt(run.id());
    assert_eq!(run.wait().expect("run exits").code(), Some(130));
}
