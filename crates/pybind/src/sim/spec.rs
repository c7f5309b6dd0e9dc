//! How a robot was built, kept so that it can be built again: by `reset` (optionally with a new
//! seed) and by a copy or an unpickled robot ([`super::journal`]).

use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::config::{self, Class};
use super::file_robot::{FileRobot, Scenario};
use super::machine::{Machine, STATE_TOLERANCE};
use crate::errors::compute;

/// A robot's construction arguments.
pub(crate) enum Spec {
    /// A built-in robot, `Bbot(**effects)` or `Doggo(**effects)`: its class and keywords.
    Builtin {
        /// The class (its robot file and defaults).
        class: &'static Class,
        /// The keyword arguments.
        kwargs: Py<PyDict>,
    },
    /// `Robot(path, **scenario)`, the path made absolute (a copy may run in another directory).
    File {
        /// The robot TOML.
        path: PathBuf,
        /// The `[sim]` overrides.
        scenario: Scenario,
    },
}

impl Spec {
    /// The spec of the built-in class `name` called with `effects` (a copy: the caller's dict
    /// may change later).
    pub(crate) fn builtin(
        py: Python<'_>,
        name: &str,
        effects: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let class = config::class(name)
            .ok_or_else(|| PyValueError::new_err(format!("no built-in robot `{name}`")))?;
        let kwargs = match effects {
            Some(d) => d.copy()?.unbind(),
            None => PyDict::new(py).unbind(),
        };
        Ok(Self::Builtin { class, kwargs })
    }

    /// `Robot(path, ...)`'s spec.
    pub(crate) fn file(path: PathBuf, scenario: Scenario) -> Self {
        let path = std::fs::canonicalize(&path).unwrap_or(path);
        Self::File { path, scenario }
    }

    /// The same spec with another seed.
    pub(crate) fn with_seed(&self, py: Python<'_>, seed: u64) -> PyResult<Self> {
        Ok(match self {
            Spec::Builtin { class, kwargs } => {
                let kwargs = kwargs.bind(py).copy()?;
                kwargs.set_item("seed", seed)?;
                Spec::Builtin {
                    class,
                    kwargs: kwargs.unbind(),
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

    /// A copy of the spec.
    pub(crate) fn with_seed_kept(&self, py: Python<'_>) -> PyResult<Self> {
        Ok(match self {
            Spec::Builtin { class, kwargs } => Spec::Builtin {
                class,
                kwargs: kwargs.bind(py).copy()?.unbind(),
            },
            Spec::File { path, scenario } => Spec::File {
                path: path.clone(),
                scenario: *scenario,
            },
        })
    }

    /// Builds the robot.
    pub(crate) fn build(&self, py: Python<'_>) -> PyResult<Machine> {
        match self {
            Spec::Builtin { class, kwargs } => {
                let path = config::robot_file(py, class)?;
                let built = config::builtin(class, &path, Some(kwargs.bind(py)))?;
                let initial = built.initial.clone();
                let robot = compute(py, move || {
                    let mut built = built;
                    built
                        .solve_holds()
                        .map_err(super::file_robot::build_error)?;
                    FileRobot::built(&built.config, |sim| built.setup(sim), built.records.clone())
                })??;
                let mut machine = Machine::new(robot);
                // A full initial state is set as `reset(state=...)` sets one, on the robot
                // built at rest: the same calls, so the same run bit for bit.
                if let Some(want) = initial {
                    machine.set_state(&want);
                    let what = format!("{}(initial=...)", class.name);
                    refuse_dropped(&what, &machine.state_names(), &want, &machine.state())?;
                }
                Ok(machine)
            }
            Spec::File { path, scenario } => {
                let (path, scenario) = (path.clone(), *scenario);
                let robot = compute(py, move || FileRobot::open(&path, scenario))??;
                Ok(Machine::new(robot))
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
            Spec::Builtin { class, kwargs } => (class.name, kwargs.bind(py).copy()?.into_any()),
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
pub(crate) fn refuse_dropped(
    what: &str,
    names: &[String],
    want: &[f64],
    got: &[f64],
) -> PyResult<()> {
    let dropped: Vec<String> = names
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
