//! `upright run --robot robots/x.toml` for a robot described by its files alone (a `urdf` and
//! its `[[states]]`, robots/README.md): the simulation built from the URDF, the LQR and the
//! Kalman filter designed on its sampled linearization at the loop rate, then the same loop, log
//! and summary as every other run, for the sensor and actuator counts the file declares.

use super::balance_run::run_balancing;
use super::check_command::check_input;
use super::error::AppError;
use super::robot_size::with_robot_size;
use super::run_log::start_run_log;
use super::settings::{Backend, LoadedRobot, RunSettings};
use super::summary::InprocSummary;
use crate::check::check;
use crate::robot::build_controller_discrete;
use std::sync::atomic::AtomicBool;
use upright_sim::RobotSim;

/// Runs the robot of a robot file in one process with `settings` until done or `stop` is raised.
pub fn run_inproc_file_robot(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    if settings.backend != Backend::Sim {
        return Err(AppError::Unsupported {
            path: robot.path.clone(),
            message: format!(
                "robot `{}` runs from its files in the simulation (--backend sim); its buses are \
                 not yet configured from the file",
                robot.config.name
            ),
        });
    }
    refuse_what_check_fails(robot)?;
    with_robot_size!(robot, run_sized(robot, settings, stop))
}

/// A robot file whose bring-up check fails (an unstabilizable or unobservable model, an
/// actuator far too weak for the file's own tilt or push) is refused before it runs, with the
/// check's reasons: such a file describes a robot that cannot balance.
pub(crate) fn refuse_what_check_fails(robot: &LoadedRobot) -> Result<(), AppError> {
    let report = check(&check_input(robot)?);
    if report.can_run() {
        return Ok(());
    }
    let reasons: Vec<String> = report
        .failures()
        .map(|f| format!("{}: {}", f.topic, f.text))
        .collect();
    Err(AppError::Unsupported {
        path: robot.path.clone(),
        message: format!(
            "`upright check` says this robot cannot run as configured: {}",
            reasons.join("; ")
        ),
    })
}

/// The run for a robot of `NY` sensors and `NU` actuators.
fn run_sized<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &RunSettings,
    stop: &AtomicBool,
) -> Result<InprocSummary, AppError> {
    let mut sim = RobotSim::new(&robot.config)?;
    let model = sim.linearize();
    let (mut controller, design) =
        build_controller_discrete::<nalgebra::Dyn, NU, NY>(&robot.config, model.ad, model.bd)?;
    let states: Vec<&str> = robot
        .config
        .states
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    let (log, _) = start_run_log(robot, &states, "[]", &settings.log_dir)?;
    let run = run_balancing(robot, settings, &mut sim, &mut controller, log, stop)?;
    Ok(InprocSummary::new(
        robot,
        settings,
        run,
        design.lqr.stability,
        "simulated".to_string(),
    ))
}
