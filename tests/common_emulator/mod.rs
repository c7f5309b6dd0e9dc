//! Starting `upright emulate ...` as a user does and stopping it: the emulator prints its
//! terminal's path on the first line of stdout and serves until SIGINT.

#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};

/// Starts `upright emulate ARGS`; returns it and its first terminal's path.
pub fn start(args: &[&str]) -> (Child, String) {
    let (child, mut paths) = start_lines(args, 1);
    let pty = paths.remove(0);
    assert!(pty.starts_with("/dev/"), "terminal path: {pty:?}");
    (child, pty)
}

/// Starts `upright emulate ARGS` and reads `lines` terminal paths (one per line of stdout).
pub fn start_lines(args: &[&str], lines: usize) -> (Child, Vec<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_upright"))
        .arg("emulate")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the emulator");
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
    let paths = (0..lines)
        .map(|_| {
            let mut line = String::new();
            stdout.read_line(&mut line).expect("a terminal path");
            line.trim().to_string()
        })
        .collect();
    (child, paths)
}

/// SIGINT to the emulator, and what it said.
pub fn stop(child: Child) -> Output {
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    child.wait_with_output().expect("the emulator exits")
}
