#![cfg(unix)]
//! `upright run --backend odrive --imu-port PATH`: the body IMU's Dynamixel bus given on the
//! command line instead of the file's `backend.port`. robots/doggo_imu.toml runs unedited on
//! the terminals `upright emulate --robot robots/doggo_imu.toml` prints (the two boards', then
//! the IMU bus's; the file reads no MoCap radio, so none is printed nor given), its own
//! `backend.port` (/dev/ttyUSB1) never opened; it balances through the file's push at 3 s, judged
//! as tests/doggo_imu_emulated.rs judges it (no trip, |φ| over the last second below 0.05 rad).
//! Lockstep: every reply is awaited, so nothing depends on how loaded the machine is. The flag is
//! refused, naming it and the file, for a file that declares no body IMU and for a backend other
//! than odrive.

use std::process::Output;

mod common_cli;
mod common_emulator;
use common_cli::{text, upright, Scratch};

/// The file under test.
const FILE: &str = "robots/doggo_imu.toml";
/// Largest |φ| over the last second of a run that balanced (rad): tests/doggo_imu_emulated.rs.
const SETTLED: f64 = 0.05;

/// `upright run --robot ROBOT ARGS --log DIR`.
fn run(robot: &str, args: &[&str], dir: &Scratch) -> Output {
    upright()
        .args(["run", "--robot", robot])
        .args(args)
        .arg("--log")
        .arg(dir.path())
        .output()
        .expect("run upright")
}

/// The number after `label` on the summary line starting with it, and the rest of that line.
fn figure<'a>(stdout: &'a str, label: &str) -> (f64, &'a str) {
    stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix(label))
        .and_then(|rest| {
            let rest = rest.trim_start();
            let (n, tail) = rest.split_once(' ').unwrap_or((rest, ""));
            Some((n.parse().ok()?, tail))
        })
        .unwrap_or_else(|| panic!("no `{label}` figure: {stdout}"))
}

#[test]
fn the_imu_bus_from_the_command_line_balances_through_the_push() {
    let (child, paths) = common_emulator::start_lines(&["--robot", FILE], 3);
    assert!(paths.iter().all(|p| p.starts_with("/dev/")), "{paths:?}");
    let dir = Scratch::new("cli-imu-port", "emulated");
    let out = run(
        FILE,
        &[
            "--backend",
            "odrive",
            "--port",
            &paths[0],
            "--port",
            &paths[1],
            "--imu-port",
            &paths[2],
            "--duration",
            "4",
            "--seed",
            "0",
        ],
        &dir,
    );
    let emulated = common_emulator::stop(child);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    eprintln!("{stdout}");
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout.contains(&format!(
            "on the ODrive boards at {}, {}",
            paths[0], paths[1]
        )),
        "{stdout}"
    );
    let (cycles, _) = figure(&stdout, "cycles");
    assert_eq!(cycles, 800.0, "{stdout}");
    assert!(stdout.contains(" 0 tripped cycles"), "{stdout}");
    let (_, peak_line) = figure(&stdout, "tilt peak");
    let tail: f64 = peak_line
        .rsplit_once("last second ")
        .and_then(|(_, t)| t.split_whitespace().next()?.parse().ok())
        .unwrap_or_else(|| panic!("no last-second figure: {stdout}"));
    assert!(tail < SETTLED, "last second's |φ| {tail}: {stdout}");
    let (after_push, _) = figure(&stdout, "peak after the push");
    assert!(after_push < 0.4, "under the tilt limit: {stdout}");
    // The emulator stepped its simulation once per cycle: the run went through its terminals.
    let report = text(&emulated.stderr);
    assert!(emulated.status.success(), "emulator: {report}");
    let steps: u64 = report
        .split_whitespace()
        .zip(report.split_whitespace().skip(1))
        .find_map(|(n, next)| (next == "control").then(|| n.parse().ok()).flatten())
        .unwrap_or_else(|| panic!("no periods simulated: {report}"));
    assert!((800..=802).contains(&steps), "{steps} periods: {report}");
}

#[test]
fn a_file_without_a_body_imu_refuses_the_flag_naming_the_file() {
    let dir = Scratch::new("cli-imu-port", "no-imu");
    let out = run(
        "robots/doggo.toml",
        &[
            "--backend",
            "odrive",
            "--port",
            "/dev/null",
            "--port",
            "/dev/null",
            "--imu-port",
            "/dev/null",
            "--duration",
            "1",
        ],
        &dir,
    );
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--imu-port: /dev/null: "), "{stderr}");
    assert!(
        stderr.contains("robots/doggo.toml declares no body IMU"),
        "{stderr}"
    );
    assert!(stderr.contains("backend.imu_id"), "{stderr}");
}

#[test]
fn another_backend_refuses_the_flag_naming_the_file() {
    for backend in ["sim", "dynamixel"] {
        let dir = Scratch::new("cli-imu-port", backend);
        let out = run(
            FILE,
            &[
                "--backend",
                backend,
                "--imu-port",
                "/dev/null",
                "--duration",
                "1",
            ],
            &dir,
        );
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{backend}: {stderr}");
        assert!(
            stderr.contains(&format!("--imu-port: {FILE}: ")),
            "{stderr}"
        );
        assert!(stderr.contains("only --backend odrive"), "{stderr}");
        assert!(stderr.contains(&format!("--backend {backend}")), "{stderr}");
    }
}
