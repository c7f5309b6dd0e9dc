//! An `upright` process the test talks to while it runs: started with its output piped, read
//! line by line until it says something, signalled, and watched until its log grows.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Longest a test waits for a running process's log to grow: only a bound on a hung run.
const PATIENCE: Duration = Duration::from_secs(120);

/// `upright ARGS` started from the repository root, its stdout and stderr piped.
pub fn spawn_piped(args: &[&str]) -> Child {
    super::upright()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn upright")
}

/// Reads `lines` until one starts with `prefix`; returns the rest of that line.
pub fn read_until(lines: &mut impl Iterator<Item = String>, prefix: &str) -> String {
    for line in lines.by_ref() {
        if let Some(rest) = line.strip_prefix(prefix) {
            return rest.to_string();
        }
    }
    panic!("stdout ended before a line starting with {prefix:?}");
}

/// Sends `sig` (`-KILL`, `-INT`, …) to process `pid`.
pub fn signal(pid: u32, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .expect("kill");
    assert!(ok.success(), "kill {sig} {pid} failed");
}

/// Waits until a file in `dir` holds more than `bytes`: the loop is running and logging.
pub fn wait_for_log_growth(dir: &Path, bytes: u64) {
    let until = Instant::now() + PATIENCE;
    while Instant::now() < until {
        let size = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| e.metadata().ok())
            .map(|m| m.len())
            .max()
            .unwrap_or(0);
        if size > bytes {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("no log grew past {bytes} bytes in {}", dir.display());
}
