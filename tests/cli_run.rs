//! `upright run` end to end on the simulated Bbot: one process and two (iceoryx2) give the same
//! trajectory; killing the controller node trips the hardware node's watchdog within 3 cycles;
//! SIGINT finalizes the log; a bad config is named with its line.

use std::path::Path;
use upright::log::{read_log, LogContents};

mod common_cli;
use common_cli::running::{kill_the_controller, signal, spawn_piped, wait_for_log_growth};
use common_cli::{only_log, root, run, text, Scratch};

/// A fresh folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("cli-run", name)
}

fn column(log: &LogContents, topic: &str, field: &str) -> Vec<f64> {
    log.channels
        .get(topic)
        .unwrap_or_else(|| panic!("no {topic} channel"))
        .column(field)
        .unwrap_or_else(|| panic!("no {topic}.{field}"))
}

/// Every sensor, estimate and applied-command column of a log, in a fixed order.
fn trajectory(log: &LogContents) -> Vec<(String, Vec<f64>)> {
    let mut out = Vec::new();
    for topic in ["/sensors", "/estimate", "/command"] {
        for field in &log.channels[topic].fields {
            if topic == "/command" && field.starts_with("requested_") {
                continue; // in process: before safety; split: the controller's own screened command
            }
            out.push((format!("{topic}.{field}"), column(log, topic, field)));
        }
    }
    out
}

fn lockstep_run(robot: &str, transport: &str, dir: &Path) -> LogContents {
    let dir_arg = dir.display().to_string();
    let out = run(&[
        "run",
        "--robot",
        robot,
        "--transport",
        transport,
        "--duration",
        "1",
        "--seed",
        "3",
        "--log",
        &dir_arg,
    ]);
    assert!(
        out.status.success(),
        "{transport} run failed: {}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    read_log(&only_log(dir)).expect("readable log")
}

#[test]
fn inproc_and_shm_lockstep_runs_follow_the_same_trajectory() {
    let inproc = lockstep_run("robots/bbot.toml", "inproc", &scratch("same-inproc"));
    let shm = lockstep_run("robots/bbot.toml", "shm", &scratch("same-shm"));
    let (a, b) = (trajectory(&inproc), trajectory(&shm));
    assert_eq!(a.len(), b.len());
    assert!(
        a.len() >= 10,
        "too few columns: {:?}",
        a.iter().map(|c| &c.0).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(x.len(), 1000, "{name}: {} samples", x.len());
        assert_eq!(
            first_difference(x, y),
            None,
            "{name}: inproc and shm differ"
        );
    }
    // The comparison can tell runs apart: a slightly different start is seen in the pitch.
    let dir = scratch("same-other");
    let text = std::fs::read_to_string(root().join("robots/bbot.toml")).expect("bbot.toml");
    let tilted = dir.join("tilted.toml");
    // The robot file names its URDF beside it.
    std::fs::copy(root().join("robots/bbot.urdf"), dir.join("bbot.urdf")).expect("copy URDF");
    std::fs::write(
        &tilted,
        text.replace("initial_pitch = 0.05", "initial_pitch = 0.0501"),
    )
    .expect("write config");
    let other = lockstep_run(&tilted.display().to_string(), "inproc", &dir.join("log"));
    let c = trajectory(&other);
    assert!(
        first_difference(&a[1].1, &c[1].1).is_some(),
        "{} did not change",
        a[1].0
    );
}

/// The first sample where `x` and `y` differ, with both values.
fn first_difference(x: &[f64], y: &[f64]) -> Option<(usize, f64, f64)> {
    x.iter()
        .zip(y)
        .enumerate()
        .find(|(_, (a, b))| a != b)
        .map(|(i, (a, b))| (i, *a, *b))
}

#[test]
fn killing_the_controller_trips_the_watchdog_within_three_cycles() {
    let dir = scratch("kill");
    let killed = kill_the_controller("shm", &dir);
    let (report, trip, last) = (killed.report(), killed.trip, killed.last);
    assert!(
        !killed.status.success(),
        "the run must fail when its controller dies:\n{report}"
    );
    assert!(
        report.contains("controller node exit: signal: 9"),
        "parent did not report the kill:\n{report}"
    );
    assert!(
        trip > last && trip - last <= 3,
        "last command {last}, trip {trip}"
    );

    // The log says the same: the trip at that cycle, and the actuators off from then on.
    let log = read_log(&only_log(&dir)).expect("readable log");
    let safety = &log.channels["/safety"];
    let tripped = safety
        .messages
        .iter()
        .find(|m| m.get("tripped") == Some(&serde_json::Value::Bool(true)))
        .expect("a trip event in /safety");
    assert_eq!(tripped["cycle"].as_u64(), Some(trip));
    assert!(
        tripped["reason"]
            .as_str()
            .is_some_and(|r| r.starts_with("command_timeout")),
        "reason {:?}",
        tripped["reason"]
    );
    let cycles = column(&log, "/timing", "cycle");
    let enabled = column(&log, "/command", "enabled");
    assert!(
        enabled[..last as usize].iter().all(|&e| e == 1.0),
        "enabled before the kill"
    );
    let after: Vec<f64> = cycles
        .iter()
        .zip(&enabled)
        .filter(|(c, _)| **c >= trip as f64)
        .map(|(_, e)| *e)
        .collect();
    assert!(
        !after.is_empty() && after.iter().all(|&e| e == 0.0),
        "actuators enabled after the trip"
    );
}

/// The arguments of a real-time Bbot run of `seconds`, logging into `log_dir`.
fn realtime_bbot<'a>(seconds: &'a str, log_dir: &'a str) -> [&'a str; 9] {
    [
        "run",
        "--robot",
        "robots/bbot.toml",
        "--pace",
        "realtime",
        "--duration",
        seconds,
        "--log",
        log_dir,
    ]
}

