//! What the command-line tests share: the `upright` binary run from the repository root, a
//! scratch folder per test that is removed when the test ends, the one log a run wrote, a run
//! talked to while it runs, and the independent Python peers some tests run against.

#![allow(dead_code)] // each test file uses part of this

pub mod python_peer;
pub mod running;

use std::ffi::OsStr;
use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root, where `robots/` is.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `upright` binary, run from the repository root.
pub fn upright() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_upright"));
    command.current_dir(root());
    command
}

/// `upright ARGS`, run to the end.
pub fn run(args: &[&str]) -> Output {
    upright().args(args).output().expect("run upright")
}

/// A process's output as text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A fresh, empty folder for one test, removed when it is dropped. A failing test keeps it
/// (its path is in the failure's message), so what the run wrote can be read afterwards.
pub struct Scratch(PathBuf);

impl Scratch {
    /// `upright-<suite>-<pid>-<name>` under the temporary folder, emptied.
    pub fn new(suite: &str, name: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("upright-{suite}-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        Self(dir)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<OsStr> for Scratch {
    fn as_ref(&self) -> &OsStr {
        self.0.as_os_str()
    }
}

/// The one MCAP log a run wrote into `dir`.
pub fn only_log(dir: &Path) -> PathBuf {
    let logs: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("log dir")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    assert_eq!(
        logs.len(),
        1,
        "expected one log in {}: {logs:?}",
        dir.display()
    );
    logs[0].clone()
}
