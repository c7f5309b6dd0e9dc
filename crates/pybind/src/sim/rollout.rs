//! `Robot.rollout`: a closed loop of a controller (a Python callable or a gain) with the sim,
//! recorded sample by sample, stopped by a fall (the true tilt past the safety layer's limit)
//! and interruptible by Ctrl-C (the loop runs in slices of [`SLICE`] wall time between which
//! Python's signal handlers run).

use std::time::{Duration, Instant};

use nalgebra::{DMatrix, DVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use upright_sim::SimError;

use super::journal::Journal;
use super::machine::{Frame, Machine};

/// Longest stretch of a gain rollout between two runs of Python's signal handlers: Ctrl-C stops
/// it within this (plus one control period).
pub(crate) const SLICE: Duration = Duration::from_millis(50);

/// Longest rollout, in control periods (bounds the memory a typo in `seconds` can ask for).
pub(crate) const MAX_STEPS: usize = 2_000_000;

/// What a rollout recorded: row k is control instant k, the command rows the commands from
/// instant k to k + 1 (`requested`: what the controller asked for; `command`: what reached the
/// motors after the input effects and the drives' limits).
pub(crate) struct Trace {
    t: Vec<f64>,
    sensors: Vec<f64>,
    fresh: Vec<bool>,
    command: Vec<f64>,
    requested: Vec<f64>,
    state: Vec<f64>,
    /// When and where the tilt limit was passed, if it was: `(time, state)`.
    fall: Option<(f64, Vec<f64>)>,
    /// Control periods still to run.
    remaining: usize,
    sensor_count: usize,
    actuator_count: usize,
    states: usize,
}

/// A controller inside the loop: `state -> u`, in the model's inputs (see [`Machine::command`]).
pub(crate) type Policy<'a> = dyn FnMut(&[f64]) -> Vec<f64> + Send + 'a;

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
            requested: Vec::with_capacity(steps * nu),
            state: Vec::with_capacity(steps * states),
            fall: None,
            remaining: steps,
            sensor_count: ny,
            actuator_count: nu,
            states,
        }
    }

    /// Records one instant: its time, sensors, true state and the command requested after it
    /// (the applied one follows with [`Trace::applied`] once the step ran).
    fn push(&mut self, t: f64, frame: &Frame, x: &[f64], requested: &[f64]) {
        self.t.push(t);
        self.sensors.extend_from_slice(&frame.values);
        self.fresh.extend_from_slice(&frame.fresh);
        self.requested.extend_from_slice(requested);
        self.state.extend_from_slice(x);
    }

    /// Records what reached the motors over the period just run.
    fn applied(&mut self, applied: &[f64]) {
        self.command.extend_from_slice(applied);
        self.remaining -= 1;
    }

    /// Whether the rollout is over (every period run, or a fall).
    pub(crate) fn done(&self) -> bool {
        self.remaining == 0 || self.fall.is_some()
    }

    /// Checks the true state `x` at time `t` against the tilt limit; records a fall.
    fn fell(&mut self, tilt: Option<(usize, f64)>, t: f64, x: &[f64]) -> bool {
        match tilt {
            Some((i, limit)) if x[i].abs() > limit => {
                self.fall = Some((t, x.to_vec()));
                true
            }
            _ => false,
        }
    }

    /// The record as a dict: numpy arrays `t` (N,), `sensors` (N, sensors), `fresh`
    /// (N, sensors) bool, `command` and `requested` (N, actuators), `state` (N, n); and
    /// `fell` (bool), `fall_time` (s or None), `fall_state` (n,) or None.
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
        let requested = Array2::from_shape_vec((n, nu), self.requested).map_err(shaped)?;
        d.set_item("requested", requested.into_pyarray(py))?;
        d.set_item("fell", self.fall.is_some())?;
        let (fall_time, fall_state) = match self.fall {
            Some((t, x)) => (Some(t), Some(PyArray1::from_vec(py, x))),
            None => (None, None),
        };
        d.set_item("fall_time", fall_time)?;
        d.set_item("fall_state", fall_state)?;
        let state = Array2::from_shape_vec((n, self.states), self.state).map_err(shaped)?;
        d.set_item("state", state.into_pyarray(py))?;
        Ok(d)
    }
}

/// Where a rollout runs: the robot, its history and the sensors at the current instant.
pub(crate) struct Loop<'a> {
    /// The robot.
    pub(crate) machine: &'a mut Machine,
    /// Its history (every step is recorded).
    pub(crate) journal: &'a mut Journal,
    /// The sensor frame at the current instant, left at the last one.
    pub(crate) last: &'a mut Frame,
    /// The fall check: state index and tilt limit, `None` not to stop.
    pub(crate) tilt: Option<(usize, f64)>,
}

/// An empty record for `steps` periods of `machine`.
pub(crate) fn trace(machine: &Machine, steps: usize) -> Trace {
    Trace::for_machine(machine, steps)
}

/// Continues `trace` for up to `slice` of wall time, asking `policy(state)` for each command;
/// returns when the rollout is done or the slice is spent.
pub(crate) fn run(
    lp: Loop<'_>,
    trace: &mut Trace,
    policy: &mut Policy<'_>,
    slice: Duration,
) -> Result<(), RolloutError> {
    let start = Instant::now();
    let Loop {
        machine,
        journal,
        last,
        tilt,
    } = lp;
    while !trace.done() && start.elapsed() < slice {
        let x = machine.state();
        if trace.fell(tilt, machine.time(), &x) {
            break;
        }
        let u = machine.command(&policy(&x)).ok_or_else(|| {
            RolloutError::Py(PyValueError::new_err(
                "internal error in upright: the gain's rows do not match the robot's inputs",
            ))
        })?;
        trace.push(machine.time(), last, &x, &u);
        journal.step(&u, true);
        *last = machine.step(&u, true).map_err(RolloutError::Sim)?;
        trace.applied(machine.applied());
    }
    Ok(())
}

/// [`run`] for a Python controller `controller(sensors) -> command` (a command as `step` takes
/// it): the robot is borrowed only around each physics step, so the controller may read
/// `state` (or push the robot) while the loop runs.
pub(crate) fn run_callable(
    robot: &Bound<'_, super::PyRobot>,
    trace: &mut Trace,
    controller: &Bound<'_, PyAny>,
    tilt: Option<(usize, f64)>,
) -> PyResult<Result<(), RolloutError>> {
    let py = robot.py();
    while !trace.done() {
        let (frame, x, t) = {
            let me = robot.try_borrow()?;
            (me.last.clone(), me.machine.state(), me.machine.time())
        };
        if trace.fell(tilt, t, &x) {
            break;
        }
        let called = py
            .check_signals()
            .and_then(|()| controller.call1((PyArray1::from_slice(py, &frame.values),)));
        let out = match called {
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
        me.journal.step(&u, true);
        let next = crate::errors::guard(|| Ok(me.machine.step(&u, true)))?;
        match next {
            Ok(frame) => me.last = frame,
            Err(e) => return Ok(Err(RolloutError::Sim(e))),
        }
        trace.applied(me.machine.applied());
    }
    Ok(Ok(()))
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
