//! The live view's parameters on the hardware node (`upright node hardware --live`, which
//! `upright run --transport shm --live` starts): its safety layer's limits and the stop latch
//! (the LQR weights are the controller node's), applied between cycles and logged; and the
//! robot file's `[live] read_only`, which makes any live server read-only whatever the command
//! line says, checked like every other key.
//!
//! The client is tests/live/foxglove_client.py on `websockets` (tests/live/run.sh installs it);
//! without it the tests that need it print why and pass, unless `UPRIGHT_REQUIRE_PEERS` is set.

use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

const UPRIGHT: &str = env!("CARGO_BIN_EXE_upright");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("UPRIGHT_LIVE_PYTHON") {
        return p.into();
    }
    let venv = root().join("target/venv-live/bin/python");
    if venv.exists() {
        venv
    } else {
        "python3".into()
    }
}

/// The Python that runs the client, or a skip (a failure when peers are required).
fn client_ready(test: &str) -> Option<PathBuf> {
    let python = python();
    let ok = Command::new(&python)
        .args(["-c", "import websockets"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("UPRIGHT_REQUIRE_PEERS").is_none(),
            "UPRIGHT_REQUIRE_PEERS is set but {} cannot import websockets",
            python.display()
        );
        eprintln!(
            "SKIPPED {test}: {} cannot import websockets; run tests/live/run.sh",
            python.display()
        );
        return None;
    }
    Some(python)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("upright-livehw-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `upright run --robot robot` with `extra` flags (a `--live` among them) in lockstep; returns
/// it and the port its live view listens on. Its stderr is drained by a thread from then on.
fn start_run(robot: &str, logs: &Path, extra: &[&str]) -> (Child, u16) {
    let mut child = Command::new(UPRIGHT)
        .args(["run", "--robot", robot, "--log"])
        .arg(logs)
        .args(extra)
        .current_dir(root())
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

/// The client in `mode` against a run of `robot` with `flags`, held until the client
/// subscribed (`--live-wait 1`): the client's JSON and the run's output.
fn client_run(mode: &str, robot: &str, logs: &Path, flags: &[&str]) -> Option<(Value, Output)> {
    let python = client_ready(mode)?;
    let mut args = vec!["--live", "127.0.0.1:0", "--live-wait", "1"];
    args.extend_from_slice(flags);
    let (run, port) = start_run(robot, logs, &args);
    let client = Command::new(python)
        .arg(root().join("tests/live/foxglove_client.py"))
        .args([mode, &port.to_string()])
        .output()
        .expect("run the client");
    let out = run.wait_with_output().expect("wait for upright run");
    assert!(client.status.success(), "client: {}", text(&client.stderr));
    let json = serde_json::from_slice(&client.stdout).expect("client's JSON");
    Some((json, out))
}

/// Every message of `topic` in the run's log, as JSON.
fn log_messages(logs: &Path, topic: &str) -> Vec<Value> {
    let file = std::fs::read_dir(logs)
        .expect("log dir")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "mcap"))
        .expect("one log file");
    let contents = upright::log::read_log(&file).expect("read log");
    contents.channels.get(topic).map_or_else(Vec::new, |c| {
        c.messages.iter().cloned().map(Value::Object).collect()
    })
}

fn number(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("a number: {v}"))
}