#[test]
fn sigint_stops_a_realtime_run_and_finalizes_its_log() {
    let dir = scratch("sigint");
    let dir_arg = dir.display().to_string();
    let child = spawn_piped(&realtime_bbot("600", &dir_arg));
    wait_for_log_growth(&dir, 32 * 1024);
    signal(child.id(), "-INT");
    let out = child.wait_with_output().expect("wait");
    let stdout = text(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(130),
        "{stdout}\n{}",
        text(&out.stderr)
    );
    assert!(stdout.contains("stopped by signal"), "{stdout}");
    let printed: usize = stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix("cycles "))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no cycle count printed:\n{stdout}"));
    assert!(printed > 0 && printed < 600_000, "printed {printed} cycles");
    let log = read_log(&only_log(&dir)).expect("readable log");
    assert_eq!(log.truncated, None, "the log was not finalized");
    assert_eq!(log.channels["/timing"].messages.len(), printed);
    assert_eq!(
        log.metadata["upright.summary"]["records"],
        printed.to_string()
    );
}

#[test]
fn a_config_with_an_unknown_key_is_named_with_file_and_line() {
    let dir = scratch("badconfig");
    let good = std::fs::read_to_string(root().join("robots/bbot.toml")).expect("bbot.toml");
    let at = good
        .lines()
        .position(|l| l.starts_with("duration_s"))
        .expect("duration_s line");
    let mut lines: Vec<&str> = good.lines().collect();
    lines.insert(at + 1, "durration_s = 2.0");
    let path = dir.join("typo.toml");
    std::fs::write(&path, lines.join("\n")).expect("write config");
    let path_arg = path.display().to_string();
    for transport in ["inproc", "shm"] {
        let out = run(&["run", "--robot", &path_arg, "--transport", transport]);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{transport}: {stderr}");
        assert!(
            stderr.contains(&path_arg),
            "{transport}: file not named: {stderr}"
        );
        assert!(
            stderr.contains(&format!("line {}", at + 2)),
            "{transport}: line {} not named: {stderr}",
            at + 2
        );
        assert!(
            stderr.contains("durration_s"),
            "{transport}: key not named: {stderr}"
        );
    }
}

#[test]
fn the_controller_node_reports_a_dead_hardware_node_and_fails() {
    let dir = scratch("hwdeath");
    let dir_arg = dir.display().to_string();
    let session = format!("cli-hwdeath-{}", std::process::id());
    let hardware = spawn_piped(&[
        "node",
        "hardware",
        "--robot",
        "robots/bbot.toml",
        "--session",
        &session,
        "--duration",
        "600",
        "--log",
        &dir_arg,
    ]);
    let controller = spawn_piped(&[
        "node",
        "controller",
        "--robot",
        "robots/bbot.toml",
        "--session",
        &session,
        "--silence-timeout",
        "1",
    ]);
    wait_for_log_growth(&dir, 64 * 1024);
    signal(hardware.id(), "-KILL");
    let hw = hardware.wait_with_output().expect("wait hardware");
    assert!(!hw.status.success());
    let out = controller.wait_with_output().expect("wait controller");
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{stderr}");
    assert!(stderr.contains("lost the hardware node"), "{stderr}");
    // The cycle is named as a number (no `Some(..)`), and the loss is seen at once.
    assert!(
        stderr
            .split("after cycle ")
            .nth(1)
            .is_some_and(|rest| rest.starts_with(|c: char| c.is_ascii_digit())),
        "no last cycle named: {stderr}"
    );
    assert!(stderr.contains("hardware node gone"), "{stderr}");
}

/// `--cpus-awake` either holds the PM QoS request for the run and says so, or says why not and
/// runs anyway; without it the summary says idle CPUs may sleep.
#[test]
fn cpus_awake_is_reported_as_granted_or_refused_with_the_reason() {
    let dir = scratch("cpus-awake");
    let log = dir.to_string_lossy().into_owned();
    let base = realtime_bbot("0.2", &log);
    let plain = run(&base);
    assert!(plain.status.success(), "{}", text(&plain.stderr));
    assert!(
        text(&plain.stdout).contains("idle CPUs may sleep"),
        "{}",
        text(&plain.stdout)
    );

    let awake = run(&[&base[..], &["--cpus-awake"]].concat());
    assert!(awake.status.success(), "{}", text(&awake.stderr));
    let out = text(&awake.stdout);
    let granted = out.contains("idle CPUs held awake");
    let refused = out.contains("idle CPUs not held awake (/dev/cpu_dma_latency: ");
    assert!(
        granted != refused,
        "exactly one of granted or refused: {out}"
    );
    if refused {
        assert!(out.contains("idle CPUs may sleep"), "{out}");
    }

    // In lockstep the request is made and reported too.
    let mut lockstep = base;
    lockstep[4] = "lockstep";
    let out = run(&[&lockstep[..], &["--cpus-awake"]].concat());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("  real time            priority normal"),
        "{stdout}"
    );
}
