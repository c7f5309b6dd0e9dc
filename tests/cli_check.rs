//! `upright check` end to end: the shipped robots' verdicts, Bbot's original 80 Hz bus refused
//! with what to change, a robot whose unstable mode no sensor sees refused, bad input exit 1.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common_cli;
use common_cli::{root, text, upright, Scratch};

fn check(args: &[&str]) -> Output {
    upright()
        .arg("check")
        .args(args)
        .output()
        .expect("run upright check")
}

/// A copy of robots/bbot.toml with each `(from, to)` replaced once, in a fresh folder.
/// The folder goes when the first of the pair is dropped.
fn edited_bbot(name: &str, edits: &[(&str, &str)]) -> (Scratch, PathBuf) {
    let dir = Scratch::new("cli-check", name);
    let mut toml = std::fs::read_to_string(root().join("robots/bbot.toml")).expect("bbot.toml");
    for (from, to) in edits {
        assert!(toml.contains(from), "bbot.toml has no `{from}`");
        toml = toml.replacen(from, to, 1);
    }
    // The robot file names its URDF beside it.
    std::fs::copy(root().join("robots/bbot.urdf"), dir.join("bbot.urdf")).expect("copy URDF");
    let path = dir.join("robot.toml");
    std::fs::write(&path, toml).expect("write robot.toml");
    (dir, path)
}

fn arg(path: &Path) -> String {
    path.display().to_string()
}

#[test]
fn the_shipped_robots_can_run_on_the_simulation() {
    for robot in ["robots/bbot.toml", "robots/doggo.toml"] {
        let out = check(&["--robot", robot]);
        let stdout = text(&out.stdout);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{robot}:\n{stdout}{}",
            text(&out.stderr)
        );
        assert!(stdout.contains("verdict: can run"), "{stdout}");
        assert!(stdout.contains("unstable open-loop mode"), "{stdout}");
        assert!(
            stdout.contains("closed-loop spectral radius 0.9"),
            "{stdout}"
        );
    }
}

#[test]
fn bbot_reports_its_unobserved_wheel_angle_and_its_push_beyond_the_pwm_limit() {
    let out = check(&["--robot", "robots/bbot.toml"]);
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("a marginal mode (mostly `wheel_angle`) is seen by no sensor"),
        "{stdout}"
    );
    // The config's 0.2 N·s push asks more than ±885 PWM of the linear design (issue #14).
    let push = stdout
        .lines()
        .find(|l| l.contains("actuator pwm_left") && l.contains("after a push of 0.2 N·s"))
        .unwrap_or_else(|| panic!("no push line:\n{stdout}"));
    assert!(push.starts_with("  warning"), "{push}");
}

#[test]
fn bbot_at_1khz_cannot_run_on_its_dynamixel_bus() {
    let out = check(&["--robot", "robots/bbot.toml", "--backend", "dynamixel"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}{stderr}", text(&out.stdout));
    assert!(stderr.contains("loop.rate_hz = 1000 Hz"), "{stderr}");
}

#[test]
fn bbots_original_bus_is_refused_with_what_to_change() {
    // The builders' setup: two wheels and four leg servos read every cycle at the XM430's
    // default 57,600 baud behind the FTDI adapter's default 16 ms latency timer, at 80 Hz; the
    // IMU was not on the servo bus.
    let (_dir, robot) = edited_bbot(
        "original",
        &[
            ("rate_hz = 1000.0", "rate_hz = 80.0"),
            ("baud = 1000000", "baud = 57600\nlatency_timer_ms = 16"),
            ("leg_ids = [3, 4]", "leg_ids = [3, 4, 5, 6]"),
            ("imu_id = 100 ", "# no IMU on the bus "),
        ],
    );
    let out = check(&["--robot", &arg(&robot), "--backend", "dynamixel"]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{stdout}{stderr}");
    assert!(
        stderr.contains("at 57600 baud, latency timer 16 ms"),
        "{stderr}"
    );
    assert!(stderr.contains("6 servos and no IMU"), "{stderr}");
    assert!(
        stderr.contains("the loop cannot run at loop.rate_hz = 80 Hz, the wire allows at most"),
        "{stderr}"
    );
    // By hand: a 20-byte Sync Write, a 20-byte Fast Sync Read and its combined reply for six
    // servos take about 24 ms at 57,600 baud (10 bits a byte); six 0.5 ms Return Delays and one
    // 16 ms latency-timer wait make about 43 ms: about 23 Hz.
    let allowed: f64 = stderr
        .split("the wire allows at most ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no rate in {stderr}"));
    assert!((20.0..26.0).contains(&allowed), "{allowed} Hz");
    assert!(
        stdout.contains("fix: set the adapter's latency timer to 1 ms"),
        "{stdout}"
    );
    assert!(
        stdout.contains("once at start, not every cycle"),
        "{stdout}"
    );
    assert!(stdout.contains("together reach 80 Hz"), "{stdout}");
    // The builders' own way out: only the wheels each cycle, at a faster link, fits 80 Hz.
    let (_dir, fixed) = edited_bbot(
        "original-fixed",
        &[
            ("rate_hz = 1000.0", "rate_hz = 80.0"),
            ("baud = 1000000", "baud = 1000000\nlatency_timer_ms = 1"),
            ("leg_ids = [3, 4]", "leg_ids = []"),
            ("imu_id = 100 ", "# no IMU on the bus "),
        ],
    );
    let out = check(&["--robot", &arg(&fixed), "--backend", "dynamixel"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stdout));
}

#[test]
fn an_unstable_mode_no_sensor_sees_is_refused() {
    // Every sensor still measured and logged, but mapped to no model state: nothing the
    // estimator reads sees the falling mode. (Unmapping pitch and pitch rate alone is not
    // enough: the wheel speeds relative to the body see the fall.)
    let unmap = |name: &str, state: usize| {
        (
            format!("name = \"{name}\"\nstate = {state}\n"),
            format!("name = \"{name}\"\n"),
        )
    };
    let edits = [
        unmap("pitch", 1),
        unmap("pitch_rate", 3),
        unmap("wheel_velocity_left", 2),
        unmap("wheel_velocity_right", 2),
    ];
    let edits: Vec<(&str, &str)> = edits
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let (_dir, robot) = edited_bbot("blind", &edits);
    let out = check(&["--robot", &arg(&robot)]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}{stderr}", text(&out.stdout));
    assert!(
        stderr.contains("observability: an unstable mode"),
        "{stderr}"
    );
    assert!(stderr.contains("is seen by no declared sensor"), "{stderr}");
}

#[test]
fn bad_link_settings_are_config_errors_with_their_line() {
    let (_dir, robot) = edited_bbot(
        "badlink",
        &[("baud = 1000000", "baud = 1000000\nreturn_delay_us = 3")],
    );
    let out = check(&["--robot", &arg(&robot)]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("key `backend.return_delay_us` = 3"),
        "{stderr}"
    );
    assert!(stderr.contains("robot.toml:"), "{stderr}");
}
