//! What Bbot's run on its Dynamixel bus and its bring-up check still take from Bbot's own
//! model: the names of its estimated states and its log (its simulated runs are its files').

use super::error::AppError;
use super::run_log::start_run_log;
use super::settings::LoadedRobot;
use crate::log::LogHandle;
use std::path::{Path, PathBuf};

/// The names of the estimated states of `robot`, in estimate order.
fn bbot_states(robot: &LoadedRobot) -> Vec<&'static str> {
    let mut names = BBOT_STATES.to_vec();
    if robot.config.estimator.reading_offset.is_some() {
        names.push("reading_offset");
    }
    names
}

/// The names of the model states, in estimate order.
pub const BBOT_STATES: [&str; 5] = [
    "wheel_angle",
    "pitch",
    "wheel_rate",
    "pitch_rate",
    "voltage",
];

/// Starts a new MCAP log under `dir` for a run of `robot`, recording `effects` (JSON; `[]` on
/// hardware: nothing was injected).
pub fn start_bbot_log_with_effects(
    robot: &LoadedRobot,
    effects: &str,
    dir: &Path,
) -> Result<(LogHandle, PathBuf), AppError> {
    start_run_log(robot, &bbot_states(robot), effects, dir)
}
