//! `upright run` on bad configs and arguments: each fails at once with exit 1 and a message that
//! names the file, the line and the key (or the flag) in words; a run that did no work does not
//! exit 0.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common_cli;
use common_cli::{root, text, Scratch};

/// A fresh folder for one test, removed when the test ends.
fn scratch(name: &str) -> Scratch {
    Scratch::new("cli-config", name)
}

/// Runs `upright args…`; a run still going after two minutes is killed and fails the test (it
/// hung: before the fix, `rate_hz = 1e9` settled for hours).
fn run(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_upright"))
        .current_dir(root())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn upright");
    let until = Instant::now() + Duration::from_secs(120);
    while child.try_wait().expect("wait").is_none() {
        if Instant::now() > until {
            let _ = child.kill();
            let out = child.wait_with_output().expect("wait");
            panic!(
                "upright {args:?} hung; killed. stdout:\n{}",
                String::from_utf8_lossy(&out.stdout)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

/// The line (from 1) of robots/bbot.toml where `text` first appears.
fn bbot_line(text: &str) -> usize {
    let good = std::fs::read_to_string(root().join("robots/bbot.toml")).expect("bbot.toml");
    let at = good.find(text).expect("in bbot.toml");
    good[..at].lines().count() + usize::from(good[..at].ends_with('\n'))
}

/// `robots/bbot.toml` with its first `from` replaced by `to`, written into `dir`.
fn edited_bbot(dir: &Path, from: &str, to: &str) -> String {
    let good = std::fs::read_to_string(root().join("robots/bbot.toml")).expect("bbot.toml");
    assert!(good.contains(from), "bbot.toml has no {from:?}");
    // The robot file names its URDF beside it.
    std::fs::copy(root().join("robots/bbot.urdf"), dir.join("bbot.urdf")).expect("copy URDF");
    let path = dir.join("edited.toml");
    std::fs::write(&path, good.replacen(from, to, 1)).expect("write config");
    path.display().to_string()
}

#[test]
fn a_rate_too_high_to_simulate_is_refused_at_its_line_instead_of_settling_for_hours() {
    let dir = scratch("rate");
    let log = dir.join("log").display().to_string();
    for rate in ["1e9", "1e300"] {
        let robot = edited_bbot(&dir, "rate_hz = 1000.0", &format!("rate_hz = {rate}"));
        let out = run(&["run", "--robot", &robot, "--duration", "1", "--log", &log]);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{rate}: {stderr}");
        assert!(
            stderr.contains(&format!(
                "{robot}:{}: key `loop.rate_hz` = {rate}: expected",
                bbot_line("rate_hz = 1000.0")
            )),
            "{rate}: {stderr}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unusable_limits_are_named_by_file_line_and_key_not_by_debug_text() {
    let dir = scratch("limits");
    let log = dir.join("log").display().to_string();
    let cases = [
        ("limit = 885.0", "limit = nan", "actuators.pwm_left.limit"),
        ("tilt_limit = 0.6", "tilt_limit = -0.6", "safety.tilt_limit"),
        ("scale = 1.0", "scale = nan", "actuators.pwm_left.scale"),
    ];
    for (from, to, key) in cases {
        let line = bbot_line(from);
        let robot = edited_bbot(&dir, from, to);
        let out = run(&["run", "--robot", &robot, "--log", &log]);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{to}: {stderr}");
        assert!(
            stderr.contains(&format!("{robot}:{line}: key `{key}` = ")),
            "{to}: {stderr}"
        );
        for debug in ["EmptyCommandWindow", "BadTilt", "{ "] {
            assert!(!stderr.contains(debug), "{to}: {stderr}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_log_directory_that_is_a_file_is_named_as_such() {
    let dir = scratch("logfile");
    let file = dir.join("not-a-dir");
    std::fs::write(&file, b"x").expect("write file");
    let file_arg = file.display().to_string();
    let out = run(&[
        "run",
        "--robot",
        "robots/bbot.toml",
        "--duration",
        "0.01",
        "--log",
        &file_arg,
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "--log {file_arg}: {file_arg} is a file, expected a directory"
        )),
        "{stderr}"
    );
    assert!(!stderr.contains("os error"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_duration_of_no_cycle_is_refused() {
    let out = run(&["run", "--robot", "robots/bbot.toml", "--duration", "0.0001"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("--duration: 0.0001: expected at least one cycle"),
        "{stderr}"
    );
}

/// Starting tilted past the tilt cutoff (0.7 rad, cutoff 0.6) trips the safety layer on the
/// first cycle, and it latches: the robot is never driven, and the run must not exit 0.
#[test]
fn a_run_tripped_on_every_cycle_exits_non_zero_and_says_why() {
    let dir = scratch("tripped");
    let log = dir.join("log").display().to_string();
    let robot = edited_bbot(&dir, "initial_pitch = 0.05", "initial_pitch = 0.7");
    let out = run(&["run", "--robot", &robot, "--duration", "0.2", "--log", &log]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(1), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("safety events        200 tripped cycles"),
        "{stdout}"
    );
    assert!(
        stderr.contains("upright run: the safety layer was tripped on all 200 cycles"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The same over shared memory: the hardware node counts its tripped cycles and fails the run.
#[test]
fn a_two_process_run_tripped_on_every_cycle_exits_non_zero_and_says_why() {
    let dir = scratch("tripped-shm");
    let log = dir.join("log").display().to_string();
    let robot = edited_bbot(&dir, "initial_pitch = 0.05", "initial_pitch = 0.7");
    let out = run(&[
        "run",
        "--robot",
        &robot,
        "--transport",
        "shm",
        "--duration",
        "0.2",
        "--log",
        &log,
    ]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(1), "{stdout}\n{stderr}");
    assert!(stdout.contains("200 tripped cycles"), "{stdout}");
    assert!(
        stderr.contains("upright node hardware: the safety layer was tripped on all 200 cycles"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The banner names the transport and pace as the flags spell them, not as Rust Debug text.
#[test]
fn the_banner_names_transport_and_pace_as_the_flags_do() {
    let dir = scratch("banner");
    let log = dir.display().to_string();
    let out = run(&[
        "run",
        "--robot",
        "robots/bbot.toml",
        "--duration",
        "0.01",
        "--log",
        &log,
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", text(&out.stderr));
    assert!(
        stdout.contains(", inproc transport, lockstep pace, "),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
