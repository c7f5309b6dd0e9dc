//! `upright.sim`: the simulated robots (`upright-sim`), stepped or rolled out from Python.
//!
//! Files: [`kwargs`] (reading keyword arguments), [`config`] (a built-in robot: its robot file
//! and its keywords put onto it), [`file_robot`] (a robot from its TOML and URDF), [`machine`]
//! (every robot behind one interface, frames sized at run time),
//! [`continuous`] (a sampled model's continuous-time counterpart), [`rollout`] (closed loops),
//! [`spec`] (how a robot was built) and [`journal`] (what was done to it since: copies and
//! pickles); this file holds the Python classes and the submodule.

pub(crate) mod config;
pub(crate) mod continuous;
pub(crate) mod file_robot;
pub(crate) mod journal;
pub(crate) mod kwargs;
pub(crate) mod machine;
pub(crate) mod rollout;
pub(crate) mod spec;

use std::path::PathBuf;

use crate::convert::{expect_len, expect_shape, matrix, to_py_matrix, vector, Finite};
use crate::errors::{compute, sim_error};
use file_robot::Scenario;
use journal::{Journal, Op};
use machine::{Frame, Machine};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rollout::{RolloutError, Trace};
use spec::Spec;

/// `(A, B)` as numpy arrays.
type Model<'py> = (
    Bound<'py, numpy::PyArray2<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
);

/// A simulated robot run: `Robot(path)` builds a robot from its file (`robots/x.toml` naming a
/// URDF); `Bbot` and `Doggo` are the two built-in robots, subclasses of it.
///
/// `step(command)` applies a command for one control period and returns the sensors at the
/// next control instant; `state` is the true state in the linear model's coordinates;
/// `linearize()` the model about upright; `rollout(controller, seconds)` a closed loop.
///
/// A robot file runs its `[sim]` scenario: the tilt `initial_pitch` on the tilt channel's
/// state and the push `push_impulse` at `push_at_s` (keyword arguments override them;
/// `push_impulse=0` removes the push). Its commands are model inputs (one per entry of
/// `lqr.r_diag`, the columns of `linearize()`'s B), sent to each actuator as
/// `direction × scale × u[model_input]` clipped to its `limit`, as the runtime's controller does.
///
/// From the repository's root: `upright.sim.Robot("robots/reaction_wheel.toml")` has
/// `state_names` `['pendulum_angle', 'wheel_angle', 'pendulum_rate', 'wheel_rate']` and
/// `linearize(discrete=True)` gives `Ad` 4×4 and `Bd` 4×1 (the wheel current, A).
#[pyclass(name = "Robot", module = "upright.sim", subclass)]
pub(crate) struct PyRobot {
    pub(super) machine: Machine,
    /// The sensor frame at the current control instant.
    pub(super) last: Frame,
    /// How the robot was built.
    spec: Spec,
    /// What was done to it since.
    pub(super) journal: Journal,
}

impl PyRobot {
    fn new(py: Python<'_>, spec: Spec) -> PyResult<Self> {
        let mut machine = spec.build(py)?;
        let last = machine.frame().map_err(|e| sim_error(py, e))?;
        Ok(Self {
            machine,
            last,
            spec,
            journal: Journal::default(),
        })
    }

    /// Sets the true state and records it; `ValueError` naming the entries the physics did
    /// not take.
    fn assign_state(&mut self, x: &[f64]) -> PyResult<()> {
        let n = self.machine.state_names().len();
        if x.len() != n {
            return Err(PyValueError::new_err(format!(
                "state has shape ({},), expected ({n},) ({})",
                x.len(),
                self.machine.state_names().join(", ")
            )));
        }
        let before = self.machine.state();
        self.journal.record(Op::State(x.to_vec()));
        let dropped = self.machine.set_state(x);
        if dropped.is_empty() {
            return Ok(());
        }
        // Put the robot back where it was, so that a refused assignment changes nothing.
        self.journal.record(Op::State(before.clone()));
        self.machine.set_state(&before);
        let what: Vec<String> = dropped
            .iter()
            .map(|(name, want, got)| format!("{name} = {want} (it reads {got})"))
            .collect();
        Err(PyValueError::new_err(format!(
            "state: the simulation cannot take {}; the robot is left as it was",
            what.join(", ")
        )))
    }

