#![cfg(unix)]
//! `upright emulate odrive` as a user starts it: a plain board answers this crate's client
//! over its pseudo-terminal (the JSON downloaded, a property read), and `--physics doggo`
//! prints Doggo's two boards and its MoCap stream and stops cleanly on SIGINT.

use std::process::{Child, Command, Output};
use std::time::Duration;
use upright_drivers::odrive::serial_transport::DEFAULT_BAUD_RATE;
use upright_drivers::odrive::{Client, ClientConfig, Framing, SerialTransport, Value};

mod common_emulator;

const UPRIGHT: &str = env!("CARGO_BIN_EXE_upright");

/// Starts `upright emulate odrive ARGS` and reads `lines` terminal paths.
fn emulator(args: &[&str], lines: usize) -> (Child, Vec<String>) {
    common_emulator::start_lines(&[&["odrive"], args].concat(), lines)
}

fn stop(child: Child) -> Output {
    common_emulator::stop(child)
}

#[test]
fn a_plain_board_answers_the_client() {
    let (child, paths) = emulator(&["--firmware", "0.4"], 1);
    let transport = SerialTransport::open(&paths[0], DEFAULT_BAUD_RATE).expect("open the pty");
    let mut client = Client::new(
        transport,
        ClientConfig {
            response_timeout: Duration::from_secs(5),
            ..ClientConfig::new(Framing::Stream)
        },
    );
    client.connect().expect("the JSON downloads");
    let value = client.read("vbus_voltage").expect("a property reads");
    assert!(matches!(value, Value::Float(v) if v > 0.0), "{value:?}");
    assert!(
        client.read("axis0.controller.input_torque").is_err(),
        "0.4 naming"
    );
    let out = stop(child);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn doggo_physics_prints_two_boards_and_the_mocap_stream() {
    let (child, paths) = emulator(&["--physics", "doggo", "--robot", "robots/doggo.toml"], 3);
    for path in &paths {
        assert!(path.starts_with("/dev/"), "{paths:?}");
    }
    assert_ne!(paths[0], paths[1]);
    let out = stop(child);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("control periods simulated"), "{stderr}");
}

#[test]
fn bad_arguments_are_errors() {
    let out = Command::new(UPRIGHT)
        .args(["emulate", "odrive", "--firmware", "0.9"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--firmware"));
}
