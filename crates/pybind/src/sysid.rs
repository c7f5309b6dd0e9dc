//! `upright.sysid`: identification (`upright-sysid`) on numpy arrays or a pandas DataFrame.
//!
//! `identify(u, y, dt, model="arx")` fits the declared model, traces the residual to the
//! effects the model lacks and returns a `Report` (the DESIGN.md JSON interface as Python
//! dicts, the JSON text itself and the HTML page). pandas is never imported: a DataFrame is
//! recognised by its `columns` attribute and read column by column.

use std::str::FromStr;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};
use upright_sysid::trace::TraceOptions;
use upright_sysid::{Dataset, EffectKind, IdentifyOptions, ModelSpec, Report};

use crate::convert::{vector, Finite};
use crate::errors::{compute_interruptible, sysid_error, UprightError};

/// The JSON text `value` as Python objects (dicts, lists, floats; NaN is `None`).
fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

fn serialized(text: serde_json::Result<String>) -> PyResult<String> {
    text.map_err(|e| UprightError::new_err(format!("internal error in upright: {e}")))
}

/// Whether `ob` looks like a pandas DataFrame (numpy arrays have no `columns`).
fn is_frame(ob: &Bound<'_, PyAny>) -> bool {
    ob.hasattr("columns").unwrap_or(false)
}

/// One numeric column of a DataFrame, by name.
fn frame_column(frame: &Bound<'_, PyAny>, name: &str, what: &str) -> PyResult<Vec<f64>> {
    let columns: Vec<String> = frame
        .getattr("columns")?
        .try_iter()?
        .map(|c| c.and_then(|c| c.str().map(|s| s.to_string())))
        .collect::<PyResult<_>>()?;
    if !columns.iter().any(|c| c == name) {
        return Err(PyValueError::new_err(format!(
            "{what}: no column `{name}`; available columns: {}",
            columns.join(", ")
        )));
    }
    let series = frame.get_item(name)?;
    let values = series.call_method0("to_numpy")?;
    Ok(
        vector(&format!("{what}[{name:?}]"), &values, Finite::Required)?
            .iter()
            .copied()
            .collect(),
    )
}

/// A data set from `(u, y)` arrays sampled every `dt`, or from a DataFrame (`t` column as time
/// when `dt` is not given).
/// `data` as a path when it is a `str` or an `os.PathLike` (an upright MCAP log).
fn log_path(data: &Bound<'_, PyAny>) -> PyResult<Option<std::path::PathBuf>> {
    let os = data.py().import("os")?;
    let pathlike = os.getattr("PathLike")?;
    if data.is_instance_of::<pyo3::types::PyString>() || data.is_instance(&pathlike)? {
        return Ok(Some(data.extract()?));
    }
    Ok(None)
}