    /// Does `op` again (replaying a copy's history) and records it.
    fn redo(&mut self, py: Python<'_>, op: Op) -> PyResult<()> {
        match &op {
            Op::Step { command, enable } => {
                self.journal.record(op.clone());
                self.last = self
                    .machine
                    .step(command, *enable)
                    .map_err(|e| sim_error(py, e))?;
            }
            Op::Push(impulse) => {
                self.journal.record(op.clone());
                self.machine.push(*impulse).map_err(|e| sim_error(py, e))?;
            }
            Op::State(x) => {
                self.journal.record(op.clone());
                self.machine.set_state(x);
            }
            Op::Linearize(discrete) => {
                self.journal.record(op.clone());
                self.machine
                    .model(*discrete)
                    .map_err(PyValueError::new_err)?;
            }
        }
        Ok(())
    }

    /// Reads a command as [`Machine::command`] takes it and returns the actuator commands.
    fn read_command(&self, name: &str, ob: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let u = vector(name, ob, Finite::Required)?;
        self.machine.command(u.as_slice()).ok_or_else(|| {
            PyValueError::new_err(format!(
                "{name} has shape ({},), expected {} ({})",
                u.len(),
                self.machine.command_lengths(),
                self.machine.actuator_names().join(", ")
            ))
        })
    }
}

fn frame_values<'py>(py: Python<'py>, frame: &Frame) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, &frame.values)
}

/// `e` with the rows a rollout recorded before it as `.rollout` (best effort: `e` is raised
/// either way).
fn with_partial(py: Python<'_>, e: PyErr, trace: Trace) -> PyErr {
    if let Ok(d) = trace.into_dict(py) {
        let _ = e.value(py).setattr("rollout", d);
    }
    e
}

impl PyRobot {
    /// A gain rollout, in slices of [`rollout::SLICE`] with the interpreter detached, Python's
    /// signal handlers run between them.
    fn run_gain(
        slf: &Bound<'_, Self>,
        trace: &mut Trace,
        policy: &mut rollout::Policy<'_>,
        tilt: Option<(usize, f64)>,
    ) -> PyResult<Result<(), RolloutError>> {
        let py = slf.py();
        while !trace.done() {
            let mut me = slf.try_borrow_mut()?;
            let PyRobot {
                machine,
                last,
                journal,
                ..
            } = &mut *me;
            let lp = rollout::Loop {
                machine,
                journal,
                last,
                tilt,
            };
            let sliced = compute(py, || rollout::run(lp, trace, policy, rollout::SLICE))?;
            drop(me);
            if let Err(e) = sliced {
                return Ok(Err(e));
            }
            if let Err(e) = py.check_signals() {
                return Ok(Err(RolloutError::Py(e)));
            }
        }
        Ok(Ok(()))
    }
}

#[pymethods]
impl PyRobot {
    /// The robot of the file `path` (a robot TOML naming its URDF, fixed base), with its
    /// `[sim]` scenario overridden where given. Raises `OSError` (`FileNotFoundError`) for a
    /// file that cannot be read and `ValueError` for one that is wrong, with the file, line and
    /// key.
    #[new]
    #[pyo3(signature = (path, *, seed = None, initial_pitch = None, push_at_s = None, push_impulse = None))]
    fn from_file(
        py: Python<'_>,
        path: PathBuf,
        seed: Option<u64>,
        initial_pitch: Option<f64>,
        push_at_s: Option<f64>,
        push_impulse: Option<f64>,
    ) -> PyResult<Self> {
        let scenario = Scenario {
            seed,
            initial_pitch,
            push_at_s,
            push_impulse,
        };
        Self::new(py, Spec::file(path, scenario))
    }

