//! Interrupting a running `upright` command the way a terminal does, without racing its start:
//! the signal is sent only once the process has installed its SIGINT/SIGTERM handler (its
//! `SigCgt` mask in /proc says so), while it is busy with work far longer than the wait.
#![allow(dead_code)]

use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Longest a test waits for anything (a broken build must fail, not hang).
const PATIENCE: Duration = Duration::from_secs(120);

/// Whether `pid` catches signal number `signal` (bit `signal - 1` of `SigCgt`).
fn catches(pid: u32, signal: u32) -> bool {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("SigCgt:"))
        .and_then(|mask| u64::from_str_radix(mask.trim(), 16).ok())
        .is_some_and(|mask| mask & (1 << (signal - 1)) != 0)
}

fn wait_with_patience(mut child: Child) -> Output {
    let start = Instant::now();
    while child.try_wait().expect("poll the child").is_none() {
        if start.elapsed() > PATIENCE {
            let _ = child.kill();
            panic!("upright did not stop within {PATIENCE:?} of the signal");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("collect the output")
}

/// Starts `upright ARGS`, waits until it catches `signal` (2 = SIGINT, 15 = SIGTERM) and has
/// been at work for `busy`, sends the signal and returns how the process ended.
pub fn interrupt(args: &[&str], signal: u32, busy: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_upright"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start upright");
    let pid = child.id();
    let start = Instant::now();
    while !catches(pid, signal) {
        if let Some(status) = child.try_wait().expect("poll the child") {
            panic!("upright ended ({status}) without ever catching signal {signal}");
        }
        assert!(
            start.elapsed() < PATIENCE,
            "upright never installed a handler for signal {signal}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(busy);
    let sent = Command::new("kill")
        .args([format!("-{signal}"), pid.to_string()])
        .status()
        .expect("run kill");
    assert!(sent.success(), "kill -{signal} {pid} failed");
    wait_with_patience(child)
}
