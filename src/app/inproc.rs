//! The whole loop in one process (what `cargo run --release` and `upright run --transport
//! inproc` do): the robot's kind and the backend pick the run; a simulated robot is the
//! simulation of its files (Bbot and Doggo among them), and it, its controller and the log
//! run here, on one thread.

use super::dynamixel_run::run_inproc_dynamixel;
use super::error::AppError;
use super::file_robot_run::run_inproc_file_robot;
use super::settings::{Backend, LoadedRobot, RobotKind, RunSettings};
use std::sync::atomic::AtomicBool;

pub use super::summary::InprocSummary;

/// Runs `robot` in one process with `settings` until done or `stop` is raised.
pub fn run_inproc(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    match (robot.kind, &settings.backend) {
        // Every robot's simulation is the generic one of its files; Doggo's boards are a
        // robot file's ODrive boards.
        (RobotKind::FromFiles | RobotKind::Doggo, _) | (RobotKind::Bbot, Backend::Sim) => {
            run_inproc_file_robot(robot, settings, stop)
        }
        (RobotKind::Bbot, Backend::Dynamixel { port }) => {
            run_inproc_dynamixel(robot, settings, port.as_deref(), stop)
        }
        (RobotKind::Bbot, Backend::Odrive { .. }) => Err(AppError::Unsupported {
            path: robot.path.clone(),
            message: "Bbot has no ODrive boards: --backend sim or --backend dynamixel".into(),
        }),
    }
}
