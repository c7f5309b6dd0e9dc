//! `[controller]`: which regulator runs the loop. The LQR gain by default; a constrained MPC
//! (upright-core's ADMM MPC on the same model, weights and terminal cost, with the actuators'
//! limits as hard input bounds) when the linear design's clipping is what fails.

use super::checker::Checker;
use super::range::Interval;
use super::spans::Step::Key;
use super::ConfigError;
use serde::Deserialize;

/// Longest MPC horizon a file may ask for (stages).
pub const MAX_HORIZON: usize = 200;

/// The regulator.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// `u = -K x̂`, the LQR gain.
    #[default]
    Lqr,
    /// The constrained MPC over `horizon` stages.
    Mpc,
}

/// `[controller]`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// The regulator.
    #[serde(default)]
    pub kind: ControllerKind,
    /// MPC horizon (stages, 1 to [`MAX_HORIZON`]).
    #[serde(default = "default_horizon")]
    pub horizon: usize,
    /// MPC iteration budget per cycle (1 to 10000): bounds the work per step.
    #[serde(default = "default_iterations")]
    pub max_iterations: u32,
}

fn default_horizon() -> usize {
    20
}

fn default_iterations() -> u32 {
    50
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Lqr,
            horizon: default_horizon(),
            max_iterations: default_iterations(),
        }
    }
}

/// The horizon and the iteration budget in range.
pub(crate) fn check_controller(
    c: &Checker<'_>,
    controller: &ControllerConfig,
) -> Result<(), ConfigError> {
    let horizon = Interval {
        lo: Some(1.0),
        lo_closed: true,
        hi: Some(MAX_HORIZON as f64),
        unit: "stages",
    };
    c.number(
        &[Key("controller"), Key("horizon")],
        "controller.horizon",
        controller.horizon as f64,
        horizon,
    )?;
    let budget = Interval {
        lo: Some(1.0),
        lo_closed: true,
        hi: Some(10_000.0),
        unit: "iterations",
    };
    c.number(
        &[Key("controller"), Key("max_iterations")],
        "controller.max_iterations",
        f64::from(controller.max_iterations),
        budget,
    )
}
