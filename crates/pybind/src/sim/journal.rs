//! Everything done to a robot since it was built (or reset), so that a copy can be rebuilt from
//! its configuration and brought to the same point by doing it again: `pickle`,
//! `copy.deepcopy` and `multiprocessing` go through it.
//!
//! The physics (rapier3d) and the effects' random streams have no serializable state, but they
//! are deterministic: the same construction followed by the same steps, pushes, state
//! assignments and linearizations gives the same run, bit for bit. The price is time: a copy
//! replays its original's history (about one second per 10⁴–10⁵ control periods); and the
//! history is bounded (a Bbot step takes 29 bytes, and past 2²² numbers, two million Bbot steps,
//! it stops and the robot no longer pickles: [`crate::tape`]).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

use crate::tape::Tape;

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

/// The history of a robot since its construction, on a bounded [`Tape`].
#[derive(Clone, Debug, Default)]
pub(crate) struct Journal {
    tape: Tape,
}

const STEP: u8 = 0;
const PUSH: u8 = 1;
const STATE: u8 = 2;
const LINEARIZE: u8 = 3;

impl Journal {
    /// Records `op`.
    pub(crate) fn record(&mut self, op: Op) {
        match op {
            Op::Step { command, enable } => self.step(&command, enable),
            Op::Push(impulse) => self.tape.record(PUSH, &[impulse], &[]),
            Op::State(x) => self.tape.record(STATE, &x, &[]),
            Op::Linearize(discrete) => self.tape.record(LINEARIZE, &[], &[discrete]),
        }
    }

    /// Records one control period.
    pub(crate) fn step(&mut self, command: &[f64], enable: bool) {
        self.tape.record(STEP, command, &[enable]);
    }

    /// The history as a list of tuples: `("step", [commands], enable)`, `("push", impulse)`,
    /// `("state", [x])`, `("linearize", discrete)`; `TypeError` if it grew past the tape.
    pub(crate) fn to_py<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        self.tape.complete("robot")?;
        let list = PyList::empty(py);
        for (kind, values, flags) in self.tape.iter() {
            let item = match kind {
                STEP => ("step", values.to_vec(), flags[0])
                    .into_pyobject(py)?
                    .into_any(),
                PUSH => ("push", values[0]).into_pyobject(py)?.into_any(),
                STATE => ("state", values.to_vec()).into_pyobject(py)?.into_any(),
                _ => ("linearize", flags[0]).into_pyobject(py)?.into_any(),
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
