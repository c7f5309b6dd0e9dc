//! How a robot was built, kept so that it can be built again: by `reset` (optionally with a new
//! seed) and by a copy or an unpickled robot ([`super::journal`]).

use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use upright_sim::motor_xm430::PWM_FULL_SCALE;
use upright_sim::{Bbot, Doggo};

use super::applied::Applied;
use super::config;
use super::file_robot::{FileRobot, Scenario};
use super::machine::{Machine, DOGGO_STATES, STATE_TOLERANCE};
use crate::errors::{compute, sim_error};

/// A robot's construction arguments.
pub(crate) enum Spec {
    /// `Bbot(**effects)`.
    Bbot(Py<PyDict>),
    /// `Doggo(**effects)`.
    Doggo(Py<PyDict>),
    /// `Robot(path, **scenario)`, the path made absolute (a copy may run in another directory).
    File {
        /// The robot TOML.
        path: PathBuf,
        /// The `[sim]` overrides.
        scenario: Scenario,
    },
}

/// A copy of the keyword arguments (the caller's dict may change later).
fn own(py: Python<'_>, effects: Option<&Bound<'_, PyDict>>) -> PyResult<Py<PyDict>> {
    Ok(match effects {
        Some(d) => d.copy()?.unbind(),
        None => PyDict::new(py).unbind(),
    })
}

impl Spec {
    /// `Bbot(**effects)`'s spec.
    pub(crate) fn bbot(py: Python<'_>, effects: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Self::Bbot(own(py, effects)?))
    }

    /// `Doggo(**effects)`'s spec.
    pub(crate) fn doggo(py: Python<'_>, effects: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Self::Doggo(own(py, effects)?))
    }

    /// `Robot(path, ...)`'s spec.
    pub(crate) fn file(path: PathBuf, scenario: Scenario) -> Self {
        let path = std::fs::canonicalize(&path).unwrap_or(path);
        Self::File { path, scenario }
    }

    /// The same spec with another seed.
    pub(crate) fn with_seed(&self, py: Python<'_>, seed: u64) -> PyResult<Self> {
        Ok(match self {
            Spec::Bbot(kw) | Spec::Doggo(kw) => {
                let kw = kw.bind(py).copy()?;
                kw.set_item("seed", seed)?;
                if matches!(self, Spec::Bbot(_)) {
                    Spec::Bbot(kw.unbind())
                } else {
                    Spec::Doggo(kw.unbind())
                }
            }
            Spec::File { path, scenario } => Spec::File {
                path: path.clone(),
                scenario: Scenario {
                    seed: Some(seed),
                    ..*scenario
                },
            },
        })
    }

    /// A copy of the same spec.
    pub(crate) fn with_seed_kept(&self, py: Python<'_>) -> PyResult<Self> {
        Ok(match self {
            Spec::Bbot(kw) => Spec::Bbot(kw.bind(py).copy()?.unbind()),
            Spec::Doggo(kw) => Spec::Doggo(kw.bind(py).copy()?.unbind()),
            Spec::File { path, scenario } => Spec::File {
                path: path.clone(),
                scenario: *scenario,
            },
        })
    }

    /// Builds the robot.
    pub(crate) fn build(&self, py: Python<'_>) -> PyResult<Machine> {
        match self {
            Spec::Bbot(kw) => {
                let config = config::bbot_config(Some(kw.bind(py)))?;
                let inputs = config.inputs;
                let bot =
                    compute(py, move || Bbot::bbot(&config))?.map_err(|e| sim_error(py, e))?;
                let dt = bot.timing().control_period;
                let applied =
                    Applied::new(&inputs, dt, PWM_FULL_SCALE).map_err(|e| sim_error(py, e))?;
                Ok(Machine::Bbot {
                    sim: Box::new(bot),
                    applied,
                })
            }
            Spec::Doggo(kw) => {
                let kw = kw.bind(py);
                let mut config = config::doggo_config(Some(kw))?;
                let amps_per_nm = config.odrive.amps_per_nm;
                let (inputs, limit) = (config.inputs, config.odrive.current_limit);
                // A full initial state is set as `reset(state=...)` sets one, on the robot
                // built at rest: the same calls, so the same run bit for bit.
                let initial = kw
                    .get_item("initial")?
                    .is_some()
                    .then(|| std::mem::take(&mut config.initial));
                let dog =
                    compute(py, move || Doggo::doggo(&config))?.map_err(|e| sim_error(py, e))?;
                let dt = dog.timing().control_period;
                let applied = Applied::new(&inputs, dt, limit).map_err(|e| sim_error(py, e))?;
                let mut machine = Machine::Doggo {
                    sim: Box::new(dog),
                    amps_per_nm,
                    applied,
                };
                if let Some(s) = initial {
                    let want = [
                        s.theta[0],
                        s.theta[1],
                        s.phi,
                        s.theta_rate[0],
                        s.theta_rate[1],
                        s.phi_rate,
                    ];
                    machine.set_state(&want);
                    refuse_dropped("Doggo(initial=...)", &want, &machine.state())?;
                }
                Ok(machine)
            }
            Spec::File { path, scenario } => {
                let (path, scenario) = (path.clone(), *scenario);
                let robot = compute(py, move || FileRobot::open(&path, scenario))??;
                Ok(Machine::File(Box::new(robot)))
            }
        }
    }

    /// `(class name, arguments)` for `upright.sim._rebuild`: the keyword dict, or
    /// `(path, scenario dict)` for a robot file.
    pub(crate) fn to_py<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(&'static str, Bound<'py, PyAny>)> {
        Ok(match self {
            Spec::Bbot(kw) => ("Bbot", kw.bind(py).copy()?.into_any()),
            Spec::Doggo(kw) => ("Doggo", kw.bind(py).copy()?.into_any()),
            Spec::File { path, scenario } => {
                let d = PyDict::new(py);
                d.set_item("seed", scenario.seed)?;
                d.set_item("initial_pitch", scenario.initial_pitch)?;
                d.set_item("push_at_s", scenario.push_at_s)?;
                d.set_item("push_impulse", scenario.push_impulse)?;
                ("Robot", (path.clone(), d).into_pyobject(py)?.into_any())
            }
        })
    }
}

/// `ValueError` naming the entries of `want` the simulation did not take (read back as `got`).
pub(crate) fn refuse_dropped(what: &str, want: &[f64], got: &[f64]) -> PyResult<()> {
    let dropped: Vec<String> = DOGGO_STATES
        .iter()
        .zip(want.iter().zip(got))
        .filter(|(_, (w, g))| (**w - **g).abs() > STATE_TOLERANCE * w.abs().max(1.0))
        .map(|(name, (w, g))| format!("{name} = {w} (the simulation starts it at {g})"))
        .collect();
    if dropped.is_empty() {
        return Ok(());
    }
    Err(PyValueError::new_err(format!(
        "{what}: the simulation cannot start from this state: {}; it sets only the \
         other entries (give these as it starts them)",
        dropped.join(", ")
    )))
}
