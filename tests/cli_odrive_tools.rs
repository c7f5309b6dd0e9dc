#![cfg(unix)]
//! `upright odrive scan|read|write|errors|probe` as a user runs them, against the emulated
//! ODrive (`upright emulate odrive`, firmware 0.5 and 0.4) on its pseudo-terminal: boards
//! found and a port without one named; endpoints read and written by name, unknown names,
//! read-only endpoints and values of the wrong type refused in words; errors injected through
//! their endpoints, decoded by name and cleared; and a probe that tells an encoder mounted the
//! other way round (`--flip-axis`) from a right one, with the fix for robots/doggo.toml, and
//! leaves the axis idle with its settings restored. Nothing here depends on timing: responses
//! get a 10 s timeout, and a probe's verdict is a sign.

mod common_signal;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};
use upright::app::odrive_probe::WATCHDOG_TIMEOUT_S;
use upright::app::odrive_probe::{MAX_CURRENT_A, MAX_DURATION_S, MAX_TRAVEL_TURNS};

const UPRIGHT: &str = env!("CARGO_BIN_EXE_upright");
/// Response timeout for the tools: generous, so a loaded machine cannot fail a test.
const TIMEOUT: [&str; 2] = ["--timeout-ms", "10000"];

/// An emulator, stopped with SIGINT when dropped.
struct Emulator {
    child: Option<Child>,
    pty: String,
}

impl Emulator {
    /// Starts `upright emulate KIND ARGS` and reads its terminal's path.
    fn start(kind: &str, args: &[&str]) -> Self {
        let mut child = Command::new(UPRIGHT)
            .args(["emulate", kind])
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the emulator");
        let mut first = String::new();
        BufReader::new(child.stdout.take().expect("stdout"))
            .read_line(&mut first)
            .expect("the emulator prints its terminal");
        let pty = first.trim().to_string();
        assert!(pty.starts_with("/dev/"), "terminal path: {pty:?}");
        Self {
            child: Some(child),
            pty,
        }
    }

    fn odrive(args: &[&str]) -> Self {
        Self::start("odrive", args)
    }

