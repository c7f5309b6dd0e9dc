//! An optimizing controller's `/solver` channel beyond the log: the live view advertises it
//! with the run's first solve and sends every solve, the split run's hardware node logs the
//! solves its controller node sent, and its Zenoh telemetry publishes them; `upright monitor`
//! counts them on either transport. Every count is checked against the MCAP log of the same
//! run. No timing is involved: `--live-wait 1` and `--zenoh-telemetry-wait` hold the loop
//! until the monitor has subscribed, the runs are in lockstep, and both transports deliver in
//! order over loopback TCP.

mod common_cli;
mod common_live;

use common_cli::{text, upright, Scratch};
use common_live::{fields, log_messages, spawn_run, start_live_run};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Output;

/// Bbot at 80 Hz with the constrained MPC (robots/bbot_mpc.toml).
const MPC_ROBOT: &str = "robots/bbot_mpc.toml";

fn scratch(name: &str) -> Scratch {
    Scratch::new("live-solver", name)
}

/// The monitor's last line as `key=value` fields, after checking it ended well.
fn last_line(out: &Output) -> BTreeMap<String, String> {
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout} {}", text(&out.stderr));
    fields(stdout.lines().last().expect("a monitor line"))
}

/// The run's `/solver` messages: how many, how many fell back, the last one's iterations.
fn logged_solves(logs: &Path, every: u64) -> (usize, usize, u64) {
    let solves: Vec<Value> = log_messages(logs, "/solver")
        .into_iter()
        .filter(|m| m["cycle"].as_u64().expect("cycle") % every == 0)
        .collect();
    let fallbacks = solves.iter().filter(|m| m["fallback"] == true).count();
    let last = solves.last().expect("an MPC run solves")["iterations"]
        .as_u64()
        .expect("iterations");
    (solves.len(), fallbacks, last)
}

fn solver_fields(line: &BTreeMap<String, String>) -> (usize, usize, u64) {
    let get = |key: &str| -> u64 {
        line.get(key)
            .unwrap_or_else(|| panic!("{key} in {line:?}"))
            .parse()
            .expect("a count")
    };
    (
        get("solves") as usize,
        get("fallbacks") as usize,
        get("solver_iterations"),
    )
}

/// `robot` run for `duration` s with its live view, held until `upright monitor --plain`
/// subscribed: the monitor's last line, once both ended well.
fn monitored_live_run(robot: &str, logs: &Scratch, duration: &str) -> BTreeMap<String, String> {
    let flags = [
        "--duration",
        duration,
        "--live",
        "127.0.0.1:0",
        "--live-wait",
        "1",
    ];
    let (run, port) = start_live_run(robot, logs.path(), &flags);
    let out = upright()
        .args(["monitor", "--live", &format!("127.0.0.1:{port}"), "--plain"])
        .output()
        .expect("run upright monitor");
    let run = run.wait_with_output().expect("wait for the run");
    assert!(run.status.success(), "{}", text(&run.stderr));
    last_line(&out)
}

#[test]
fn the_live_view_advertises_solver_from_the_start_and_the_monitor_counts_every_solve() {
    let logs = scratch("live");
    let line = monitored_live_run(MPC_ROBOT, &logs, "2");
    // The robot file's controller is the MPC, so /solver is in the greeting and the monitor
    // subscribed to it before the loop started: it took all 160 solves of 2 s at 80 Hz.
    let logged = logged_solves(logs.path(), 1);
    assert_eq!(logged.0, 160);
    assert_eq!(solver_fields(&line), logged, "{line:?}");
    assert_eq!(
        (line["cycle"].as_str(), line["lost"].as_str()),
        ("159", "0")
    );
}

#[test]
fn an_lqr_runs_monitor_line_has_no_solver_words() {
    let logs = scratch("lqr");
    let line = monitored_live_run("robots/cartpole.toml", &logs, "1");
    assert!(!line.contains_key("solves"), "{line:?}");
    assert!(log_messages(logs.path(), "/solver").is_empty());
}

#[test]
fn a_split_run_over_shared_memory_logs_the_solves_of_the_one_process_run() {
    let (one, split) = (scratch("inproc"), scratch("shm"));
    for (logs, transport) in [(&one, "inproc"), (&split, "shm")] {
        let out = spawn_run(
            MPC_ROBOT,
            logs.path(),
            &["--duration", "1", "--transport", transport],
        )
        .wait_with_output()
        .expect("run");
        assert!(out.status.success(), "{transport}: {}", text(&out.stderr));
    }
    // Lockstep: the controller node solves the same problems, so the hardware node's log holds
    // the same 80 solves, iteration for iteration, as the one-process run's.
    let solves = |logs: &Scratch| -> Vec<(u64, u64, bool)> {
        log_messages(logs.path(), "/solver")
            .iter()
            .map(|m| {
                let n = |k: &str| m[k].as_u64().expect(k);
                (n("cycle"), n("iterations"), m["fallback"] == true)
            })
            .collect()
    };
    let (a, b) = (solves(&one), solves(&split));
    assert_eq!(a.len(), 80);
    assert_eq!(a, b);
}

#[test]
fn the_zenoh_telemetry_publishes_the_solves_of_its_published_cycles() {
    let logs = scratch("zenoh");
    let endpoint = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        format!("tcp/127.0.0.1:{}", l.local_addr().expect("addr").port())
    };
    let run = spawn_run(
        MPC_ROBOT,
        logs.path(),
        &[
            "--duration",
            "2",
            "--transport",
            "zenoh",
            "--zenoh-listen",
            &endpoint,
            "--zenoh-telemetry-wait",
        ],
    );
    let out = upright()
        .args([
            "monitor",
            "--transport",
            "zenoh",
            "--zenoh-connect",
            &endpoint,
            "--plain",
        ])
        .output()
        .expect("run upright monitor");
    let run = run.wait_with_output().expect("wait for the run");
    assert!(run.status.success(), "{}", text(&run.stderr));
    let line = last_line(&out);
    // Every 10th cycle is published (the default): 16 of the 160 solves.
    let logged = logged_solves(logs.path(), 10);
    assert_eq!(logged.0, 16);
    assert_eq!(solver_fields(&line), logged, "{line:?}");
}