/// The `channel.field` columns `input` and `output` of the upright log at `path`, as the CLI
/// reads them (resampled to `dt` when given).
fn log_columns(
    py: Python<'_>,
    path: &std::path::Path,
    input: &str,
    output: &str,
    dt: Option<f64>,
) -> PyResult<Dataset> {
    let owned = path.to_path_buf();
    let log = crate::errors::compute(py, move || upright_log::read_log(&owned))?
        .map_err(crate::errors::log_error)?;
    upright_log::log_dataset(path, &log, &[input, output], dt)
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The columns `input` and `output` (`channel.field`) of a `upright.log.read` dict
/// (`{"/channel": {"t": ..., "field": ...}}`), on the input channel's `t` unless `dt` is given.
fn read_dict(
    data: &Bound<'_, PyAny>,
    input: &str,
    output: &str,
    dt: Option<f64>,
    what: &str,
) -> PyResult<Dataset> {
    let column = |name: &str| -> PyResult<(Vec<f64>, Vec<f64>)> {
        let (channel, field) = name.split_once('.').ok_or_else(|| {
            PyValueError::new_err(format!(
                "{what}: `{name}` is not `channel.field` (a upright.log.read dict's columns are named so)"
            ))
        })?;
        let fields = data.get_item(format!("/{channel}")).map_err(|_| {
            PyValueError::new_err(format!("{what}: the log has no channel `/{channel}`"))
        })?;
        let get = |key: &str| -> PyResult<Vec<f64>> {
            let values = fields.get_item(key).map_err(|_| {
                PyValueError::new_err(format!("{what}: channel `/{channel}` has no field `{key}`"))
            })?;
            Ok(
                vector(&format!("{what} {name}"), &values, Finite::Required)?
                    .iter()
                    .copied()
                    .collect(),
            )
        };
        Ok((get("t")?, get(field)?))
    };
    let ((t, u), (t_out, yv)) = (column(input)?, column(output)?);
    if t != t_out {
        return Err(PyValueError::new_err(format!(
            "{what}: `{input}` and `{output}` are sampled at different times; give dt to resample, or use the log's path"
        )));
    }
    let names = vec![input.to_string(), output.to_string()];
    let py = data.py();
    Dataset::from_timed_columns(names, &t, vec![u, yv], dt).map_err(|e| sysid_error(py, e))
}

fn dataset(
    data: &Bound<'_, PyAny>,
    y: Option<&Bound<'_, PyAny>>,
    dt: Option<f64>,
    input: &str,
    output: &str,
    what: &str,
) -> PyResult<Dataset> {
    let py = data.py();
    if let Some(path) = log_path(data)? {
        if y.is_some() {
            return Err(PyTypeError::new_err(format!(
                "{what}: with an MCAP log, name the columns with input= and output= (`channel.field`) instead of passing y"
            )));
        }
        return log_columns(py, &path, input, output, dt);
    }
    if data.is_instance_of::<pyo3::types::PyDict>() {
        return read_dict(data, input, output, dt, what);
    }
    if is_frame(data) {
        if y.is_some() {
            return Err(PyTypeError::new_err(format!(
                "{what}: with a DataFrame, name the columns with input= and output= instead of passing y"
            )));
        }
        let u = frame_column(data, input, what)?;
        let yv = frame_column(data, output, what)?;
        let names = vec![input.to_string(), output.to_string()];
        let has_t = data
            .getattr("columns")?
            .try_iter()?
            .any(|c| c.is_ok_and(|c| c.str().is_ok_and(|s| s == "t")));
        return match dt {
            Some(dt) => Dataset::from_columns(names, vec![u, yv], dt),
            None if has_t => {
                let t = frame_column(data, "t", what)?;
                Dataset::from_timed_columns(names, &t, vec![u, yv], None)
            }
            None => {
                return Err(PyValueError::new_err(format!(
                    "{what}: give dt, or a `t` column (seconds) in the DataFrame"
                )))
            }
        }
        .map_err(|e| sysid_error(py, e));
    }
    let Some(y) = y else {
        return Err(PyTypeError::new_err(format!(
            "{what}: identify(u, y, dt, ...) needs the output y (or a DataFrame with input=, output=)"
        )));
    };
    let u = vector(&format!("{what} u"), data, Finite::Required)?;
    let yv = vector(&format!("{what} y"), y, Finite::Required)?;
    if u.len() != yv.len() {
        return Err(PyValueError::new_err(format!(
            "{what}: u has {} samples and y has {}; they must be the same length",
            u.len(),
            yv.len()
        )));
    }
    let Some(dt) = dt else {
        return Err(PyValueError::new_err(format!(
            "{what}: dt (the sample time, s) is required with arrays"
        )));
    };
    let names = vec![input.to_string(), output.to_string()];
    Dataset::from_columns(
        names,
        vec![u.iter().copied().collect(), yv.iter().copied().collect()],
        dt,
    )
    .map_err(|e| sysid_error(py, e))
}

/// The validation set: a `(u, y)` pair of arrays or a DataFrame.
fn validation_set(
    ob: &Bound<'_, PyAny>,
    dt: Option<f64>,
    input: &str,
    output: &str,
) -> PyResult<Dataset> {
    if is_frame(ob) {
        return dataset(ob, None, dt, input, output, "validation");
    }
    let items: Vec<Bound<'_, PyAny>> = ob.extract().map_err(|_| {
        PyTypeError::new_err("validation must be a (u, y) pair of arrays or a DataFrame")
    })?;
    let [u, y] = &items[..] else {
        return Err(PyTypeError::new_err(format!(
            "validation must be a (u, y) pair of arrays or a DataFrame, got {} items",
            items.len()
        )));
    };
    dataset(u, Some(y), dt, input, output, "validation")
}

