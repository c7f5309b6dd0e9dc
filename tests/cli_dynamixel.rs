#![cfg(unix)]
//! `upright emulate dynamixel --physics bbot` and `upright run --backend dynamixel` as a user
//! runs them, two processes on one pseudo-terminal: the run balances the simulated Bbot through
//! Protocol 2.0 bytes, through the push at 3 s (6 s runs: the last second is the settled tail), and the emulator stops cleanly on SIGINT.

use std::process::{Child, Output};

mod common_cli;
mod common_emulator;

use common_cli::{run, text, Scratch};

/// Starts `upright emulate dynamixel ARGS`; returns it and its terminal's path.
fn emulator(args: &[&str]) -> (Child, String) {
    common_emulator::start(&[&["dynamixel"], args].concat())
}

/// SIGINT to the emulator, and what it said.
fn stop(child: Child) -> Output {
    common_emulator::stop(child)
}

/// `upright ARGS`: whether it succeeded, stdout, stderr.
fn upright(args: &[&str]) -> (bool, String, String) {
    let out = run(args);
    (out.status.success(), text(&out.stdout), text(&out.stderr))
}

#[test]
fn scan_read_write_find_and_address_the_servos() {
    let (child, pty) = emulator(&["--ids", "1,2,7"]);
    // A generous margin so that a loaded machine cannot hide a servo (200 ms once did, under
    // stress-ng on both cores); IDs 0..=7 keep the five unanswered pings short enough.
    let (ok, out, err) = upright(&[
        "dynamixel",
        "scan",
        "--port",
        &pty,
        "--baud",
        "1000000",
        "--max-id",
        "7",
        "--timeout-ms",
        "1000",
    ]);
    assert!(ok, "{err}");
    for id in [1, 2, 7] {
        assert!(out.contains(&format!("ID {id:>3}  model 1030")), "{out}");
    }
    assert!(out.contains("3 device(s)"), "{out}");
    let read = |item: &str| upright(&["dynamixel", "read", "--port", &pty, "--id", "7", item]);
    let (ok, out, err) = read("Model Number");
    assert!(ok && out.contains("Model Number = 1030"), "{out}{err}");
    let (ok, _, err) = upright(&[
        "dynamixel",
        "write",
        "--port",
        &pty,
        "--id",
        "7",
        "LED",
        "1",
    ]);
    assert!(ok, "{err}");
    let (ok, out, err) = read("LED");
    assert!(ok && out.contains("LED = 1"), "{out}{err}");
    let (ok, _, err) = upright(&[
        "dynamixel",
        "write",
        "--port",
        &pty,
        "--id",
        "7",
        "Goal PWM",
        "900",
    ]);
    assert!(!ok && err.contains("outside -885..=885"), "{err}");
    let (ok, _, err) = read("No Such Item");
    assert!(!ok && err.contains("No Such Item"), "{err}");
    assert!(stop(child).status.success());
}

#[test]
fn probe_reports_each_wheel_direction() {
    let (child, pty) = emulator(&["--physics", "bbot", "--robot", "robots/bbot.toml"]);
    let (ok, out, err) = upright(&[
        "dynamixel",
        "probe",
        "--robot",
        "robots/bbot.toml",
        "--port",
        &pty,
    ]);
    assert!(ok, "{err}");
    for id in [1, 2] {
        let line = out
            .lines()
            .find(|l| l.starts_with(&format!("ID {id:>3}:")))
            .unwrap_or_else(|| panic!("no line for ID {id}: {out}"));
        assert!(line.contains("turned the encoder forward"), "{line}");
        assert!(line.contains("command and encoder agree"), "{line}");
    }
    assert!(stop(child).status.success());
}

#[test]
fn run_balances_the_emulated_bbot_over_the_protocol() {
    let (emulator, pty) = emulator(&["--physics", "bbot", "--robot", "robots/bbot.toml"]);
    let logs = Scratch::new("cli-dxl", "run");
    let run = common_cli::upright()
        .args([
            "run",
            "--robot",
            "robots/bbot.toml",
            "--backend",
            "dynamixel",
            "--port",
            &pty,
        ])
        .args(["--duration", "6", "--log"])
        .arg(&logs)
        .output()
        .expect("run upright");
    let emulated = stop(emulator);
    let (stdout, stderr) = (text(&run.stdout), text(&run.stderr));
    assert!(run.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("on the Dynamixel bus at /dev/"), "{stdout}");
    assert!(stdout.contains("6000 in"), "all cycles ran: {stdout}");
    assert!(stdout.contains("recovered            yes"), "{stdout}");
    assert!(stdout.contains("0 tripped cycles"), "{stdout}");
    let peak: f64 = stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix("peak after the push"))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .expect("a peak after the push");
    assert!(peak > 0.01, "the emulator applied the push: peak {peak}");
    let emulator_err = text(&emulated.stderr);
    assert!(emulated.status.success(), "{emulator_err}");
    assert!(
        emulator_err.contains("6001 control periods simulated"),
        "{emulator_err}"
    );
}
