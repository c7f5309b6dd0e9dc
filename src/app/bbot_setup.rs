//! The pieces every Bbot run is built from, shared by the in-process run, the demo and the two
//! nodes: the scenario-wrapped sim, the controller designed on the sim's linearization, the
//! safety layer and the log.

use super::error::AppError;
use super::run_log::{run_layout, start_run_log};
use super::settings::LoadedRobot;
use crate::log::{LogHandle, LogLayout};
use crate::robot::bbot_sim::{bbot_sim, effects_json};
use crate::robot::controller_builder::build_regulator;
use crate::robot::{safety_limits, BbotScenario, Design};
use crate::runner::{CycleOutput, LoopController};
use std::path::{Path, PathBuf};
use upright_core::{OffsetFreeController, Safety, SensorFrame};

/// The Bbot controller: two actuators, five sensors, the integral action `[lqr] integral` asks
/// for (none: the plain LQR, step for step), and five estimated states, six with
/// `[estimator] reading_offset`.
// Built once per run and kept by value: boxing the larger variant would only add an
// indirection to every cycle.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum BbotController {
    /// The model's five states.
    Five(OffsetFreeController<nalgebra::U5, 2, 5>),
    /// The model's five states and the reading offset.
    Six(OffsetFreeController<nalgebra::U6, 2, 5>),
}

impl LoopController<5, 2> for BbotController {
    fn cycle(&mut self, sensors: &SensorFrame<5>) -> Result<CycleOutput<2>, String> {
        match self {
            Self::Five(c) => c.cycle(sensors),
            Self::Six(c) => c.cycle(sensors),
        }
    }
}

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

/// The simulated Bbot of `robot`, wrapped in its scenario (what the hardware node owns).
pub fn bbot_scenario(robot: &LoadedRobot) -> Result<BbotScenario, AppError> {
    let (bot, _, _) = bbot_sim(&robot.config)?;
    Ok(BbotScenario::new(bot, &robot.config, robot.cycles()))
}

/// The simulated Bbot of `robot`, wrapped in its scenario, and the controller designed on it.
pub fn bbot_with_controller(
    robot: &LoadedRobot,
) -> Result<(BbotScenario, BbotController, Design), AppError> {
    let (bot, a, b) = bbot_sim(&robot.config)?;
    let (controller, design) = if robot.config.estimator.reading_offset.is_some() {
        let (c, d) = build_regulator(&robot.config, &a, &b)?;
        (BbotController::Six(c), d)
    } else {
        let (c, d) = build_regulator(&robot.config, &a, &b)?;
        (BbotController::Five(c), d)
    };
    Ok((
        BbotScenario::new(bot, &robot.config, robot.cycles()),
        controller,
        design,
    ))
}

/// The safety layer the hardware node runs last, from the config's limits.
pub fn bbot_safety(robot: &LoadedRobot) -> Result<Safety<5, 2>, AppError> {
    Safety::new(safety_limits::<5, 2>(&robot.config))
        .map_err(|e| AppError::Build(crate::robot::BuildError::Limits(e)))
}

/// The log's channel names for `robot`.
pub fn bbot_layout(robot: &LoadedRobot) -> LogLayout {
    run_layout(robot, &bbot_states(robot))
}

/// Starts a new MCAP log under `dir` for a run of `robot` on `bot`.
pub fn start_bbot_log(
    robot: &LoadedRobot,
    bot: &BbotScenario,
    dir: &Path,
) -> Result<(LogHandle, PathBuf), AppError> {
    start_bbot_log_with_effects(robot, &effects_json(bot.bot()), dir)
}

/// Starts a new MCAP log under `dir` for a run of `robot`, recording `effects` (JSON; `[]` on
/// hardware: nothing was injected).
pub fn start_bbot_log_with_effects(
    robot: &LoadedRobot,
    effects: &str,
    dir: &Path,
) -> Result<(LogHandle, PathBuf), AppError> {
    start_run_log(robot, &bbot_states(robot), effects, dir)
}
