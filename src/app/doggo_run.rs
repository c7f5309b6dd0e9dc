//! `upright run --robot robots/doggo.toml`: Doggo's loop in one process, on the simulation
//! (default) or on its ODrive boards (the run of a robot file on its boards, the controller
//! designed on the simulation of its files: [`super::file_robot_run`]).

use super::balance_run::run_balancing;
use super::doggo_setup::{doggo_with_controller, start_doggo_log};
use super::error::AppError;
use super::file_robot_run::run_inproc_file_robot;
use super::settings::{Backend, LoadedRobot, RunSettings};
use super::summary::InprocSummary;
use crate::robot::bbot_sim::effects_json;
use std::sync::atomic::AtomicBool;

/// Runs Doggo (`robot`) in one process with `settings` until done or `stop` is raised.
pub fn run_inproc_doggo(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    match &settings.backend {
        Backend::Sim => run_doggo_sim(robot, settings, stop),
        Backend::Odrive { .. } => run_inproc_file_robot(robot, settings, stop),
        Backend::Dynamixel { .. } => Err(AppError::Unsupported {
            path: robot.path.clone(),
            message: "Doggo has no Dynamixel bus: --backend sim or --backend odrive".into(),
        }),
    }
}

/// The simulated Doggo, from the config's `[sim]` initial body angle.
fn run_doggo_sim(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    let (mut bot, mut controller, design) = doggo_with_controller(robot)?;
    let (log, _) = start_doggo_log(robot, &effects_json(&bot), &settings.log_dir)?;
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