fn candidates(names: Vec<String>) -> PyResult<Vec<EffectKind>> {
    names
        .iter()
        .map(|n| {
            EffectKind::ALL
                .into_iter()
                .find(|k| k.name() == n)
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "unknown effect kind '{n}' (known: {})",
                        EffectKind::ALL.map(|k| k.name()).join(", ")
                    ))
                })
        })
        .collect()
}

/// Identifies the declared `model` from input `u` and output `y` sampled every `dt` seconds,
/// traces the residual to the effects the model lacks and reports before and after.
///
/// `model`: `"arx"` (ARX(1,1,1)), `"arx:na=2,nb=2,nk=1"`, or
/// `"idim[:cutoff=HZ,order=N,decimate=R,gain=G,gravity=0|1]"` (inverse dynamic model: `u` is
/// the position, `y` the effort), as `upright sysid --model`. Instead of arrays, `u` may be a
/// pandas DataFrame with `input=` / `output=` naming its columns (and its `t` column giving
/// time when `dt` is omitted). `validation`: a separate `(u, y)` pair or DataFrame; without it
/// the last `1 - estimation_fraction` of the data validate. `candidates`: effect kinds to try
/// (default all), `max_effects`: how many to accept. `input_unit` / `output_unit`: the units
/// the HTML report's axes print (`"V"`, `"rad/s"`; default: a trailing `(unit)` or `[unit]` of
/// the column name, else "units of <column>"; time axes are in s). At most 1,000,000 samples (`ValueError`
/// beyond); Ctrl-C raises `KeyboardInterrupt` at once.
///
/// >>> rng = np.random.default_rng(0)
/// >>> u = rng.uniform(-1, 1, 2000); y = np.zeros(2000)
/// >>> for k in range(1, 2000): y[k] = 0.8 * y[k - 1] + 0.5 * u[k - 1]
/// >>> report = upright.sysid.identify(u, y + 0.01 * rng.standard_normal(2000), dt=0.01)
/// >>> report.effects
/// []
/// >>> round(report.before["fit_percent"]) > 90
/// True
#[pyfunction]
#[pyo3(signature = (u, y = None, dt = None, model = "arx", *, input = "u", output = "y",
    validation = None, estimation_fraction = 0.7, candidates = None, max_effects = 4,
    input_unit = None, output_unit = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn identify(
    py: Python<'_>,
    u: &Bound<'_, PyAny>,
    y: Option<&Bound<'_, PyAny>>,
    dt: Option<f64>,
    model: &str,
    input: &str,
    output: &str,
    validation: Option<&Bound<'_, PyAny>>,
    estimation_fraction: f64,
    candidates: Option<Vec<String>>,
    max_effects: usize,
    input_unit: Option<&str>,
    output_unit: Option<&str>,
) -> PyResult<PyReport> {
    if let Some(dt) = dt {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PyValueError::new_err(format!(
                "dt must be finite and > 0, got {dt}"
            )));
        }
    }
    if input == output {
        return Err(PyValueError::new_err(format!(
            "input and output name the same column `{input}`"
        )));
    }
    let spec = ModelSpec::from_str(model).map_err(|e| sysid_error(py, e))?;
    let data = dataset(u, y, dt, input, output, "data")?;
    let validation = validation
        .map(|v| validation_set(v, dt, input, output))
        .transpose()?;
    let trace = TraceOptions {
        candidates: match candidates {
            Some(names) => self::candidates(names)?,
            None => EffectKind::ALL.to_vec(),
        },
        max_effects,
    };
    let options = IdentifyOptions {
        input: input.to_string(),
        output: output.to_string(),
        model: spec,
        validation,
        estimation_fraction,
        trace,
    };
    // On a worker thread: one fit of a million samples takes most of a second and cannot check
    // for Ctrl-C inside, so the calling thread watches for it and raises KeyboardInterrupt.
    let report = compute_interruptible(py, move |cancel| {
        upright_sysid::identify_cancellable(&data, &options, &mut |_, _| {}, cancel)
    })?
    .map_err(|e| sysid_error(py, e))?;
    let mut report = report;
    report.set_units(input_unit, output_unit);
    Ok(PyReport { report })
}

