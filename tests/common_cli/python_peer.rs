//! An independent Python peer a test runs against (an official client, reader or subscriber
//! in a venv that its run.sh makes): found as scripts/test.sh points to it, or skipped where it
//! is absent, unless the run requires peers.

use std::path::PathBuf;
use std::process::Command;

/// Where a peer's Python is and what it must import.
pub struct PythonPeer {
    /// The variable scripts/test.sh sets to the peer's Python (`UPRIGHT_LIVE_PYTHON`).
    pub env: &'static str,
    /// The venv its run.sh makes, from the repository root (`target/venv-live`).
    pub venv: &'static str,
    /// What `python -c "import …"` must accept (`websockets`).
    pub imports: &'static str,
    /// The script that installs it (`tests/live/run.sh`).
    pub setup: &'static str,
}

impl PythonPeer {
    /// The peer's variable, else its venv's Python where that exists, else `python3`.
    fn python(&self) -> PathBuf {
        if let Some(p) = std::env::var_os(self.env) {
            return p.into();
        }
        let venv = super::root().join(self.venv).join("bin/python");
        if venv.exists() {
            venv
        } else {
            "python3".into()
        }
    }

    /// The Python that runs the peer, or `None` when it cannot import what the peer needs:
    /// the test `test` prints why and passes, or fails where `UPRIGHT_REQUIRE_PEERS` is set
    /// (as scripts/test.sh does).
    pub fn ready(&self, test: &str) -> Option<PathBuf> {
        let python = self.python();
        let ok = Command::new(&python)
            .args(["-c", &format!("import {}", self.imports)])
            .output()
            .is_ok_and(|o| o.status.success());
        if !ok {
            assert!(
                std::env::var_os("UPRIGHT_REQUIRE_PEERS").is_none(),
                "UPRIGHT_REQUIRE_PEERS is set but {} cannot import {}",
                python.display(),
                self.imports
            );
            eprintln!(
                "SKIPPED {test}: {} cannot import {}; run {}",
                python.display(),
                self.imports,
                self.setup
            );
            return None;
        }
        Some(python)
    }
}
