//! Everything done to a robot since it was built (or reset), so that a copy can be rebuilt from
//! its configuration and brought to the same point by doing it again: `pickle`,
//! `copy.deepcopy` and `multiprocessing` go through it.
//!
//! The physics (rapier3d) and the effects' random streams have no serializable state, but they
//! are deterministic: the same construction followed by the same steps, pushes, state
//! assignments and linearizations gives the same run, bit for bit. The price is time: a copy
//! replays its original's history (about one second per 10⁴–10⁵ control periods).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

/// One thing done to a robot.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Op {
    /// One control period with these actuator commands.
    Step {
        /// Actuator commands (after the model-input mapping).
        command: Vec<f64>,
        /// Whether the actuators were enabled.
        enable: bool,
    },
    /// An impulse (N·s).
    Push(f64),
    /// A state assignment, in `state_names` order.
    State(Vec<f64>),
    /// A linearization (`discrete` or not): it runs the physics and restores the state, which
    /// rapier does not do bit for bit, so a copy must do it too.
    Linearize(bool),
}

/// The history of a robot since its construction.
#[derive(Clone, Debug, Default)]
pub(crate) struct Journal {
    ops: Vec<Op>,
}

impl Journal {
    /// Records `op`.
    pub(crate) fn record(&mut self, op: Op) {
        self.ops.push(op);
    }

    /// Records one control period.
    pub(crate) fn step(&mut self, command: &[f64], enable: bool) {
        self.ops.push(Op::Step {
            command: command.to_vec(),
            enable,
        });
    }

    /// The history as a list of tuples: `("step", [commands], enable)`, `("push", impulse)`,
    /// `("state", [x])`, `("linearize", discrete)`.
    pub(crate) fn to_py<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for op in &self.ops {
            let item = match op {
                Op::Step { command, enable } => {
                    ("step", command.clone(), *enable).into_pyobject(py)?
                }
                Op::Push(impulse) => ("push", *impulse).into_pyobject(py)?,
                Op::State(x) => ("state", x.clone()).into_pyobject(py)?,
                Op::Linearize(discrete) => ("linearize", *discrete).into_pyobject(py)?,
            };
            list.append(item)?;
        }
        Ok(list)
    }

    /// Reads a history written by [`Journal::to_py`].
    pub(crate) fn from_py(list: &Bound<'_, PyAny>) -> PyResult<Vec<Op>> {
        let mut ops = Vec::new();
        for item in list.try_iter()? {
            let item = item?;
            let tuple = item.cast::<PyTuple>().map_err(|_| bad_entry())?;
            let kind: String = tuple.get_item(0)?.extract()?;
            let op = match (kind.as_str(), tuple.len()) {
                ("step", 3) => Op::Step {
                    command: tuple.get_item(1)?.extract()?,
                    enable: tuple.get_item(2)?.extract()?,
                },
                ("push", 2) => Op::Push(tuple.get_item(1)?.extract()?),
                ("state", 2) => Op::State(tuple.get_item(1)?.extract()?),
                ("linearize", 2) => Op::Linearize(tuple.get_item(1)?.extract()?),
                _ => return Err(bad_entry()),
            };
            ops.push(op);
        }
        Ok(ops)
    }
}

fn bad_entry() -> PyErr {
    PyValueError::new_err(
        "a robot's history holds (\"step\", command, enable), (\"push\", impulse), \
         (\"state\", x) or (\"linearize\", discrete) tuples",
    )
}
