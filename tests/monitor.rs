//! `upright monitor` against a lockstep run's live view: the fields it prints are the run's
//! (checked against the MCAP log at the cycle it printed), another robot is refused, and the
//! plain mode follows the run to its last cycle. No timing is involved: `--live-wait 1` holds
//! the loop until the monitor has subscribed, and its queue holds the whole run.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

const UPRIGHT: &str = env!("CARGO_BIN_EXE_upright");

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("upright-monitor-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// A cart-pole run in lockstep serving its live view on a free port, held until a client
/// subscribed; returns it and the port.
fn start_run(logs: &Path) -> (Child, u16) {
    let mut child = Command::new(UPRIGHT)
        .args(["run", "--robot", "robots/cartpole.toml", "--log"])
        .arg(logs)
        .args(["--live", "127.0.0.1:0", "--live-wait", "1"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start upright run");
    let mut stderr = BufReader::new(child.stderr.take().expect("stderr"));
    let mut line = String::new();
    let mut port = None;
    while stderr.read_line(&mut line).expect("read stderr") > 0 {
        if let Some(at) = line.find("live view on ws://") {
            let addr = line[at + "live view on ws://".len()..].split(' ').next();
            port = addr.and_then(|a| a.rsplit(':').next()?.parse().ok());
            break;
        }
        line.clear();
    }
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    (child, port.expect("upright says where it listens"))
}

fn monitor(port: u16, flags: &[&str]) -> Output {
    Command::new(UPRIGHT)
        .args(["monitor", "--live", &format!("127.0.0.1:{port}")])
        .args(flags)
        .output()
        .expect("run upright monitor")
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

/// The run's log, read by upright's reader.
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

#[test]
fn monitor_once_prints_the_runs_rate_pitch_command_and_safety() {
    let logs = scratch("once");
    let (run, port) = start_run(&logs);
    let out = monitor(port, &["--once", "--robot", "cartpole"]);
    let run = run.wait_with_output().expect("wait for the run");
    assert!(run.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{stdout}");
    let f = fields(lines[0]);
    assert_eq!(f["robot"], "cartpole");
    // Lockstep: cycles per second of run time is the config's 200 Hz exactly.
    assert_eq!(f["rate_hz"], "200.0");
    assert_eq!(f["safety"], "armed");
    assert_eq!(f["lost"], "0");
    assert!(lines[0].contains(" enabled "), "{stdout}");
    let cycle = number(&f, "cycle") as usize;
    assert!(cycle >= 9, "{stdout}");
    // What it printed is the log's at that cycle.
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
fn monitor_plain_follows_the_run_to_its_last_cycle() {
    let logs = scratch("plain");
    let (run, port) = start_run(&logs);
    // No --plain: its output is a pipe, not a terminal, so it prints plain lines.
    let out = monitor(port, &[]);
    assert!(run.wait_with_output().expect("wait").status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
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
    let _ = std::fs::remove_dir_all(&logs);
}

#[test]
fn monitor_refuses_another_robot_and_an_absent_server() {
    let logs = scratch("other");
    let (run, port) = start_run(&logs);
    let out = monitor(port, &["--once", "--robot", "bbot"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("serves `cartpole`, not `bbot` (--robot)"),
        "{stderr}"
    );
    // The refused monitor never subscribed: a second one lets the run go.
    let out = monitor(port, &["--once"]);
    assert!(out.status.success());
    assert!(run.wait_with_output().expect("wait").status.success());
    let _ = std::fs::remove_dir_all(&logs);
    // Nothing listens on the port once the run is over.
    let out = monitor(port, &["--once"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot connect to 127.0.0.1:"), "{stderr}");
}

#[test]
fn ctrl_c_ends_the_monitor_cleanly_with_its_last_line() {
    let logs = scratch("sigint");
    // A long run: it waits for the monitor, then runs until this test stops it.
    let mut run = Command::new(UPRIGHT)
        .args(["run", "--robot", "robots/cartpole.toml", "--log"])
        .arg(&logs)
        .args([
            "--duration",
            "3000",
            "--live",
            "127.0.0.1:0",
            "--live-wait",
            "1",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start upright run");
    let mut stderr = BufReader::new(run.stderr.take().expect("stderr"));
    let mut line = String::new();
    let port: u16 = loop {
        line.clear();
        assert!(
            stderr.read_line(&mut line).expect("stderr") > 0,
            "no live line"
        );
        if let Some(at) = line.find("live view on ws://") {
            let addr = line[at + "live view on ws://".len()..].split(' ').next();
            break addr
                .and_then(|a| a.rsplit(':').next()?.parse().ok())
                .expect("port");
        }
    };
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    let mut watcher = Command::new(UPRIGHT)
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
    let _ = std::fs::remove_dir_all(&logs);
}
