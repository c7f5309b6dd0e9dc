//! An `upright` process the test talks to while it runs: started with its output piped, read
//! line by line until it says something, signalled, and watched until its log grows; and the
//! split run whose controller node is killed under it.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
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

/// What a split run said once its controller node was killed.
pub struct KilledController {
    /// How the run (the parent of both nodes) ended.
    pub status: ExitStatus,
    /// Its stdout after the kill, line by line.
    pub lines: Vec<String>,
    /// The cycle the hardware node's watchdog tripped at.
    pub trip: u64,
    /// The cycle of the last command it had.
    pub last: u64,
}

impl KilledController {
    /// The stdout after the kill, as one text.
    pub fn report(&self) -> String {
        self.lines.join("\n")
    }
}

/// `upright run` of robots/bbot.toml over `transport` (two processes) for 600 s, logging into
/// `dir`; once its log has grown, its controller node (the pid it prints) is killed with
/// SIGKILL. Returns how the run ended and the watchdog's trip it reported.
pub fn kill_the_controller(transport: &str, dir: &Path) -> KilledController {
    let dir_arg = dir.display().to_string();
    let mut child = spawn_piped(&[
        "run",
        "--robot",
        "robots/bbot.toml",
        "--transport",
        transport,
        "--duration",
        "600",
        "--log",
        &dir_arg,
    ]);
    let stdout = child.stdout.take().expect("stdout");
    let mut lines = BufReader::new(stdout).lines().map_while(Result::ok);
    let pid: u32 = read_until(&mut lines, "controller node pid ")
        .trim()
        .parse()
        .expect("controller pid");
    wait_for_log_growth(dir, 64 * 1024);
    signal(pid, "-KILL");
    let lines: Vec<String> = lines.collect();
    let status = child.wait().expect("wait");
    let report = lines.join("\n");
    let line = lines
        .iter()
        .find_map(|l| l.strip_prefix("watchdog: tripped at cycle "))
        .unwrap_or_else(|| panic!("no watchdog trip reported:\n{report}"));
    let (trip, last) = line
        .split_once(", last command at cycle ")
        .expect("trip line format");
    let (trip, last) = (trip.parse().expect("trip"), last.parse().expect("last"));
    KilledController {
        status,
        lines,
        trip,
        last,
    }
}
