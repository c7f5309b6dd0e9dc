//! The main job (`cargo run --release`): the simulated Bbot balancing at 1 kHz for 10 s of sim
//! time under the LQR designed on the sim's own linearization, with a push at 3 s, every cycle
//! logged to a new MCAP file under `runs/`, then a printed summary. It is `upright run` on the
//! embedded `robots/bbot.toml` with the default settings ([`crate::app::run_inproc`]).

use crate::app::{run_inproc, AppError, InprocSummary, LoadedRobot, RunSettings};
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The demo's robot file (robots/bbot.toml), embedded so the demo needs no file but its URDF.
pub const DEMO_TOML: &str = include_str!("../robots/bbot.toml");

/// Runs the demo with `config_text` (named `config_name` in errors, its URDF found beside it),
/// logging under `runs`.
pub fn run_demo(
    config_text: &str,
    config_name: &Path,
    runs: &Path,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    let settings = RunSettings {
        log_dir: runs.to_path_buf(),
        ..RunSettings::default()
    };
    let robot = LoadedRobot::from_text(config_text, config_name, &settings)?;
    run_inproc(&robot, &settings, stop)
}