/// The result of `upright.sysid.identify`: the effects found and the error before and after.
///
/// `.effects` (list of `{"kind", "parameters", "evidence"}`, most important first; empty when
/// the declared model explains the data), `.before` / `.after` (`{"fit_percent", "rmse"}` of
/// the declared and the final model on the validation data), `.model` (declared and identified
/// parameters, and for the inverse model `relative_error_percent`), `.residual`, `.data`,
/// `.samples`, `.dt`; `.to_json()` is the DESIGN.md report text, `.html()` the page.
///
/// >>> u = np.sin(np.arange(500) * 0.37) + np.sign(np.sin(np.arange(500) * 0.05))
/// >>> y = np.r_[0.0, 0.5 * u[:-1]]
/// >>> r = upright.sysid.identify(u, y, dt=0.01)
/// >>> sorted(r.before)
/// ['fit_percent', 'rmse']
/// >>> r.to_json().startswith("{")
/// True
#[pyclass(name = "Report", module = "upright.sysid", frozen)]
pub(crate) struct PyReport {
    report: Report,
}

#[pymethods]
impl PyReport {
    /// Effects found, most important first: dicts `{"kind", "parameters", "evidence"}`.
    #[getter]
    fn effects<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(
            py,
            &serialized(serde_json::to_string(&self.report.effects))?,
        )
    }

    /// The declared model on the validation data: `{"fit_percent", "rmse"}`.
    #[getter]
    fn before<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &serialized(serde_json::to_string(&self.report.before))?)
    }

    /// The final model (declared + effects) on the validation data: `{"fit_percent", "rmse"}`.
    #[getter]
    fn after<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &serialized(serde_json::to_string(&self.report.after))?)
    }

    /// The declared and identified model (its JSON object).
    #[getter]
    fn model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &serialized(serde_json::to_string(&self.report.model))?)
    }

    /// Residual statistics before and after.
    #[getter]
    fn residual<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(
            py,
            &serialized(serde_json::to_string(&self.report.residual))?,
        )
    }

    /// Data quality: timing and warnings.
    #[getter]
    fn data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &serialized(serde_json::to_string(&self.report.data))?)
    }

    /// Samples in the data set.
    #[getter]
    fn samples(&self) -> usize {
        self.report.samples
    }

    /// Sample time (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.report.dt
    }

    /// The report as the DESIGN.md JSON text.
    fn to_json(&self) -> String {
        self.report.to_json()
    }

    /// The report as a self-contained HTML page.
    fn html(&self) -> String {
        self.report.to_html()
    }

    /// The HTML page, shown inline by Jupyter.
    fn _repr_html_(&self) -> String {
        self.report.to_html()
    }

    /// A copy: the same report (fields and plots), bit for bit.
    fn __copy__(&self) -> Self {
        Self {
            report: self.report.clone(),
        }
    }

    /// A deep copy: the report holds no Python objects, so the same as [`Self::__copy__`].
    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.__copy__()
    }

    /// Pickling: `upright.sysid._report(state)`, the state every field and plotted series
    /// with each float's bits ([`crate::report_state`]), so the unpickled report is equal
    /// field by field and renders the same page.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let load = py.import("upright.sysid")?.getattr("_report")?;
        let bytes = crate::report_state::encode(&self.report).map_err(PyValueError::new_err)?;
        let args = PyTuple::new(py, [PyBytes::new(py, &bytes)])?;
        PyTuple::new(py, [load, args.into_any()])
    }

    /// The report `__reduce__` saved; for `upright.sysid._report`.
    #[staticmethod]
    fn _from_state(state: &[u8]) -> PyResult<Self> {
        let report = crate::report_state::decode(state).map_err(PyValueError::new_err)?;
        Ok(Self { report })
    }

    fn __repr__(&self) -> String {
        let kinds: Vec<&str> = self.report.effects.iter().map(|e| e.kind.name()).collect();
        format!(
            "upright.sysid.Report(effects=[{}], fit {:.2} % -> {:.2} %)",
            kinds.join(", "),
            self.report.before.fit_percent,
            self.report.after.fit_percent
        )
    }
}

/// System identification that traces residuals to the physical effect a model lacks.
#[pymodule(name = "sysid")]
pub(crate) mod sysid_module {
    #[pymodule_export]
    use super::{identify, PyReport};
}
