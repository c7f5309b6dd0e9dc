//! The whole loop in one process (what `cargo run --release` and `upright run --transport
//! inproc` do): the robot's kind and the backend pick the run; the simulated Bbot, its
//! controller and the log run here, on one thread.

use super::balance_run::run_balancing;
use super::bbot_setup::{bbot_with_controller, start_bbot_log};
use super::doggo_run::run_inproc_doggo;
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
        (RobotKind::Doggo, _) => run_inproc_doggo(robot, settings, stop),
        (RobotKind::FromFiles, _) => run_inproc_file_robot(robot, settings, stop),
        (RobotKind::Bbot, Backend::Sim) if robot.simulates_its_files() => {
            run_inproc_file_robot(robot, settings, stop)
        }
        (RobotKind::Bbot, Backend::Sim) => run_inproc_bbot_sim(robot, settings, stop),
        (RobotKind::Bbot, Backend::Dynamixel { port }) => {
            run_inproc_dynamixel(robot, settings, port.as_deref(), stop)
        }
        (RobotKind::Bbot, Backend::Odrive { .. }) => Err(AppError::Unsupported {
            path: robot.path.clone(),
            message: "Bbot has no ODrive boards: --backend sim or --backend dynamixel".into(),
        }),
    }
}

/// The simulated Bbot on its dedicated path, its scenario's push included.
fn run_inproc_bbot_sim(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    let (mut bot, mut controller, design) = bbot_with_controller(robot)?;
    let (log, _) = start_bbot_log(robot, &bot, &settings.log_dir)?;
    let run = run_balancing(robot, settings, &mut bot, &mut controller, log, stop)?;
    let backend = "simulated".to_string();
    Ok(InprocSummary::new(
        robot,
        settings,
        run,
        design.lqr.stability,
        backend,
    ))
}
