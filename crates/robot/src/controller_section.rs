//! `[controller]`: which regulator runs the loop. The LQR gain by default; a constrained MPC
//! (upright-core's ADMM MPC on the same model, weights and terminal cost, with the actuators'
//! limits as hard input bounds, their rate limits and chosen state windows as hard bounds too)
//! when the linear design's clipping is what fails.

use super::checker::Checker;
use super::range::Interval;
use super::spans::Step::{Item, Key};
use super::states::StateRef;
use super::{ConfigError, RobotConfig};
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

/// One state window of the MPC (`[[controller.state_bounds]]`): `min ≤ x ≤ max` along the
/// horizon, in the state's unit (rad, m, rad/s, ...). An absent end is no bound.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StateBound {
    /// The state: a `[[states]]` name, or its index.
    pub state: StateRef,
    /// Lowest value (< 0: the regulated point 0 must lie inside).
    pub min: Option<f64>,
    /// Highest value (> 0).
    pub max: Option<f64>,
}

/// `[controller]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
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
    /// MPC input-rate limits, one per actuator, in actuator units per second (> 0): each
    /// command changes by at most `rate_limit / loop.rate_hz` from one cycle to the next. An
    /// actuator's own `rate_limit` (per cycle, which the safety layer enforces) is a bound too.
    #[serde(default)]
    pub rate_limit: Option<Vec<f64>>,
    /// MPC state windows (leg angle limits), hard bounds along the horizon.
    #[serde(default)]
    pub state_bounds: Vec<StateBound>,
}

impl StateBound {
    /// The state's index in the state vector (checked at load: always `Some` on a loaded
    /// config).
    pub fn index(&self, config: &RobotConfig) -> Option<usize> {
        match &self.state {
            StateRef::Index(j) => Some(*j),
            StateRef::Name(name) => config.state_index(name),
        }
    }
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
            rate_limit: None,
            state_bounds: Vec::new(),
        }
    }
}

/// The horizon, the iteration budget, the rate limits and the state windows in range.
pub(crate) fn check_controller(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    let controller = &config.controller;
    check_budget(c, controller)?;
    check_rates(c, config)?;
    for (i, bound) in controller.state_bounds.iter().enumerate() {
        check_state_bound(c, config, i, bound)?;
    }
    Ok(())
}

/// Horizon and iteration budget.
fn check_budget(c: &Checker<'_>, controller: &ControllerConfig) -> Result<(), ConfigError> {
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

/// One finite rate above 0 per actuator.
fn check_rates(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    let Some(rates) = &config.controller.rate_limit else {
        return Ok(());
    };
    let at = [Key("controller"), Key("rate_limit")];
    let actuators = config.actuators.len();
    if rates.len() != actuators {
        return Err(c.out_of_range(
            &at,
            "controller.rate_limit",
            format!("{} entries", rates.len()),
            format!("one per actuator ({actuators})"),
        ));
    }
    let positive = Interval {
        lo: Some(0.0),
        lo_closed: false,
        hi: None,
        unit: "actuator units/s",
    };
    c.entries(&at, "controller.rate_limit", rates, positive)
}

/// A known state, `min < 0 < max` where given, at least one end.
fn check_state_bound(
    c: &Checker<'_>,
    config: &RobotConfig,
    i: usize,
    bound: &StateBound,
) -> Result<(), ConfigError> {
    let at = [Key("controller"), Key("state_bounds"), Item(i)];
    let key = format!("controller.state_bounds[{i}]");
    let states = config.lqr.q_diag.get_ref().len();
    match bound.index(config) {
        Some(j) if j < states => {}
        _ => {
            let state_at = [&at[..], &[Key("state")]].concat();
            let message = format!(
                "not a state: a [[states]] name or an index below {states} (the LQR's states)"
            );
            return Err(c.invalid(&state_at, &format!("{key}.state"), message));
        }
    }
    if bound.min.is_none() && bound.max.is_none() {
        return Err(c.invalid(&at, &key, "needs `min`, `max` or both".into()));
    }
    let min_at = [&at[..], &[Key("min")]].concat();
    if let Some(min) = bound.min.filter(|m| !(m.is_finite() && *m < 0.0)) {
        return Err(c.out_of_range(
            &min_at,
            &format!("{key}.min"),
            min.to_string(),
            "a finite number < 0 (state unit: the regulated point 0 must lie inside)".into(),
        ));
    }
    let above = Interval {
        lo: Some(0.0),
        lo_closed: false,
        hi: None,
        unit: "(state unit: the regulated point 0 must lie inside)",
    };
    let max_at = [&at[..], &[Key("max")]].concat();
    c.optional(&max_at, &format!("{key}.max"), bound.max, above)
}
