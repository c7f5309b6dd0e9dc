//! The safety layer, stepped from Python.
//!
//! The core's `Safety<NY, NU>` is sized at compile time. This adapter runs the single
//! instantiation `Safety<MAX_SENSORS, MAX_ACTUATORS>` and pads every problem up to it with
//! channels that can never trip or limit: a padding sensor is always fresh, reads 0 and has no
//! window or watchdog; a padding actuator is commanded 0 inside the window `[0, 0]` with no rate
//! limit. So any size up to [`MAX_SENSORS`] sensor channels and [`MAX_ACTUATORS`] actuators runs
//! the core's own logic unchanged, and trip reasons always name a real channel.
#![allow(non_snake_case)]

use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use upright_core::{Safety, SafetyLimits, SensorFrame, TripReason, Window};

use crate::convert::{expect_len, vector, Finite};
use crate::errors::{guard, limits_error};
use crate::tape::Tape;

/// Most sensor channels a Python `Safety` can watch.
pub(crate) const MAX_SENSORS: usize = 64;
/// Most actuators a Python `Safety` can drive.
pub(crate) const MAX_ACTUATORS: usize = 16;

type CoreSafety = Safety<MAX_SENSORS, MAX_ACTUATORS>;

/// Reads one `(min, max)` window; `None` is unbounded when `allow_none`.
fn window(what: &str, ob: &Bound<'_, PyAny>, allow_none: bool) -> PyResult<Window> {
    if ob.is_none() && allow_none {
        return Ok(Window::UNBOUNDED);
    }
    let pair: Vec<f64> = ob.extract().map_err(|_| {
        PyTypeError::new_err(format!("{what} must be a (min, max) pair of numbers"))
    })?;
    let [min, max] = pair[..] else {
        return Err(PyTypeError::new_err(format!(
            "{what} must be a (min, max) pair of numbers, got {} numbers",
            pair.len()
        )));
    };
    if min.partial_cmp(&max).is_none_or(|o| o.is_gt()) {
        return Err(PyValueError::new_err(format!(
            "{what} = ({min}, {max}) is empty or NaN (need min <= max)"
        )));
    }
    Ok(Window { min, max })
}

/// Reads a per-channel list of `len` values, or one value for all, or `None` for `default`.
fn per_channel<T: Copy + for<'a, 'py> FromPyObject<'a, 'py>>(
    what: &str,
    ob: Option<&Bound<'_, PyAny>>,
    len: usize,
    default: T,
) -> PyResult<Vec<T>> {
    let Some(ob) = ob else {
        return Ok(vec![default; len]);
    };
    if let Ok(one) = ob.extract::<T>() {
        return Ok(vec![one; len]);
    }
    let values: Vec<T> = ob.extract().map_err(|_| {
        PyTypeError::new_err(format!("{what} must be a number or a sequence of numbers"))
    })?;
    if values.len() != len {
        return Err(PyValueError::new_err(format!(
            "{what} has {} entries, expected {len}",
            values.len()
        )));
    }
    Ok(values)
}

fn trip_dict<'py>(py: Python<'py>, reason: TripReason) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match reason {
        TripReason::EStop => d.set_item("kind", "estop")?,
        TripReason::NonFiniteSensor { channel } => {
            d.set_item("kind", "non_finite_sensor")?;
            d.set_item("channel", channel)?;
        }
        TripReason::NonFiniteCommand { actuator } => {
            d.set_item("kind", "non_finite_command")?;
            d.set_item("actuator", actuator)?;
        }
        TripReason::SensorOutOfWindow { channel, value } => {
            d.set_item("kind", "sensor_out_of_window")?;
            d.set_item("channel", channel)?;
            d.set_item("value", value)?;
        }
        TripReason::Tilt { angle } => {
            d.set_item("kind", "tilt")?;
            d.set_item("angle", angle)?;
        }
        TripReason::CommandTimeout { missed_cycles } => {
            d.set_item("kind", "command_timeout")?;
            d.set_item("missed_cycles", missed_cycles)?;
        }
        TripReason::Watchdog {
            channel,
            stale_cycles,
        } => {
            d.set_item("kind", "watchdog")?;
            d.set_item("channel", channel)?;
            d.set_item("stale_cycles", stale_cycles)?;
        }
    }
    Ok(d)
}

/// The safety layer between a controller and the actuators: command windows, rate limits,
/// sensor windows, a tilt cutoff and a watchdog. Trips latch until `rearm()`. Any size up to
/// `MAX_SENSORS` sensor channels and `MAX_ACTUATORS` actuators.
///
/// >>> s = upright.Safety(command=[(-1, 1)], sensors=2, tilt=(0, 0.5))
/// >>> out, enable, status = s.check([0.1, 0.0], [3.0])
/// >>> out.tolist(), enable, status["limited"]
/// ([1.0], True, [True])
/// >>> out, enable, status = s.check([0.7, 0.0], [0.2])
/// >>> out.tolist(), enable, status["tripped"]
/// ([0.0], False, {'kind': 'tilt', 'angle': 0.7})
#[pyclass(name = "Safety", module = "upright")]
pub(crate) struct PySafety {
    inner: CoreSafety,
    sensors: usize,
    actuators: usize,
    /// The construction arguments (a deep copy) and every call that changed the layer since:
    /// a pickled layer is built again and does them again (the core's layer is deterministic),
    /// which gives the same layer bit for bit (rate limiter, watchdog counters, latched trip).
    args: Py<PyTuple>,
    history: Tape,
}

