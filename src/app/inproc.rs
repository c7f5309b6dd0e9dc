//! The whole loop in one process (what `cargo run --release` and `upright run --transport
//! inproc` do): every robot is the simulation of its files, or its files' buses (Dynamixel or
//! ODrive) on the backend asked for; it, its controller and the log run here, on one thread.

use super::error::AppError;
use super::file_robot_run::run_inproc_file_robot;
use super::settings::{LoadedRobot, RunSettings};
use std::sync::atomic::AtomicBool;

pub use super::summary::InprocSummary;

/// Runs `robot` in one process with `settings` until done or `stop` is raised.
pub fn run_inproc(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    run_inproc_file_robot(robot, settings, stop)
}