    /// Applies `command` for one control period and returns the sensor frame at the next
    /// control instant (float64, one entry per channel of `sensor_names`). `enable=False`
    /// puts the actuators in their safe state (torque off) for the period.
    ///
    /// Raises `ValueError` for a wrong length or a non-finite command, and
    /// `SimulationDivergedError` if the physics blew up.
    #[pyo3(signature = (command, enable = true))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        command: &Bound<'py, PyAny>,
        enable: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let values = self.read_command("command", command)?;
        self.journal.step(&values, enable);
        let machine = &mut self.machine;
        let next =
            compute(py, move || machine.step(&values, enable))?.map_err(|e| sim_error(py, e))?;
        self.last = next;
        Ok(frame_values(py, &self.last))
    }

    /// Closed loop for `seconds` of sim time from the current state.
    ///
    /// `controller` is either a callable `controller(sensors) -> command` (sensors as `step`
    /// returns them, a command as `step` takes it) or a gain matrix `K` for `u = -K x` on the
    /// true `state` (Bbot: 1×5, the same PWM on both wheels, or 2×5; Doggo: 2×6; a robot file:
    /// model inputs × states). Returns a dict of arrays, row k at control instant k: `t` (N,),
    /// `sensors` (N, sensors), `fresh` (N, sensors) bool, `command` (N, actuators) (what
    /// reached the motors from instant k to k+1, after the input effects and the drives'
    /// limits), `requested` (N, actuators) (what the controller asked for), `state` (N, n);
    /// and the fall: `fell`, `fall_time` (s), `fall_state`.
    ///
    /// A fall ends the rollout: at the first instant the true tilt is past the safety layer's
    /// limit (Bbot's pitch 0.6 rad, Doggo's phi 0.4 rad, a robot file's `[safety]`
    /// `tilt_limit`), the loop stops without commanding it; `fell` is then True and
    /// `fall_time`/`fall_state` say when and where. `stop_on_fall=False` runs on regardless.
    ///
    /// Ctrl-C (any `KeyboardInterrupt` from a signal handler) stops the loop within 50 ms; the
    /// exception carries the rows recorded so far as `.rollout`, and the robot stays where the
    /// loop stopped. A callable may read `state` or call `push`; if it raises, the exception
    /// propagates (with `.rollout` too) and the robot stays where the loop stopped.
    #[pyo3(signature = (controller, seconds, *, stop_on_fall = true))]
    fn rollout<'py>(
        slf: &Bound<'py, Self>,
        controller: &Bound<'py, PyAny>,
        seconds: f64,
        stop_on_fall: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let py = slf.py();
        let (period, tilt) = {
            let me = slf.try_borrow()?;
            (me.machine.control_period(), me.machine.tilt_limit())
        };
        let tilt = tilt.filter(|_| stop_on_fall);
        let steps = rollout::steps(seconds, period)?;
        let mut trace = rollout::trace(&slf.try_borrow()?.machine, steps);
        let result = if controller.is_callable() {
            rollout::run_callable(slf, &mut trace, controller, tilt)?
        } else {
            let k = matrix("K", controller).map_err(|e| {
                if e.is_instance_of::<pyo3::exceptions::PyTypeError>(py) {
                    pyo3::exceptions::PyTypeError::new_err(format!(
                        "controller must be a callable sensors -> command or a gain matrix K: {}",
                        e.value(py)
                    ))
                } else {
                    e
                }
            })?;
            let me = slf.try_borrow()?;
            let n = me.machine.state_names().len();
            let rows = k.nrows();
            let want_rows = me.machine.gain_rows(rows);
            expect_shape("K", &k, want_rows, n, "inputs × states of linearize()")?;
            drop(me);
            let mut policy = rollout::gain_policy(k);
            Self::run_gain(slf, &mut trace, &mut policy, tilt)?
        };
        match result {
            Ok(()) => trace.into_dict(py),
            Err(RolloutError::Sim(e)) => Err(sim_error(py, e)),
            Err(RolloutError::Py(e)) => Err(with_partial(py, e, trace)),
        }
    }

    /// The linear model `(A, B)` about upright at rest, state as `state_names`, inputs as the
    /// model's (Bbot: one common-mode PWM; Doggo: knee and hip current in A; a robot file: its
    /// model inputs).
    ///
    /// `discrete=False`: continuous-time (Bbot, Doggo: the mechanics probed on the physics with
    /// each motor's linear model, per unit of actuator command; a robot file: the matrix
    /// logarithm of its sampled model, the continuous model whose ZOH it is; `ValueError` if it
    /// has none). `discrete=True`: the sampled model over one control period (measured on the
    /// physics itself, solver substeps included, what the controllers are designed on; Bbot,
    /// whose servos rapier runs implicitly: the exact ZOH of the continuous model).
    /// The run's state is restored afterwards.
    #[pyo3(signature = (discrete = false))]
    fn linearize<'py>(&mut self, py: Python<'py>, discrete: bool) -> PyResult<Model<'py>> {
        self.journal.record(Op::Linearize(discrete));
        let machine = &mut self.machine;
        let (a, b) =
            compute(py, move || machine.model(discrete))?.map_err(PyValueError::new_err)?;
        Ok((to_py_matrix(py, &a), to_py_matrix(py, &b)))
    }

    /// Pushes the body with a horizontal impulse (N·s, along +x: forward) at its centre of
    /// mass (a robot file: the link carried by the joint its tilt channel measures); the next
    /// `step` feels it.
    fn push(&mut self, py: Python<'_>, impulse: f64) -> PyResult<()> {
        if !impulse.is_finite() {
            return Err(PyValueError::new_err(format!(
                "impulse is not finite ({impulse})"
            )));
        }
        if let Some(why) = self.machine.cannot_push() {
            return Err(PyValueError::new_err(why));
        }
        self.journal.record(Op::Push(impulse));
        let machine = &mut self.machine;
        compute(py, move || machine.push(impulse))?.map_err(|e| sim_error(py, e))
    }

    /// The true state, in the linear model's coordinates (`state_names`). Assigning a vector
    /// sets it in place (time, effects and sensor streams go on; the sensors see it from the
    /// next `step`); `ValueError` for a wrong length, a non-finite entry, or an entry the
    /// physics cannot take (named; the robot is then left as it was).
    #[getter]
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.machine.state())
    }

    #[setter]
    fn set_state(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        let x = vector("state", x, Finite::Required)?;
        self.assign_state(x.as_slice())
    }

    /// Starts the run again: the robot is rebuilt as it was constructed (with `seed` instead
    /// of its seed, if given: `reset(seed=s)` then runs as the constructor with `seed=s`
    /// would), time 0; then `state`, if given, is assigned as `robot.state = state` does.
    #[pyo3(signature = (state = None, seed = None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        state: Option<&Bound<'_, PyAny>>,
        seed: Option<u64>,
    ) -> PyResult<()> {
        let x = match state {
            Some(s) => {
                let x = vector("state", s, Finite::Required)?;
                expect_len(
                    "state",
                    &x,
                    self.machine.state_names().len(),
                    "one entry per state",
                )?;
                Some(x)
            }
            None => None,
        };
        let spec = match seed {
            Some(seed) => self.spec.with_seed(py, seed)?,
            None => self.spec.with_seed_kept(py)?,
        };
        *self = Self::new(py, spec)?;
        match x {
            Some(x) => self.assign_state(x.as_slice()),
            None => Ok(()),
        }
    }

    /// Pickling and `copy.deepcopy`: the robot is rebuilt from its construction arguments and
    /// its history since then (steps, pushes, state assignments, linearizations) is replayed,
    /// which gives the same run bit for bit (the physics has no state that can be saved, but
    /// it is deterministic); a copy of a long run takes as long to make as the run took.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let rebuild = py.import("upright.sim")?.getattr("_rebuild")?;
        let (kind, args) = self.spec.to_py(py)?;
        let state = (kind, args, self.journal.to_py(py)?).into_pyobject(py)?;
        PyTuple::new(py, [rebuild, state.into_any()])
    }

    /// Replays a history (see `__reduce__`); for `upright.sim._rebuild`.
    fn _replay(&mut self, py: Python<'_>, history: &Bound<'_, PyAny>) -> PyResult<()> {
        for op in Journal::from_py(history)? {
            self.redo(py, op)?;
        }
        Ok(())
    }

    /// The sensor frame at the current control instant.
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        frame_values(py, &self.last)
    }

    /// Which channels of `sensors` are fresh (the others repeat their last value).
    #[getter]
    fn fresh<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, &self.last.fresh)
    }

    /// Sim time of the current control instant (s).
    #[getter]
    fn time(&self) -> f64 {
        self.machine.time()
    }

    /// Control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.machine.control_period()
    }

    /// The largest |value| of each entry of a `step` command the motors take unclipped (Bbot:
    /// 885 PWM per wheel; Doggo: the ODrive's 40 A; a robot file: each model input's actuator
    /// limit, `inf` where none applies).
    #[getter]
    fn command_limits(&self) -> Vec<f64> {
        self.machine.command_limits()
    }

    /// `(state index, limit in rad)` of the fall check a rollout stops at (the safety layer's
    /// tilt limit), or `None` for a robot file without one.
    #[getter]
    fn tilt_limit(&self) -> Option<(usize, f64)> {
        self.machine.tilt_limit()
    }

    /// Names of `state`'s entries.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.machine.state_names()
    }

    /// Names of the sensor channels, in frame order.
    #[getter]
    fn sensor_names(&self) -> Vec<String> {
        self.machine.sensor_names()
    }

    /// Names of the actuators, in command order.
    #[getter]
    fn actuator_names(&self) -> Vec<String> {
        self.machine.actuator_names()
    }

    /// The effects that are on in this run (identification ground truth): a list of dicts
    /// `{"kind", "target", "parameters": {name: value}, "declared"}`.
    #[getter]
    fn effects<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for r in self.machine.records() {
            let d = PyDict::new(py);
            d.set_item("kind", r.kind)?;
            d.set_item("target", &r.target)?;
            let p = PyDict::new(py);
            for (k, v) in &r.parameters {
                p.set_item(*k, *v)?;
            }
            d.set_item("parameters", p)?;
            d.set_item("declared", r.declared)?;
            list.append(d)?;
        }
        Ok(list)
    }

    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        let name = slf.get_type().name()?.to_string();
        let me = slf.borrow();
        let name = match &me.spec {
            Spec::File { .. } => format!("{name}('{}', ", me.machine.name()),
            Spec::Builtin { .. } => format!("{name}("),
        };
        Ok(format!(
            "upright.sim.{name}t={:.4} s, dt={} s, {} effects)",
            me.machine.time(),
            me.machine.control_period(),
            me.machine.records().len()
        ))
    }
}

/// The base of the built-in robots (`upright.sim.Bbot`, `upright.sim.Doggo`, defined in
/// `upright/sim.py`): the robot file the package ships for the class called `class_name`, with
/// the class's keyword arguments (effects, rates, initial state...) put onto it.
#[pyclass(name = "_Builtin", module = "upright.sim", extends = PyRobot, subclass)]
pub(crate) struct PyBuiltin;

#[pymethods]
impl PyBuiltin {
    #[new]
    #[pyo3(signature = (class_name, /, **effects))]
    fn new(
        py: Python<'_>,
        class_name: &str,
        effects: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let robot = PyRobot::new(py, Spec::builtin(py, class_name, effects)?)?;
        Ok(PyClassInitializer::from(robot).add_subclass(Self))
    }
}

/// Simulated robots (rapier3d physics built from their robot files) with unmodeled effects.
#[pymodule(name = "sim")]
pub(crate) mod sim_module {
    #[pymodule_export]
    use super::{PyBuiltin, PyRobot};
}
