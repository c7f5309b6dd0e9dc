//! Starting `upright emulate ...` as a user does and stopping it: the emulator prints its
//! terminal's path on the first line of stdout and serves until SIGINT.

#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};

/// Starts `upright emulate ARGS`; returns it and its first terminal's path.
pub fn start(args: &[&str]) -> (Child, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_upright"))
        .arg("emulate")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the emulator");
    let mut first = String::new();
    BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut first)
        .expect("the emulator prints its terminal");
    let pty = first.trim().to_string();
    assert!(pty.starts_with("/dev/"), "terminal path: {pty:?}");
    (child, pty)
}

/// SIGINT to the emulator, and what it said.
pub fn stop(child: Child) -> Output {
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    child.wait_with_output().expect("the emulator exits")
}
