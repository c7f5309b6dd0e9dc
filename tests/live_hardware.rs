//! The live view's parameters on the hardware node (`upright node hardware --live`, which
//! `upright run --transport shm --live` starts): its safety layer's limits and the stop latch
//! (the LQR weights are the controller node's), applied between cycles and logged; and the
//! robot file's `[live] read_only`, which makes any live server read-only whatever the command
//! line says, checked like every other key.
//!
//! The client is tests/live/foxglove_client.py on `websockets` (tests/live/run.sh installs it);
//! without it the tests that need it print why and pass, unless `UPRIGHT_REQUIRE_PEERS` is set.

mod common_cli;
mod common_live;

use common_cli::{root, text, upright, Scratch};
use common_live::{client_run, log_messages, number};
use std::path::Path;

/// A fresh folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("livehw", name)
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
    let names = common_live::offered_parameters(&client);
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
    let note = |name: &str, from_config: bool| common_live::note(&notes, name, from_config);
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
        let out = upright()
            .args(["run", "--robot", &robot, "--duration", "0.1", "--log", &log])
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
}
