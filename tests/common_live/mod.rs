//! What the live-view and monitor tests share: `upright run` started with its live view (and
//! the port it says it listens on), the independent Foxglove client (tests/live/
//! foxglove_client.py) run against it, and the run's log read back to check what the client
//! or `upright monitor` received. A test file using this declares `mod common_cli;` too.

#![allow(dead_code)] // each test file uses part of this

use crate::common_cli::python_peer::PythonPeer;
use crate::common_cli::{only_log, root, upright};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

/// The client's Python: tests/live/run.sh installs `websockets` in its venv.
const CLIENT: PythonPeer = PythonPeer {
    env: "UPRIGHT_LIVE_PYTHON",
    venv: "target/venv-live",
    imports: "websockets",
    setup: "tests/live/run.sh",
};

/// The Python that runs the client, or `None` (the test `test` prints why and passes) when it
/// cannot import `websockets`; with `UPRIGHT_REQUIRE_PEERS` set that is a failure instead.
pub fn client_ready(test: &str) -> Option<PathBuf> {
    CLIENT.ready(test)
}

/// The client's script.
pub fn client_script() -> PathBuf {
    root().join("tests/live/foxglove_client.py")
}

/// `upright run --robot ROBOT --log LOGS EXTRA...` from the repository root, its stdout and
/// stderr piped.
pub fn spawn_run(robot: &str, logs: &Path, extra: &[&str]) -> Child {
    upright()
        .args(["run", "--robot", robot, "--log"])
        .arg(logs)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start upright run")
}

/// The port `child`'s live view listens on, as its stderr says (`live view on ws://ADDR:PORT`),
/// or `None` if its stderr ends first. Its stderr is drained by a thread from then on, so the
/// run never blocks on a full pipe.
pub fn live_port(child: &mut Child) -> Option<u16> {
    const SAYS: &str = "live view on ws://";
    let mut stderr = BufReader::new(child.stderr.take().expect("stderr piped"));
    let mut line = String::new();
    let mut port = None;
    while stderr.read_line(&mut line).expect("read stderr") > 0 {
        if let Some(at) = line.find(SAYS) {
            let addr = line[at + SAYS.len()..].split(' ').next();
            port = addr.and_then(|a| a.rsplit(':').next()?.parse().ok());
            break;
        }
        line.clear();
    }
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    port
}

/// [`spawn_run`] with a `--live` among `extra`: the run and the port its live view listens on.
pub fn start_live_run(robot: &str, logs: &Path, extra: &[&str]) -> (Child, u16) {
    let mut child = spawn_run(robot, logs, extra);
    let port = live_port(&mut child).expect("upright says where it listens");
    (child, port)
}

/// The client in `mode` against a run of `robot` with `flags`, the loop held until the client
/// subscribed (`--live-wait 1`): the client's JSON and the run's output. `None` where the
/// client cannot run (see [`client_ready`]).
pub fn client_run(mode: &str, robot: &str, logs: &Path, flags: &[&str]) -> Option<(Value, Output)> {
    let python = client_ready(mode)?;
    let mut args = vec!["--live", "127.0.0.1:0", "--live-wait", "1"];
    args.extend_from_slice(flags);
    let (run, port) = start_live_run(robot, logs, &args);
    let client = Command::new(python)
        .arg(client_script())
        .args([mode, &port.to_string()])
        .output()
        .expect("run the client");
    let out = run.wait_with_output().expect("wait for upright run");
    assert!(
        client.status.success(),
        "client: {}",
        String::from_utf8_lossy(&client.stderr)
    );
    let json = serde_json::from_slice(&client.stdout).expect("client's JSON");
    Some((json, out))
}

/// The run's one log in `logs`, read by upright's reader.
pub fn log_of(logs: &Path) -> upright::log::LogContents {
    upright::log::read_log(&only_log(logs)).expect("read log")
}

/// Every message of `topic` in the run's log, as JSON (whatever the encoding of the
/// per-cycle channels).
pub fn log_messages(logs: &Path, topic: &str) -> Vec<Value> {
    log_of(logs).channels.get(topic).map_or_else(Vec::new, |c| {
        c.messages.iter().cloned().map(Value::Object).collect()
    })
}

/// A JSON number.
pub fn number(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("a number: {v}"))
}

/// The names of the parameters a client's `getParameters` reply (`client["parameters"]`)
/// listed, in its order, once the server said it offers parameters.
pub fn offered_parameters(client: &Value) -> Vec<&str> {
    assert_eq!(client["capabilities"], serde_json::json!(["parameters"]));
    client["parameters"]["parameters"]
        .as_array()
        .expect("parameters")
        .iter()
        .filter_map(|p| p["name"].as_str())
        .collect()
}

/// The run's note of the live parameter `name` in its `/parameters` messages `notes`: the
/// robot file's starting value (`from_config`) or a client's change.
pub fn note<'a>(notes: &'a [Value], name: &str, from_config: bool) -> &'a Value {
    notes
        .iter()
        .find(|n| n["name"] == name && (n["source"] == "config") == from_config)
        .unwrap_or_else(|| panic!("a note of {name} in {notes:?}"))
}

/// The `key=value` words of a monitor line (`pitch(NAME)=v` as `pitch(NAME)`).
pub fn fields(line: &str) -> BTreeMap<String, String> {
    line.split_whitespace()
        .filter_map(|w| w.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// The number a monitor line gave for `key`.
pub fn field(fields: &BTreeMap<String, String>, key: &str) -> f64 {
    fields
        .get(key)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("a number {key} in {fields:?}"))
}

/// `topic`'s `field` at `cycle` in the log.
pub fn value_at(log: &upright::log::LogContents, topic: &str, field: &str, cycle: usize) -> f64 {
    log.channels[topic]
        .column(field)
        .unwrap_or_else(|| panic!("{topic}.{field}"))[cycle]
}

/// The one line `upright monitor --once` printed (`out`) for a lockstep cart-pole run at
/// 200 Hz, checked for what any such line says: the robot, its rate (cycles per second of run
/// time: the config's exactly), the safety layer armed, nothing lost, the drive enabled.
/// Returns its fields, the cycle it is of, and the output.
pub fn cartpole_once_line(out: &Output) -> (BTreeMap<String, String>, usize, String) {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{stdout}");
    let f = fields(lines[0]);
    assert_eq!(f["robot"], "cartpole");
    assert_eq!(f["rate_hz"], "200.0");
    assert_eq!(f["safety"], "armed");
    assert_eq!(f["lost"], "0", "{stdout}");
    assert!(lines[0].contains(" enabled "), "{stdout}");
    let cycle = field(&f, "cycle") as usize;
    (f, cycle, stdout)
}

/// What a cart-pole monitor line `f` (of the output `stdout`) printed for `cycle` is the log's
/// at that cycle: its time, pole angle and applied belt current, to the digits it prints.
pub fn assert_cartpole_line_is_the_logs(
    f: &BTreeMap<String, String>,
    log: &upright::log::LogContents,
    cycle: usize,
    stdout: &str,
) {
    let t = value_at(log, "/timing", "t", cycle);
    assert!((field(f, "t") - t).abs() <= 5e-4, "{stdout}: t {t}");
    let pitch = value_at(log, "/estimate", "pole_angle", cycle);
    assert!(
        (field(f, "pitch(pole_angle)") - pitch).abs() <= 5e-6,
        "{stdout}: pole_angle {pitch}"
    );
    let applied = value_at(log, "/command", "applied_belt_current", cycle);
    assert!(
        (field(f, "belt_current") - applied).abs() <= 5e-5,
        "{stdout}: applied {applied}"
    );
}
