//! `upright.log`: upright's MCAP logs as numpy arrays, through the log crate's reader
//! (`upright_log::read_log`), and a tiny writer for tests (`_write_test_log`).

use std::path::PathBuf;

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;
use upright_log::reader::{number, ChannelData};
use upright_log::{read_log, warnings, CycleRecord, LogHandle, LogLayout, LogWriterError};

use crate::errors::{compute, io_error, log_error, UprightError};

/// What a field's values are across a channel's messages.
enum Column {
    /// All booleans.
    Bool(Vec<bool>),
    /// Numbers (a missing or non-numeric entry is NaN).
    Number(Vec<f64>),
    /// Anything else (strings): kept as Python objects.
    Other,
}

fn column(channel: &ChannelData, field: &str) -> Column {
    let values: Vec<Option<&Value>> = channel.messages.iter().map(|m| m.get(field)).collect();
    if !values.is_empty() && values.iter().all(|v| matches!(v, Some(Value::Bool(_)))) {
        return Column::Bool(
            values
                .iter()
                .map(|v| matches!(v, Some(Value::Bool(true))))
                .collect(),
        );
    }
    // Numbers, `null` (a JSON log's NaN) and a protobuf log's "NaN"/"inf"/"-inf" doubles.
    let numeric = values.iter().all(|v| v.is_none_or(|v| number(v).is_some()));
    if numeric {
        return Column::Number(
            values
                .iter()
                .map(|v| v.and_then(number).unwrap_or(f64::NAN))
                .collect(),
        );
    }
    Column::Other
}

fn json_value<'py>(py: Python<'py>, v: Option<&Value>) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        None | Some(Value::Null) => py.None().into_bound(py),
        Some(Value::String(s)) => s.into_pyobject(py)?.into_any(),
        Some(Value::Bool(b)) => b.into_pyobject(py)?.to_owned().into_any(),
        Some(Value::Number(n)) => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        Some(other) => other.to_string().into_pyobject(py)?.into_any(),
    })
}

/// Reads an upright MCAP log: `{topic: {field: array}}`, e.g. `log["/sensors"]["pitch"]`.
///
/// Topics are the log's (`/sensors`, `/estimate`, `/command`, `/timing`, `/safety`,
/// `/log_stats`); fields are in schema order, `t` (s) first. Numeric fields are float64 arrays,
/// flags (`*_fresh`, `enabled`, `overrun`, `tripped`) bool arrays, text fields (`reason`) lists
/// of str. A file cut short by a crash is read up to its last intact record. Raises
/// `FileNotFoundError` / `OSError` for an unreadable path, `ValueError` if it is not MCAP, is
/// empty (nothing was logged) or is corrupted (the message names the file and the byte offset).
///
/// >>> import tempfile, os
/// >>> path = os.path.join(tempfile.mkdtemp(), "run.mcap")
/// >>> upright.log._write_test_log(path, 50)
/// 50
/// >>> log = upright.log.read(path)
/// >>> log["/sensors"]["pitch"].shape
/// (50,)
#[pyfunction]
pub(crate) fn read<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let contents = compute(py, move || read_log(&path))?.map_err(log_error)?;
    let out = PyDict::new(py);
    for (topic, channel) in &contents.channels {
        let fields = PyDict::new(py);
        for field in &channel.fields {
            match column(channel, field) {
                Column::Bool(v) => fields.set_item(field, PyArray1::from_vec(py, v))?,
                Column::Number(v) => fields.set_item(field, PyArray1::from_vec(py, v))?,
                Column::Other => {
                    let list = PyList::empty(py);
                    for m in &channel.messages {
                        list.append(json_value(py, m.get(field))?)?;
                    }
                    fields.set_item(field, list)?;
                }
            }
        }
        out.set_item(topic, fields)?;
    }
    Ok(out)
}

/// The log's metadata records, `{name: {key: text}}` (`upright.config` holds the robot TOML,
/// `upright.effects` the simulation's effects as JSON, `upright.summary` the counts), plus
/// `"truncated"`: where and why reading stopped early (the writer did not finish), or `None`,
/// and `"warnings"`: what the log is missing (cycles the full queue dropped, messages a channel
/// lacks against the writer's count), a list of str, empty for a complete log.
///
/// >>> import tempfile, os
/// >>> path = os.path.join(tempfile.mkdtemp(), "run.mcap")
/// >>> _ = upright.log._write_test_log(path, 5)
/// >>> upright.log.metadata(path)["truncated"] is None
/// True
/// >>> upright.log.metadata(path)["warnings"]
/// []
#[pyfunction]
pub(crate) fn metadata<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let contents = compute(py, move || read_log(&path))?.map_err(log_error)?;
    let out = PyDict::new(py);
    for (name, entries) in &contents.metadata {
        let d = PyDict::new(py);
        for (k, v) in entries {
            d.set_item(k, v)?;
        }
        out.set_item(name, d)?;
    }
    let warnings: Vec<String> = warnings(&contents).iter().map(|w| w.to_string()).collect();
    out.set_item("truncated", contents.truncated.map(|t| t.to_string()))?;
    out.set_item("warnings", warnings)?;
    Ok(out)
}

fn writer_error(e: LogWriterError) -> PyErr {
    match e {
        LogWriterError::Io { ref source, .. } => io_error(source.kind(), e.to_string()),
        LogWriterError::Layout(l) => PyValueError::new_err(l.to_string()),
        other => UprightError::new_err(other.to_string()),
    }
}

/// Writes a small synthetic log of `cycles` cycles at 200 Hz with the log crate's own
/// writer (`LogHandle`), for tests and examples; returns the records written.
///
/// Sensors `pitch` (= 0.001·k) and `rate`, estimate `pitch`, `rate`, actuator `u`
/// (= −0.5·pitch), all enabled.
#[pyfunction]
#[pyo3(name = "_write_test_log")]
pub(crate) fn write_test_log(py: Python<'_>, path: PathBuf, cycles: u64) -> PyResult<u64> {
    const MAX_CYCLES: u64 = 1_000_000;
    if cycles > MAX_CYCLES {
        return Err(PyValueError::new_err(format!(
            "cycles = {cycles}: at most {MAX_CYCLES}"
        )));
    }
    let summary = compute(py, move || -> Result<_, LogWriterError> {
        let layout = LogLayout {
            robot: "test".into(),
            sensors: vec!["pitch".into(), "rate".into()],
            states: vec!["pitch".into(), "rate".into()],
            actuators: vec!["u".into()],
        };
        // Room for every record: the writer never drops one here.
        let capacity = usize::try_from(cycles)
            .unwrap_or(usize::MAX)
            .saturating_add(1);
        let mut log = LogHandle::start_with_capacity(&path, layout, "", "[]", capacity)?;
        for k in 0..cycles {
            let pitch = 0.001 * k as f64;
            let mut r = CycleRecord {
                cycle: k,
                t_ns: k * 5_000_000,
                enabled: true,
                period_ns: 5_000_000,
                ..CycleRecord::default()
            };
            r.sensors[0] = pitch;
            r.sensors[1] = 0.2;
            r.fresh[0] = true;
            r.fresh[1] = k % 2 == 0;
            r.estimate[0] = pitch;
            r.estimate[1] = 0.2;
            r.requested[0] = -0.5 * pitch;
            r.applied[0] = -0.5 * pitch;
            log.push(r);
        }
        log.finish()
    })?
    .map_err(writer_error)?;
    Ok(summary.records)
}

/// upright's MCAP logs as numpy arrays.
#[pymodule(name = "log")]
pub(crate) mod log_module {
    #[pymodule_export]
    use super::{metadata, read, write_test_log};
}