/// The kinds of call a layer's [`Tape`] holds (a check's numbers: sensors, then command).
const CHECK: u8 = 0;
const ESTOP: u8 = 1;
const REARM: u8 = 2;

#[pymethods]
impl PySafety {
    /// `Safety(command, sensors, rate=None, tilt=None, max_stale_cycles=None)`.
    ///
    /// - `command`: one `(min, max)` window per actuator (their number is the actuator count).
    /// - `sensors`: the number of sensor channels, or one `(min, max)` window or `None` per channel.
    /// - `rate`: largest change of each command per cycle, one number for all or one per actuator
    ///   (`None`: no rate limit).
    /// - `tilt`: `(channel, max_abs_angle)` tilt cutoff, or `None`.
    /// - `max_stale_cycles`: most consecutive cycles a channel may go without a fresh sample, one
    ///   number or one per channel (`None`: no watchdog).
    #[new]
    #[pyo3(signature = (command, sensors, rate = None, tilt = None, max_stale_cycles = None))]
    fn new(
        py: Python<'_>,
        command: Vec<Bound<'_, PyAny>>,
        sensors: &Bound<'_, PyAny>,
        rate: Option<&Bound<'_, PyAny>>,
        tilt: Option<(usize, f64)>,
        max_stale_cycles: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let given = (command.clone(), sensors, rate, tilt, max_stale_cycles).into_pyobject(py)?;
        let args = py
            .import("copy")?
            .call_method1("deepcopy", (given,))?
            .cast_into::<PyTuple>()?
            .unbind();
        let actuators = command.len();
        if actuators == 0 || actuators > MAX_ACTUATORS {
            return Err(PyValueError::new_err(format!(
                "command has {actuators} windows: between 1 and {MAX_ACTUATORS} actuators are supported"
            )));
        }
        let sensor_windows: Vec<Window> = if let Ok(count) = sensors.extract::<usize>() {
            vec![Window::UNBOUNDED; count]
        } else {
            let items: Vec<Bound<'_, PyAny>> = sensors.extract().map_err(|_| {
                PyTypeError::new_err("sensors must be a channel count or a list of windows")
            })?;
            items
                .iter()
                .enumerate()
                .map(|(i, w)| window(&format!("sensors[{i}]"), w, true))
                .collect::<PyResult<_>>()?
        };
        let count = sensor_windows.len();
        if count > MAX_SENSORS {
            return Err(PyValueError::new_err(format!(
                "{count} sensor channels: at most {MAX_SENSORS} are supported"
            )));
        }
        if let Some((channel, _)) = tilt {
            if channel >= count {
                return Err(PyValueError::new_err(format!(
                    "tilt channel {channel} does not exist ({count} sensor channels)"
                )));
            }
        }
        let rates = per_channel("rate", rate, actuators, f64::INFINITY)?;
        let stale = per_channel("max_stale_cycles", max_stale_cycles, count, u32::MAX)?;
        let mut limits = SafetyLimits {
            command: [Window { min: 0.0, max: 0.0 }; MAX_ACTUATORS],
            rate: [f64::INFINITY; MAX_ACTUATORS],
            sensor: [Window::UNBOUNDED; MAX_SENSORS],
            tilt,
            max_stale_cycles: [u32::MAX; MAX_SENSORS],
        };
        for (i, w) in command.iter().enumerate() {
            limits.command[i] = window(&format!("command[{i}]"), w, false)?;
        }
        limits.rate[..actuators].copy_from_slice(&rates);
        limits.sensor[..count].copy_from_slice(&sensor_windows);
        limits.max_stale_cycles[..count].copy_from_slice(&stale);
        let inner = CoreSafety::new(limits).map_err(limits_error)?;
        Ok(Self {
            inner,
            sensors: count,
            actuators,
            args,
            history: Tape::default(),
        })
    }

    /// Screens one command against the latest sensors:
    /// `out, enable, status = safety.check(sensors, command, fresh=None)`.
    ///
    /// `sensors` (one value per channel, NaN allowed: it trips when fresh), `command` (one per
    /// actuator, NaN allowed: it trips), `fresh` (one bool per channel, default all fresh).
    /// `out` is always inside the command windows; while tripped it is the safe command and
    /// `enable` is `False`. `status` is `{"tripped": None or a reason dict, "limited": [bool]}`.
    #[pyo3(signature = (sensors, command, fresh = None))]
    fn check<'py>(
        &mut self,
        py: Python<'py>,
        sensors: &Bound<'py, PyAny>,
        command: &Bound<'py, PyAny>,
        fresh: Option<Vec<bool>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, bool, Bound<'py, PyDict>)> {
        let y = vector("sensors", sensors, Finite::Allowed)?;
        expect_len("sensors", &y, self.sensors, "one value per sensor channel")?;
        let u = vector("command", command, Finite::Allowed)?;
        expect_len("command", &u, self.actuators, "one value per actuator")?;
        let fresh = fresh.unwrap_or_else(|| vec![true; self.sensors]);
        if fresh.len() != self.sensors {
            return Err(PyValueError::new_err(format!(
                "fresh has {} entries, expected {} (one per sensor channel)",
                fresh.len(),
                self.sensors
            )));
        }
        let mut frame = SensorFrame::<MAX_SENSORS> {
            values: [0.0; MAX_SENSORS],
            fresh: [true; MAX_SENSORS],
            stamp_ns: 0,
        };
        frame.values[..self.sensors].copy_from_slice(y.as_slice());
        frame.fresh[..self.sensors].copy_from_slice(&fresh);
        let mut cmd = [0.0; MAX_ACTUATORS];
        cmd[..self.actuators].copy_from_slice(u.as_slice());
        let numbers: Vec<f64> = y.iter().chain(u.iter()).copied().collect();
        self.history.record(CHECK, &numbers, &fresh);
        let (out, status) = guard(|| Ok(self.inner.check(&frame, &cmd)))?;
        let status_dict = PyDict::new(py);
        status_dict.set_item("tripped", self.tripped(py)?)?;
        status_dict.set_item("limited", status.limited[..self.actuators].to_vec())?;
        Ok((
            PyArray1::from_slice(py, &out.values[..self.actuators]),
            out.enable,
            status_dict,
        ))
    }

    /// Trips the layer by hand (latched until `rearm`).
    fn estop(&mut self) {
        self.history.record(ESTOP, &[], &[]);
        self.inner.estop();
    }

    /// Clears a latched trip; the next `check` trips again if the cause persists.
    fn rearm(&mut self) {
        self.history.record(REARM, &[], &[]);
        self.inner.rearm();
    }

    /// A copy in the same state (`copy.copy`).
    fn __copy__(&self, py: Python<'_>) -> Self {
        Self {
            inner: self.inner.clone(),
            sensors: self.sensors,
            actuators: self.actuators,
            args: self.args.clone_ref(py),
            history: self.history.clone(),
        }
    }

    /// A copy in the same state (`copy.deepcopy`): the layer shares nothing mutable.
    fn __deepcopy__(&self, py: Python<'_>, _memo: &Bound<'_, PyAny>) -> Self {
        self.__copy__(py)
    }

    /// Pickling: the layer is built again from its arguments and its history since (checks,
    /// e-stops, re-arms) replayed, which gives the same layer bit for bit.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        self.history.complete("safety layer")?;
        let rebuild = py.import("upright._pickle")?.getattr("safety")?;
        let history = PyList::empty(py);
        for (kind, values, flags) in self.history.iter() {
            let item = match kind {
                CHECK => {
                    let (y, u) = values.split_at(self.sensors);
                    ("check", y.to_vec(), u.to_vec(), flags.to_vec())
                        .into_pyobject(py)?
                        .into_any()
                }
                ESTOP => ("estop",).into_pyobject(py)?.into_any(),
                _ => ("rearm",).into_pyobject(py)?.into_any(),
            };
            history.append(item)?;
        }
        let state = (self.args.bind(py).clone(), history).into_pyobject(py)?;
        PyTuple::new(py, [rebuild, state.into_any()])
    }

    /// Replays a pickled history (see `__reduce__`); for `upright._pickle.safety`.
    fn _replay(&mut self, py: Python<'_>, history: &Bound<'_, PyAny>) -> PyResult<()> {
        for item in history.try_iter()? {
            let item = item?;
            let kind: String = item.get_item(0)?.extract()?;
            match kind.as_str() {
                "check" => {
                    let fresh: Vec<bool> = item.get_item(3)?.extract()?;
                    self.check(py, &item.get_item(1)?, &item.get_item(2)?, Some(fresh))?;
                }
                "estop" => self.estop(),
                "rearm" => self.rearm(),
                other => {
                    return Err(PyValueError::new_err(format!(
                    "a safety layer's history holds check, estop and rearm entries, not {other:?}"
                )))
                }
            }
        }
        Ok(())
    }

    /// The latched trip reason as a dict (`{"kind": ..., ...}`), or `None` while armed.
    #[getter]
    fn tripped<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner.tripped().map(|r| trip_dict(py, r)).transpose()
    }

    /// Number of sensor channels.
    #[getter]
    fn n_sensors(&self) -> usize {
        self.sensors
    }

    /// Number of actuators.
    #[getter]
    fn n_actuators(&self) -> usize {
        self.actuators
    }

    fn __repr__(&self) -> String {
        format!(
            "Safety(sensors={}, actuators={}, tripped={})",
            self.sensors,
            self.actuators,
            if self.inner.tripped().is_some() {
                "True"
            } else {
                "False"
            }
        )
    }
}