#[test]
fn a_hardware_node_serves_its_limits_and_stop_and_applies_them_between_cycles() {
    let logs = scratch("tune");
    // Two processes over shared memory, 600,000 cycles: the client's stop ends it long before.
    let flags = ["--transport", "shm", "--duration", "3000"];
    let Some((client, out)) = client_run("hwtune", "robots/cartpole.toml", &logs, &flags) else {
        return;
    };
    let stdout = text(&out.stdout);
    assert_eq!(client["capabilities"], serde_json::json!(["parameters"]));
    let names: Vec<&str> = client["parameters"]["parameters"]
        .as_array()
        .expect("parameters")
        .iter()
        .filter_map(|p| p["name"].as_str())
        .collect();
    assert_eq!(
        names,
        ["safety.tilt_limit", "actuators.belt_current.limit", "stop"]
    );
    let refused = client["weight"]["message"].as_str().expect("a refusal");
    assert!(
        refused.contains("no parameter `lqr.q_diag[0]`"),
        "{refused}"
    );
    assert_eq!(client["set"]["parameters"][0]["value"], 0.5);
    assert_eq!(client["stop"]["parameters"][0]["value"], true);

    // The hardware node exits 5 (the stop latch), and so does the run; the controller ends
    // cleanly on the last state.
    assert_eq!(out.status.code(), Some(5), "{stdout}");
    assert!(
        stdout.contains("hardware node exit: exit status: 5"),
        "{stdout}"
    );
    assert!(
        stdout.contains("controller node exit: exit status: 0"),
        "{stdout}"
    );

    let notes = log_messages(&logs, "/parameters");
    let note = |name: &str, from_config: bool| {
        notes
            .iter()
            .find(|n| n["name"] == name && (n["source"] == "config") == from_config)
            .unwrap_or_else(|| panic!("a note of {name} in {notes:?}"))
    };
    let initial = note("actuators.belt_current.limit", true);
    assert_eq!(number(&initial["cycle"]), 0.0);
    let file_limit = number(&initial["value"]);
    let changed = note("actuators.belt_current.limit", false);
    let (c, stop) = (number(&changed["cycle"]) as usize, note("stop", false));
    assert_eq!(
        (number(&changed["value"]), number(&changed["previous"])),
        (0.5, file_limit)
    );
    assert!(file_limit > 0.5, "the change tightens: {file_limit}");
    let s = number(&stop["cycle"]) as usize;
    assert!(c >= 1 && s >= c, "change at {c}, stop at {s}");
    // From the change's cycle on, no applied command exceeds the new bound; the run's last
    // cycle is the stop's.
    let commands = log_messages(&logs, "/command");
    assert_eq!(commands.len(), s + 1, "the run ends with the stop's cycle");
    for (k, u) in commands.iter().enumerate().skip(c) {
        let applied = number(&u["applied_belt_current"]);
        assert!(applied.abs() <= 0.5 + 1e-12, "cycle {k}: {applied}");
    }
    let safety = log_messages(&logs, "/safety");
    let last = safety.last().expect("a safety message");
    assert_eq!(
        (number(&last["cycle"]) as usize, &last["reason"]),
        (s, &"estop".into())
    );
    let _ = std::fs::remove_dir_all(&logs);
}

/// `robots/cartpole.toml` with `extra` appended (its URDF copied beside it), in `dir`.
fn cartpole_with(dir: &Path, extra: &str) -> (String, usize) {
    let good = std::fs::read_to_string(root().join("robots/cartpole.toml")).expect("toml");
    std::fs::copy(
        root().join("robots/cartpole.urdf"),
        dir.join("cartpole.urdf"),
    )
    .expect("copy URDF");
    let path = dir.join("cartpole_live.toml");
    let text = format!("{}\n{extra}", good.trim_end());
    // The line of `extra`'s second line (its first key).
    let line = good.trim_end().lines().count() + 2;
    std::fs::write(&path, text).expect("write");
    (path.display().to_string(), line)
}

#[test]
fn the_robot_files_live_read_only_makes_any_live_server_read_only() {
    let dir = scratch("readonly");
    let (robot, _) = cartpole_with(&dir, "[live]\nread_only = true\n");
    // In one process and on the hardware node of two, without --live-read-only.
    for transport in ["inproc", "shm"] {
        let logs = dir.join(format!("log-{transport}"));
        let flags = ["--transport", transport];
        let Some((client, out)) = client_run("readonly", &robot, &logs, &flags) else {
            return;
        };
        assert_eq!(client["capabilities"], serde_json::json!([]), "{transport}");
        for reply in [&client["get"], &client["set"]] {
            assert_eq!(
                (&reply["op"], &reply["level"]),
                (&"status".into(), &2.into())
            );
            let message = reply["message"].as_str().expect("message");
            assert!(message.contains("[live] read_only = true"), "{message}");
        }
        // The stop the client asked for was refused: the run went its whole length.
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stdout));
        assert_eq!(log_messages(&logs, "/timing").len(), 2000, "{transport}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_live_key_or_value_is_named_by_file_and_line() {
    let dir = scratch("badkey");
    let log = dir.join("log").display().to_string();
    for (extra, expected) in [
        (
            "[live]\nread_onyl = true\n",
            "unknown field `read_onyl`, expected `read_only`",
        ),
        (
            "[live]\nread_only = 1\n",
            "invalid type: integer `1`, expected a boolean",
        ),
    ] {
        let (robot, line) = cartpole_with(&dir, extra);
        let out = Command::new(UPRIGHT)
            .args(["run", "--robot", &robot, "--duration", "0.1", "--log", &log])
            .current_dir(root())
            .output()
            .expect("run");
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{extra}: {stderr}");
        assert!(
            stderr.contains(&format!("{robot}: TOML parse error at line {line}")),
            "{extra}: {stderr}"
        );
        assert!(stderr.contains(expected), "{extra}: {stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
