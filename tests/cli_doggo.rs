#![cfg(unix)]
//! `upright run --robot robots/doggo.toml` as a user runs it: on the simulation in process,
//! and on the ODrive boards and MoCap radio of `upright emulate odrive --physics doggo` over
//! their pseudo-terminals (2 % of MoCap packets lost, no latency: see tests/doggo_odrive_e2e.rs
//! for why). Both start from the config's initial body angle with the controller the config
//! designs, and must balance: all cycles run, the safety layer never trips, the last second
//! settles. What Doggo cannot run (`--transport shm`, a wrong number of `--port`s) is refused
//! with the flag named. Timing is printed, never asserted.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};

mod common_cli;
use common_cli::{upright, Scratch};

/// `upright run --robot robots/doggo.toml ARGS --log DIR`, DIR removed afterwards.
fn run_doggo(args: &[&str], log: &str) -> Output {
    let dir = Scratch::new("cli-doggo", log);
    upright()
        .args(["run", "--robot", "robots/doggo.toml"])
        .args(args)
        .arg("--log")
        .arg(&dir)
        .output()
        .expect("run upright")
}

/// The number after `label` on the summary line starting with it.
fn figure(stdout: &str, label: &str) -> f64 {
    stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix(label))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no `{label}` figure: {stdout}"))
}

/// Checks a 3 s run balanced: 600 cycles, no trip, settled.
fn assert_balanced(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("{stdout}");
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("Doggo, "), "{stdout}");
    assert!(stdout.contains("cycles               600 in"), "{stdout}");
    assert!(stdout.contains("recovered            yes"), "{stdout}");
    assert!(stdout.contains(" 0 tripped cycles"), "{stdout}");
    let peak = figure(&stdout, "tilt peak");
    assert!(peak < 0.15, "body angle stays bounded: {peak}");
    stdout
}

/// Starts `upright emulate odrive --physics doggo` and reads its three terminals.
fn emulator() -> (Child, Vec<String>) {
    let mut child = upright()
        .args(["emulate", "odrive", "--physics", "doggo"])
        .args(["--robot", "robots/doggo.toml"])
        .args(["--mocap-latency", "0", "--mocap-loss", "0.02"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the emulator");
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
    let paths = (0..3)
        .map(|_| {
            let mut line = String::new();
            stdout.read_line(&mut line).expect("a terminal path");
            line.trim().to_string()
        })
        .collect();
    (child, paths)
}

fn interrupt(child: Child) -> Output {
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill -INT");
    assert!(status.success());
    child.wait_with_output().expect("the emulator exits")
}

#[test]
fn doggo_balances_on_the_simulation() {
    let out = run_doggo(&["--duration", "3"], "sim");
    let stdout = assert_balanced(&out);
    assert!(stdout.contains("Doggo, simulated"), "{stdout}");
}

#[test]
fn doggo_balances_on_the_emulated_odrives_and_mocap() {
    let (child, paths) = emulator();
    assert!(paths.iter().all(|p| p.starts_with("/dev/")), "{paths:?}");
    let out = run_doggo(
        &[
            "--backend",
            "odrive",
            "--port",
            &paths[0],
            "--port",
            &paths[1],
            "--mocap-port",
            &paths[2],
            // The emulator shares two cores with builds: a slow reply must not read as lost.
            "--reply-timeout-ms",
            "2000",
            "--duration",
            "3",
        ],
        "odrive",
    );
    let emulated = interrupt(child);
    let stdout = assert_balanced(&out);
    assert!(
        stdout.contains(&format!(
            "on the ODrive boards at {}, {}",
            paths[0], paths[1]
        )),
        "{stdout}"
    );
    let report = String::from_utf8_lossy(&emulated.stderr);
    assert!(emulated.status.success(), "emulator: {report}");
    assert!(report.contains("control periods simulated"), "{report}");
}

#[test]
fn doggo_balances_over_shared_memory_exactly_as_in_one_process() {
    let inproc = run_doggo(&["--duration", "3"], "inproc-3s");
    let shm = run_doggo(&["--transport", "shm", "--duration", "3"], "shm");
    let (one, two) = (
        String::from_utf8_lossy(&inproc.stdout),
        String::from_utf8_lossy(&shm.stdout),
    );
    assert_eq!(
        shm.status.code(),
        Some(0),
        "{two}{}",
        String::from_utf8_lossy(&shm.stderr)
    );
    assert!(
        two.contains("0 commands ignored, 0 tripped cycles"),
        "{two}"
    );
    // Lockstep over iceoryx2 is the same loop on the same simulation: the same figures.
    for label in ["tilt RMS", "tilt peak"] {
        assert_eq!(
            figure(&one, label),
            figure(&two, label),
            "{label}:\n{one}\n{two}"
        );
    }
}

#[test]
fn one_port_for_two_boards_names_the_flag() {
    let out = run_doggo(
        &[
            "--backend",
            "odrive",
            "--port",
            "/dev/null",
            "--duration",
            "1",
        ],
        "ports",
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--port: 1 given"), "{stderr}");
    assert!(stderr.contains("2 ODrive boards"), "{stderr}");
}

#[test]
fn a_mocap_port_without_the_odrive_backend_names_the_flag() {
    let out = run_doggo(&["--mocap-port", "/dev/null", "--duration", "1"], "mocap");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--mocap-port"), "{stderr}");
}
