//! `Robot.rollout`: a closed loop of a controller (a Python callable or a gain) with the sim,
//! recorded sample by sample.

use nalgebra::{DMatrix, DVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use upright_sim::SimError;

use super::machine::{Frame, Machine};

/// Longest rollout, in control periods (bounds the memory a typo in `seconds` can ask for).
pub(crate) const MAX_STEPS: usize = 2_000_000;

/// What a rollout recorded: row k is control instant k, the command row the command applied
/// from instant k to k + 1.
pub(crate) struct Trace {
    t: Vec<f64>,
    sensors: Vec<f64>,
    fresh: Vec<bool>,
    command: Vec<f64>,
    state: Vec<f64>,
    sensor_count: usize,
    actuator_count: usize,
    states: usize,
}

/// A controller inside the loop: `state -> u`, in the model's inputs (see [`Machine::command`]).
pub(crate) type Policy<'a> = dyn FnMut(&[f64]) -> Vec<f64> + 'a;

/// Why a rollout stopped early.
pub(crate) enum RolloutError {
    /// The physics diverged.
    Sim(SimError),
    /// The controller raised or returned something unusable.
    Py(PyErr),
}

impl Trace {
    /// An empty record sized for `steps` instants of `machine`.
    fn for_machine(machine: &Machine, steps: usize) -> Self {
        let (ny, nu) = (machine.sensor_count(), machine.actuator_count());
        let states = machine.state_names().len();
        Self {
            t: Vec::with_capacity(steps),
            sensors: Vec::with_capacity(steps * ny),
            fresh: Vec::with_capacity(steps * ny),
            command: Vec::with_capacity(steps * nu),
            state: Vec::with_capacity(steps * states),
            sensor_count: ny,
            actuator_count: nu,
            states,
        }
    }

    /// Records one instant: its time, sensors, true state and the command applied after it.
    fn push(&mut self, t: f64, frame: &Frame, x: &[f64], command: &[f64]) {
        self.t.push(t);
        self.sensors.extend_from_slice(&frame.values);
        self.fresh.extend_from_slice(&frame.fresh);
        self.command.extend_from_slice(command);
        self.state.extend_from_slice(x);
    }

    /// The record as a dict of numpy arrays: `t` (N,), `sensors` (N, sensors), `fresh`
    /// (N, sensors) bool, `command` (N, actuators), `state` (N, n).
    pub(crate) fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let n = self.t.len();
        let d = PyDict::new(py);
        let shaped = |e: numpy::ndarray::ShapeError| {
            crate::errors::UprightError::new_err(format!("internal error in upright: {e}"))
        };
        d.set_item("t", PyArray1::from_vec(py, self.t))?;
        let ny = self.sensor_count;
        let sensors = Array2::from_shape_vec((n, ny), self.sensors).map_err(shaped)?;
        d.set_item("sensors", sensors.into_pyarray(py))?;
        let fresh = Array2::from_shape_vec((n, ny), self.fresh).map_err(shaped)?;
        d.set_item("fresh", fresh.into_pyarray(py))?;
        let nu = self.actuator_count;
        let command = Array2::from_shape_vec((n, nu), self.command).map_err(shaped)?;
        d.set_item("command", command.into_pyarray(py))?;
        let state = Array2::from_shape_vec((n, self.states), self.state).map_err(shaped)?;
        d.set_item("state", state.into_pyarray(py))?;
        Ok(d)
    }
}

/// Runs `steps` control periods from the frame `last` (the sensors at the current instant),
/// asking `policy(state)` for each command; leaves `last` at the final frame.
pub(crate) fn run(
    machine: &mut Machine,
    last: &mut Frame,
    steps: usize,
    policy: &mut Policy<'_>,
) -> Result<Trace, RolloutError> {
    let mut trace = Trace::for_machine(machine, steps);
    for _ in 0..steps {
        let x = machine.state();
        let u = machine.command(&policy(&x)).ok_or_else(|| {
            RolloutError::Py(PyValueError::new_err(
                "internal error in upright: the gain's rows do not match the robot's inputs",
            ))
        })?;
        trace.push(machine.time(), last, &x, &u);
        *last = machine.step(&u, true).map_err(RolloutError::Sim)?;
    }
    Ok(trace)
}

/// [`run`] for a Python controller `controller(sensors) -> command` (a command as `step` takes
/// it): the robot is borrowed only around each physics step, so the controller may read
/// `state` (or push the robot) while the loop runs.
pub(crate) fn run_callable(
    robot: &Bound<'_, super::PyRobot>,
    steps: usize,
    controller: &Bound<'_, PyAny>,
) -> PyResult<Result<Trace, RolloutError>> {
    let py = robot.py();
    let mut trace = Trace::for_machine(&robot.try_borrow()?.machine, steps);
    for _ in 0..steps {
        let (frame, x, t) = {
            let me = robot.try_borrow()?;
            (me.last.clone(), me.machine.state(), me.machine.time())
        };
        let out = match controller.call1((PyArray1::from_slice(py, &frame.values),)) {
            Ok(out) => out,
            Err(e) => return Ok(Err(RolloutError::Py(e))),
        };
        let u = crate::convert::vector(
            "controller's command",
            &out,
            crate::convert::Finite::Required,
        )?;
        let mut me = robot.try_borrow_mut()?;
        let Some(u) = me.machine.command(u.as_slice()) else {
            return Err(PyValueError::new_err(format!(
                "the controller returned {} values, expected {} ({})",
                u.len(),
                me.machine.command_lengths(),
                me.machine.actuator_names().join(", ")
            )));
        };
        trace.push(t, &frame, &x, &u);
        let next = crate::errors::guard(|| Ok(me.machine.step(&u, true)))?;
        match next {
            Ok(frame) => me.last = frame,
            Err(e) => return Ok(Err(RolloutError::Sim(e))),
        }
    }
    Ok(Ok(trace))
}

/// Number of control periods in `seconds`.
pub(crate) fn steps(seconds: f64, period: f64) -> PyResult<usize> {
    if !(seconds.is_finite() && seconds >= 0.0) {
        return Err(PyValueError::new_err(format!(
            "seconds must be finite and >= 0, got {seconds}"
        )));
    }
    let n = (seconds / period).round();
    if n > MAX_STEPS as f64 {
        return Err(PyValueError::new_err(format!(
            "seconds = {seconds} is {n} control periods; at most {MAX_STEPS} per rollout"
        )));
    }
    Ok(n as usize)
}

/// The state-feedback policy `u = -K x` for a checked gain `K` (rows as
/// [`Machine::gain_rows_ok`] accepts).
pub(crate) fn gain_policy(k: DMatrix<f64>) -> impl FnMut(&[f64]) -> Vec<f64> {
    move |x| (-(&k * DVector::from_column_slice(x))).as_slice().to_vec()
}