    /// Stops it; its exit and what it said.
    fn stop(mut self) -> Output {
        let child = self.child.take().expect("running");
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        child.wait_with_output().expect("the emulator exits")
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// `upright odrive ARGS`: (exit code, stdout, stderr).
fn odrive(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(UPRIGHT)
        .arg("odrive")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run upright");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `upright odrive TOOL --port PTY ARGS --timeout-ms 10000`.
fn tool(name: &str, pty: &str, args: &[&str]) -> (Option<i32>, String, String) {
    let mut all = vec![name, "--port", pty];
    all.extend_from_slice(args);
    all.extend_from_slice(&TIMEOUT);
    odrive(&all)
}

/// Messages are words, not Rust's Debug text of a struct or an enum.
fn assert_plain(message: &str) {
    for debug in ["{", "}", "Some(", "Err(", "Odrive", "Error {"] {
        assert!(!message.contains(debug), "Debug text in: {message}");
    }
}

/// The line of `report` that starts with `prefix`.
fn line<'a>(report: &'a str, prefix: &str) -> &'a str {
    report
        .lines()
        .find(|l| l.trim_start().starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starting {prefix:?} in:\n{report}"))
}

#[test]
fn scan_finds_the_board_and_says_what_failed_on_other_ports() {
    let board = Emulator::odrive(&[]);
    let missing = "/dev/upright-no-such-port";
    let (code, out, err) = odrive(&["scan", "--port", &board.pty, "--port", missing]);
    assert_eq!(code, Some(0), "{out}{err}");
    let found = line(&out, &board.pty);
    for part in [
        "ODrive v3.6",
        "firmware 0.5.6",
        "serial 3548375A3234",
        "24.00 V",
        "2 axes (axis0 IDLE, axis1 IDLE)",
    ] {
        assert!(found.contains(part), "{part:?} in {found}");
    }
    assert!(line(&out, &format!("serial port {missing}")).len() > missing.len());
    assert!(out.contains("1 ODrive(s) on 2 port(s)"), "{out}");

    // A serial device that is not an ODrive: the Dynamixel emulator never answers.
    let other = Emulator::start("dynamixel", &["--ids", "1"]);
    let (code, out, err) = odrive(&["scan", "--port", &other.pty, "--timeout-ms", "300"]);
    assert_eq!(code, Some(1), "{out}{err}");
    assert!(
        line(&out, &other.pty).contains("no ODrive answered on the native protocol"),
        "{out}"
    );
    assert!(
        err.contains(&format!("no ODrive found on {}", other.pty)),
        "{err}"
    );
    assert_plain(&out);
    assert_plain(&err);
    let (code, _, _) = odrive(&["scan", "--port", &board.pty]);
    assert_eq!(code, Some(0));
    assert!(board.stop().status.success());
}

#[test]
fn read_and_write_endpoints_by_name() {
    let board = Emulator::odrive(&[]);
    let pty = board.pty.as_str();
    let (code, out, err) = tool(
        "read",
        pty,
        &[
            "vbus_voltage",
            "axis0.encoder.pos_estimate",
            "axis1.current_state",
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("vbus_voltage = 24 (float)"), "{out}");
    assert!(
        out.contains("axis0.encoder.pos_estimate = 0 (float)"),
        "{out}"
    );
    assert!(out.contains("axis1.current_state = 1 (uint8)"), "{out}");

    let (code, out, err) = tool("write", pty, &["axis1.controller.input_torque", "-0.25"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("axis1.controller.input_torque <- -0.25 (float)"),
        "{out}"
    );
    let (_, out, _) = tool("read", pty, &["axis1.controller.input_torque"]);
    assert!(
        out.contains("axis1.controller.input_torque = -0.25 (float)"),
        "{out}"
    );

    // An unknown name is refused with the closest names the board has.
    let (code, out, err) = tool("read", pty, &["axis0.encoder.pos_estimat"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(
        err.contains(
            "unknown endpoint 'axis0.encoder.pos_estimat'; nearest: axis0.encoder.pos_estimate"
        ),
        "{err}"
    );
    // Read-only, a value too large for its type, text that is no number, a function.
    let refused = [
        (["vbus_voltage", "12"], "'vbus_voltage' is read-only"),
        (
            ["axis0.controller.config.control_mode", "300"],
            "'300' is not a value for axis0.controller.config.control_mode (uint8): expected a \
             whole number from 0 to 255",
        ),
        (
            ["axis0.controller.input_torque", "fast"],
            "'fast' is not a value for axis0.controller.input_torque (float)",
        ),
        (
            ["axis0.watchdog_feed", "1"],
            "'axis0.watchdog_feed' is a function, expected a property",
        ),
        (
            ["axis0.no_such_thing", "1"],
            "unknown endpoint 'axis0.no_such_thing'; nearest: ",
        ),
    ];
    for (args, message) in refused {
        let (code, _, err) = tool("write", pty, &args);
        assert_eq!(code, Some(1), "{args:?}");
        assert!(err.contains(message), "{args:?}: {err}");
        assert!(
            err.starts_with(&format!("upright odrive: {pty}: ")),
            "{err}"
        );
        assert_plain(&err);
    }
    let (_, out, _) = tool("read", pty, &["axis0.controller.config.control_mode"]);
    assert!(
        out.contains("control_mode = 0 (uint8)"),
        "the refused write sent nothing: {out}"
    );
    assert!(board.stop().status.success());

    // 0.4.x names the torque command differently; the suggestion comes from its own tree.
    let old = Emulator::odrive(&["--firmware", "0.4"]);
    let (code, _, err) = tool("read", &old.pty, &["axis1.controller.input_torque"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains(
            "unknown endpoint 'axis1.controller.input_torque'; nearest: axis1.controller."
        ),
        "{err}"
    );
    let (code, out, err) = tool("read", &old.pty, &["axis1.controller.current_setpoint"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("axis1.controller.current_setpoint = 0 (float)"),
        "{out}"
    );
    assert!(old.stop().status.success());
}

/// Injects errors through their endpoints, checks their names, clears them.
fn errors_round_trip(firmware: &str, cpr_error: &str) {
    let board = Emulator::odrive(&["--firmware", firmware]);
    let pty = board.pty.as_str();
    let (code, out, err) = tool("errors", pty, &[]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.ends_with("no errors\n"), "{out}");
    for (name, bits) in [
        ("axis0.error", "0x800"),
        ("axis0.motor.error", "0x8"),
        ("axis1.encoder.error", "0x2"),
        ("axis1.controller.error", "1"),
    ] {
        let (code, _, err) = tool("write", pty, &[name, bits]);
        assert_eq!(code, Some(0), "{name}: {err}");
    }
    let (code, out, err) = tool("errors", pty, &[]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        line(&out, "axis0.error").ends_with("0x800  WATCHDOG_TIMER_EXPIRED"),
        "{out}"
    );
    assert!(
        line(&out, "axis0.motor.error").ends_with("0x8  DRV_FAULT"),
        "{out}"
    );
    assert!(
        line(&out, "axis1.encoder.error").ends_with(&format!("0x2  {cpr_error}")),
        "{out}"
    );
    assert!(
        line(&out, "axis1.controller.error").ends_with("0x1  OVERSPEED"),
        "{out}"
    );
    assert!(
        line(&out, "axis1.motor.error").ends_with("0x0  none"),
        "{out}"
    );
    assert!(out.ends_with("4 error bit(s) set\n"), "{out}");
    // `read` decodes an error field too.
    let (_, out, _) = tool("read", pty, &["axis0.motor.error"]);
    assert!(out.trim_end().ends_with("= DRV_FAULT"), "{out}");

    let (code, out, err) = tool("errors", pty, &["--clear"]);
    assert_eq!(code, Some(0), "{out}{err}");
    let (before, after) = out.split_once("after clearing:\n").expect("both reports");
    assert!(before.ends_with("4 error bit(s) set\n"), "{out}");
    assert!(after.ends_with("no errors\n"), "{out}");
    let (_, out, _) = tool("errors", pty, &[]);
    assert!(out.ends_with("no errors\n"), "cleared on the board: {out}");
    assert!(board.stop().status.success());
}

#[test]
fn errors_are_decoded_by_name_and_cleared_on_firmware_0_5() {
    errors_round_trip("0.5", "CPR_POLEPAIRS_MISMATCH");
}

#[test]
fn errors_are_decoded_by_name_and_cleared_on_firmware_0_4() {
    errors_round_trip("0.4", "CPR_OUT_OF_RANGE");
}

/// What `probe` wrote to the board is all undone: idle, zero command, watchdog and control
/// mode as before.
fn assert_left_safe(pty: &str, axis: usize, command: &str, watchdog_enable: bool) {
    let mut names = vec![
        format!("axis{axis}.current_state"),
        format!("axis{axis}.controller.{command}"),
        format!("axis{axis}.config.watchdog_timeout"),
        format!("axis{axis}.controller.config.control_mode"),
    ];
    if watchdog_enable {
        names.push(format!("axis{axis}.config.enable_watchdog"));
    }
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let (code, out, err) = tool("read", pty, &names);
    assert_eq!(code, Some(0), "{err}");
    assert!(line(&out, names[0]).contains("= 1 ("), "idle: {out}");
    assert!(
        line(&out, names[1]).contains("= 0 (float)"),
        "zero command: {out}"
    );
    assert!(
        line(&out, names[2]).contains("= 0 (float)"),
        "watchdog timeout: {out}"
    );
    assert!(
        line(&out, names[3]).contains("= 0 ("),
        "control mode: {out}"
    );
    if watchdog_enable {
        assert!(
            line(&out, names[4]).contains("= false"),
            "watchdog off: {out}"
        );
    }
}

#[test]
fn probe_tells_a_flipped_encoder_and_the_fix_for_the_config() {
    let board = Emulator::odrive(&["--flip-axis", "1"]);
    let pty = board.pty.as_str();
    let probe = |axis: &str| {
        tool(
            "probe",
            pty,
            &[
                "--axis",
                axis,
                "--robot",
                "robots/doggo.toml",
                "--board",
                "0",
            ],
        )
    };
    let (code, out, err) = probe("0");
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(
        line(&out, "axis 0:").contains("command and encoder agree"),
        "{out}"
    );
    assert!(line(&out, "axis 0:").contains("+2 A (0.0800 N·m)"), "{out}");
    let verdict = line(&out, "left_knee (board 0, axis 0) in robots/doggo.toml");
    assert!(
        verdict.contains("direction = 1, encoder_direction = 1: consistent"),
        "{out}"
    );
    assert!(out.contains("axis 0 left idle with zero command"), "{out}");
    assert_left_safe(pty, 0, "input_torque", true);

    let (code, out, err) = probe("1");
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(
        line(&out, "axis 1:").contains("command and encoder DISAGREE"),
        "{out}"
    );
    let verdict = line(&out, "left_hip (board 0, axis 1) in robots/doggo.toml");
    assert!(verdict.contains("encoder_direction = 1: MISMATCH"), "{out}");
    assert!(
        out.contains("entry with name = \"left_hip\": encoder_direction = -1\n"),
        "{out}"
    );
    assert!(
        out.contains("direction = -1, encoder_direction = 1)"),
        "{out}"
    );
    assert_left_safe(pty, 1, "input_torque", true);

    assert!(board.stop().status.success());

    // Without a config: the rule for the entry (a fresh board, so nothing the first probes
    // left on axis 1 matters).
    let board = Emulator::odrive(&["--flip-axis", "1"]);
    let (code, out, _) = tool("probe", &board.pty, &["--axis", "1"]);
    assert_eq!(code, Some(0));
    assert!(
        out.contains("encoder_direction must be the opposite of direction"),
        "{out}"
    );
    assert_plain(&out);
    assert!(board.stop().status.success());
}

#[test]
fn probe_on_firmware_0_4_judges_the_mirrored_leg() {
    // Board 1 is the right leg, mounted mirrored: direction = -1, encoder_direction = -1.
    let board = Emulator::odrive(&["--firmware", "0.4", "--flip-axis", "0"]);
    let pty = board.pty.as_str();
    let (code, out, err) = tool(
        "probe",
        pty,
        &[
            "--axis",
            "0",
            "--robot",
            "robots/doggo.toml",
            "--board",
            "1",
            "--current",
            "1",
        ],
    );
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(
        line(&out, "axis 0:").contains("+1 A for"),
        "a current, no torque: {out}"
    );
    assert!(line(&out, "axis 0:").contains("DISAGREE"), "{out}");
    assert!(
        line(&out, "right_knee (board 1, axis 0)").contains("MISMATCH"),
        "{out}"
    );
    assert!(
        out.contains("name = \"right_knee\": encoder_direction = 1\n"),
        "{out}"
    );
    assert_left_safe(pty, 0, "current_setpoint", false);
    let (code, out, _) = tool(
        "probe",
        pty,
        &[
            "--axis",
            "1",
            "--robot",
            "robots/doggo.toml",
            "--board",
            "1",
        ],
    );
    assert_eq!(code, Some(0));
    assert!(
        line(&out, "right_hip (board 1, axis 1)").contains("consistent"),
        "{out}"
    );
    assert!(board.stop().status.success());
}

#[test]
fn probe_refuses_what_it_cannot_do_safely() {
    let board = Emulator::odrive(&[]);
    let pty = board.pty.as_str();
    let refused: [(&[&str], &str); 6] = [
        (&["--axis", "0", "--current", "9"], "--current 9 A: give a current above 0 and at most 5 A"),
        (&["--axis", "0", "--current", "-1"], "--current -1 A"),
        (&["--axis", "0", "--duration", "5"], "--duration 5 s: give a duration above 0 and at most 2 s"),
        (&["--axis", "2"], "axis 2: the board has 2 axes (0 to 1)"),
        (
            &["--axis", "0", "--robot", "robots/doggo.toml"],
            "is not one of backend.odrive.ports (/dev/ttyACM0, /dev/ttyACM1); say which board it is with --board N",
        ),
        (&["--axis", "0", "--robot", "robots/doggo.toml", "--board", "2"], "--board 2: backend.odrive.ports has 2 board(s)"),
    ];
    for (args, message) in refused {
        let (code, _, err) = tool("probe", pty, args);
        assert_eq!(code, Some(1), "{args:?}");
        assert!(err.contains(message), "{args:?}: {err}");
        assert_plain(&err);
    }
    // Errors latched: refused before anything is written.
    let (code, _, _) = tool("write", pty, &["axis0.error", "0x800"]);
    assert_eq!(code, Some(0));
    let (code, _, err) = tool("probe", pty, &["--axis", "0"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("axis 0 has errors latched (WATCHDOG_TIMER_EXPIRED); clear them first"),
        "{err}"
    );
    // An axis something else drives: refused, and left as it was.
    let (code, _, _) = tool("write", pty, &["axis1.requested_state", "8"]);
    assert_eq!(code, Some(0));
    let (code, _, err) = tool("probe", pty, &["--axis", "1"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("axis 1 is in CLOSED_LOOP_CONTROL, not IDLE"),
        "{err}"
    );
    let (_, out, _) = tool("read", pty, &["axis1.current_state"]);
    assert!(out.contains("axis1.current_state = 8"), "{out}");
    assert!(board.stop().status.success());
}

#[test]
fn a_signal_stops_the_probe_with_the_axis_safe() {
    let board = Emulator::odrive(&[]);
    // Sent once the probe catches SIGINT, long before its 2 s pulse could end.
    let out = common_signal::interrupt(
        &[
            "odrive",
            "probe",
            "--port",
            &board.pty,
            "--axis",
            "0",
            "--duration",
            "2",
            "--current",
            "0.05",
            "--timeout-ms",
            "10000",
        ],
        2,
        std::time::Duration::ZERO,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("stopped by a signal; axis 0 is idle with zero command"),
        "{err}"
    );
    assert_left_safe(&board.pty, 0, "input_torque", true);
    assert!(board.stop().status.success());
}

#[test]
fn every_subcommand_has_an_example_and_probe_states_its_limits() {
    for name in ["scan", "read", "write", "errors", "probe"] {
        let (code, out, _) = odrive(&[name, "--help"]);
        assert_eq!(code, Some(0));
        assert!(
            out.contains(&format!("Example: upright odrive {name}")),
            "{out}"
        );
    }
    let (_, help, _) = odrive(&["probe", "--help"]);
    // The help text spells the limits out; it must say what the code enforces.
    for limit in [
        format!("at most {MAX_CURRENT_A} A"),
        format!("at most {MAX_DURATION_S} s"),
        format!("turned {MAX_TRAVEL_TURNS} turn"),
        format!("watchdog is set to {WATCHDOG_TIMEOUT_S} s"),
    ] {
        assert!(help.contains(&limit), "{limit:?} in {help}");
    }
}
