//! Estimation: the steady-state Kalman gains (`kalman_gain`) and the step-by-step filter
//! (`Kalman`), over the core's dynamically sized instantiation.
#![allow(non_snake_case)] // Python-facing argument names follow the math (A, C, Qn, Rn).

use nalgebra::{DMatrix, DVector, Dyn};
use numpy::{Complex64, PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use upright_core::kalman::{CHI2_1DOF_999, CHI2_999, DEFAULT_RESYNC_AFTER, MAX_OUTPUTS};
use upright_core::{Gate, Kalman, KalmanGains};

use crate::control::{solve, LqrProblem};
use crate::convert::{
    expect_len, expect_nonempty, expect_shape, expect_square, matrix, number, to_py_complex,
    to_py_matrix, to_py_vector, vector, Finite,
};
use crate::errors::{compute, compute_cancellable, guard, kalman_error, lqr_error, Problem};
use crate::tape::Tape;

/// The model and covariances of a filter, shape-checked: `A` n×n, `C` p×n, `Qn` n×n, `Rn` p×p.
#[derive(Clone)]
struct NoiseModel {
    a: DMatrix<f64>,
    c: DMatrix<f64>,
    qn: DMatrix<f64>,
    rn: DMatrix<f64>,
}

impl NoiseModel {
    fn read(
        A: &Bound<'_, PyAny>,
        C: &Bound<'_, PyAny>,
        Qn: &Bound<'_, PyAny>,
        Rn: &Bound<'_, PyAny>,
        names: (&str, &str),
    ) -> PyResult<Self> {
        let a = matrix("A", A)?;
        let n = expect_square("A", &a)?;
        let c = matrix("C", C)?;
        let p = c.nrows();
        expect_shape("C", &c, p, n, "columns = states of A")?;
        expect_nonempty("C", p, "rows (outputs)")?;
        if p > MAX_OUTPUTS {
            return Err(PyValueError::new_err(format!(
                "C has {p} rows: at most {MAX_OUTPUTS} outputs are supported"
            )));
        }
        let qn = matrix(names.0, Qn)?;
        expect_shape(names.0, &qn, n, n, "states × states")?;
        let rn = matrix(names.1, Rn)?;
        expect_shape(names.1, &rn, p, p, "outputs × outputs, outputs = rows of C")?;
        Ok(Self { a, c, qn, rn })
    }

    /// As [`NoiseModel::read`] with the noise entering through `G` (n×w): `Qn` is then the
    /// w×w covariance of `w` and the model's state noise is `G Qn Gᵀ`. Returns `G` too.
    fn read_with_g(
        A: &Bound<'_, PyAny>,
        G: Option<&Bound<'_, PyAny>>,
        C: &Bound<'_, PyAny>,
        Qn: &Bound<'_, PyAny>,
        Rn: &Bound<'_, PyAny>,
        names: (&str, &str),
    ) -> PyResult<(Self, Option<DMatrix<f64>>)> {
        let Some(G) = G else {
            return Ok((Self::read(A, C, Qn, Rn, names)?, None));
        };
        let a = matrix("A", A)?;
        let n = expect_square("A", &a)?;
        let g = matrix("G", G)?;
        let w = g.ncols();
        expect_shape("G", &g, n, w, "rows = states of A")?;
        expect_nonempty("G", w, "columns (noise inputs)")?;
        let qn = matrix(names.0, Qn)?;
        expect_shape(
            names.0,
            &qn,
            w,
            w,
            "noise inputs × noise inputs, = columns of G",
        )?;
        // G Qn Gᵀ, symmetrized so that rounding does not read as an asymmetric covariance; an
        // asymmetric Qn is still refused.
        let spread = &g * &qn * g.transpose();
        let spread = (&spread + spread.transpose()) * 0.5;
        let asymmetry = (&qn - qn.transpose()).amax();
        if asymmetry > 1e-12 * qn.amax().max(f64::MIN_POSITIVE) {
            return Err(PyValueError::new_err(format!(
                "{0} is not symmetric (max |{0} - {0}.T| = {1})",
                names.0,
                number(asymmetry)
            )));
        }
        let m = Self::read(A, C, &numpy_matrix(Qn.py(), &spread), Rn, names)?;
        Ok((m, Some(g)))
    }
}

/// `m` as a numpy array, to go through the same checks as an argument.
fn numpy_matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyAny> {
    to_py_matrix(py, m).into_any()
}

/// Steady-state gains of the filter `x[k+1] = A x[k] + w`, `y = C x + v` (see `kalman_gain`).
///
/// >>> g = upright.kalman_gain([[1.0, 0.1], [0.0, 1.0]], [[1.0, 0.0]], np.eye(2), [[1.0]])
/// >>> bool(np.allclose(g.predictor_gain, [[1.0, 0.1], [0.0, 1.0]] @ g.filter_gain))
/// True
///
/// The two gains are kept under distinct names on purpose: `control.dlqe` returns the predictor
/// gain `A·M` under the name users expect for `M` (python-control issue #1173).
#[pyclass(name = "KalmanGains", module = "upright", frozen)]
pub(crate) struct PyKalmanGains {
    gains: KalmanGains<Dyn, Dyn>,
    /// `(A, C, Qn, Rn)` as solved (`Qn` the state noise `G Qn Gᵀ`): pickling solves again.
    inputs: NoiseModel,
}

#[pymethods]
impl PyKalmanGains {
    /// Filter (innovation) gain `M = P Cᵀ (C P Cᵀ + Rn)⁻¹`, MATLAB's `M`:
    /// `x̂[k|k] = x̂[k|k-1] + M (y - C x̂[k|k-1])`.
    #[getter]
    fn filter_gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_matrix(py, &self.gains.filter_gain)
    }

    /// Predictor gain `L = A M`, what `control.dlqe` returns:
    /// `x̂[k+1|k] = A x̂[k|k-1] + B u + L (y - C x̂[k|k-1])`.
    #[getter]
    fn predictor_gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_matrix(py, &self.gains.predictor_gain)
    }

    /// Prior (predicted) covariance: the filter DARE solution.
    #[getter]
    fn p_prior<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_matrix(py, &self.gains.p_prior)
    }

    /// Posterior covariance `(I - M C) P_prior`.
    #[getter]
    fn p_post<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_matrix(py, &self.gains.p_post)
    }

    /// Pickling and copying: `kalman_gain` solved again on the same matrices (bit for bit the
    /// same gains).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let solve = py.import("upright._upright")?.getattr("kalman_gain")?;
        let m = &self.inputs;
        let args = (
            to_py_matrix(py, &m.a),
            to_py_matrix(py, &m.c),
            to_py_matrix(py, &m.qn),
            to_py_matrix(py, &m.rn),
        );
        PyTuple::new(py, [solve, args.into_pyobject(py)?.into_any()])
    }

    fn __repr__(&self) -> String {
        let (n, p) = self.gains.filter_gain.shape();
        format!("KalmanGains(states={n}, outputs={p})")
    }
}

/// Steady-state Kalman gains: `g = kalman_gain(A, C, Qn, Rn, G=None)`.
///
/// Model `x[k+1] = A x[k] + G w`, `w ~ N(0, Qn)` (per-step covariance; `G = I` when omitted,
/// python-control's `G` otherwise);
/// `y = C x + v`, `v ~ N(0, Rn)`. `P_prior` solves the filter DARE (`scipy`'s
/// `solve_discrete_are(A.T, C.T, Qn, Rn)`). Returns a `KalmanGains` with `filter_gain` (M),
/// `predictor_gain` (A·M), `p_prior` and `p_post`.
///
/// >>> g = upright.kalman_gain([[1.0]], [[1.0]], [[1.0]], [[1.0]])
/// >>> round(float(g.filter_gain[0, 0]), 12)   # 1/φ
/// 0.61803398875
#[pyfunction]
#[pyo3(signature = (A, C, Qn, Rn, G = None))]
pub(crate) fn kalman_gain(
    py: Python<'_>,
    A: &Bound<'_, PyAny>,
    C: &Bound<'_, PyAny>,
    Qn: &Bound<'_, PyAny>,
    Rn: &Bound<'_, PyAny>,
    G: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyKalmanGains> {
    let (m, _) = NoiseModel::read_with_g(A, G, C, Qn, Rn, ("Qn", "Rn"))?;
    let inputs = m.clone();
    let gains = compute_cancellable(py, move |cancel| {
        upright_core::kalman_gain_with(&m.a, &m.c, &m.qn, &m.rn, cancel)
    })?
    .map_err(|e| lqr_error(py, e, Problem::Estimator))?;
    Ok(PyKalmanGains { gains, inputs })
}

/// `(L, P, E)`: what `dlqe` returns.
type EstimatorTriple<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<Complex64>>,
);

/// Discrete-time linear quadratic estimator, python-control's convention:
/// `L, P, E = dlqe(A, G, C, QN, RN, NN=None)` (the array form `upright.dlqe` calls).
///
/// Model `x[k+1] = A x[k] + B u[k] + G w[k]`, `y[k] = C x[k] + v[k]`, `E{wwᵀ} = QN`,
/// `E{vvᵀ} = RN`, `E{wvᵀ} = NN`. `L` is the *predictor* gain of
/// `x̂[k+1] = A x̂[k] + B u[k] + L (y[k] − C x̂[k])` (what `control.dlqe` returns; it is
/// `kalman_gain(...).predictor_gain`, the filter gain `M` is `kalman_gain(...).filter_gain`),
/// `P` the prior covariance (the filter DARE solution) and `E` the eigenvalues of `A − L C`.
/// `NN` (which python-control does not implement) gives `L = (A P Cᵀ + G NN)(C P Cᵀ + RN)⁻¹`.
///
/// >>> L, P, E = upright.dlqe([[1.0]], [[1.0]], [[1.0]], [[1.0]], [[1.0]])
/// >>> round(float(L[0, 0]), 12)   # 1/φ
/// 0.61803398875
#[pyfunction]
#[pyo3(signature = (A, G, C, QN, RN, NN = None))]
pub(crate) fn dlqe<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    G: &Bound<'py, PyAny>,
    C: &Bound<'py, PyAny>,
    QN: &Bound<'py, PyAny>,
    RN: &Bound<'py, PyAny>,
    NN: Option<&Bound<'py, PyAny>>,
) -> PyResult<EstimatorTriple<'py>> {
    let (m, g) = NoiseModel::read_with_g(A, Some(G), C, QN, RN, ("QN", "RN"))?;
    let g = g.unwrap_or_else(|| DMatrix::identity(m.a.nrows(), m.a.nrows()));
    let cross = match NN {
        Some(nn) => {
            let nn = matrix("NN", nn)?;
            expect_shape("NN", &nn, g.ncols(), m.c.nrows(), "noise inputs × outputs")?;
            Some(&g * nn)
        }
        None => None,
    };
    // The filter DARE is the regulator DARE of the dual pair (Aᵀ, Cᵀ); its gain is Lᵀ and its
    // closed loop Aᵀ − Cᵀ Lᵀ has the eigenvalues of A − L C.
    let dual = LqrProblem {
        a: m.a.transpose(),
        b: m.c.transpose(),
        q: m.qn,
        r: m.rn,
        n: cross,
    };
    let s = solve(
        py,
        dual,
        upright_core::dare_with,
        "G NN",
        Problem::Estimator,
    )?;
    Ok((
        to_py_matrix(py, &s.k.transpose()),
        to_py_matrix(py, &s.p),
        to_py_complex(py, &s.poles),
    ))
}

// The text signatures of `Kalman(...)` and `Kalman.steady_state(...)` spell the default out
// (pyo3 would print `...` for a constant); this keeps them true.
const _: () = assert!(DEFAULT_RESYNC_AFTER == 3);

/// Reads `gate`: `None`/`"off"`, `"channel"`/`"joint"` (99.9 % chi-square thresholds), or a
/// `(kind, threshold)` pair.
fn read_gate(gate: Option<&Bound<'_, PyAny>>, outputs: usize) -> PyResult<Gate> {
    let Some(gate) = gate else {
        return Ok(Gate::Off);
    };
    let (kind, threshold): (String, Option<f64>) = if gate.is_instance_of::<PyString>() {
        (gate.extract()?, None)
    } else if let Ok(pair) = gate.cast::<PyTuple>() {
        pair.extract()
            .map(|(k, t): (String, f64)| (k, Some(t)))
            .map_err(|_| {
                PyTypeError::new_err(
                    "gate must be None, \"channel\", \"joint\" or (kind, threshold)",
                )
            })?
    } else {
        return Err(PyTypeError::new_err(
            "gate must be None, \"channel\", \"joint\" or (kind, threshold)",
        ));
    };
    if let Some(t) = threshold {
        if !(t > 0.0 && t.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "gate threshold must be positive and finite, got {t}"
            )));
        }
    }
    match kind.as_str() {
        "off" if threshold.is_none() => Ok(Gate::Off),
        "channel" => Ok(Gate::PerChannel(threshold.unwrap_or(CHI2_1DOF_999))),
        "joint" => match threshold.or_else(|| CHI2_999.get(outputs.wrapping_sub(1)).copied()) {
            Some(t) => Ok(Gate::Joint(t)),
            None => Err(PyValueError::new_err(format!(
                "no default joint threshold for {outputs} outputs (tabulated up to {}): give (\"joint\", threshold)",
                CHI2_999.len()
            ))),
        },
        other => Err(PyValueError::new_err(format!(
            "unknown gate {other:?}: expected \"off\", \"channel\" or \"joint\""
        ))),
    }
}

/// A discrete Kalman filter `x[k+1] = A x + B u + w`, `y = C x + v`, stepped from Python.
///
/// `Kalman(A, B, C, Q, R, x0, P0, gate=None, resync_after=3)` propagates the covariance
/// (Joseph-form update); `Kalman.steady_state(A, B, C, Q, R, x0, ...)` uses the fixed gain `M`.
/// `gate`: `None`/`"off"`; `"channel"` (per-channel normalized innovation squared above
/// `CHI2_1DOF_999` is rejected); `"joint"` (whole update rejected when `νᵀS⁻¹ν` exceeds the
/// 99.9 % chi-square quantile, up to 12 outputs); or `("channel" | "joint", threshold)`. A channel
/// rejected `resync_after` times in a row is accepted again (a real jump, not a spike) and the
/// covariance inflated along it; outliers on channels that see two different directions of the
/// state at once are accepted at once.
///
/// >>> kf = upright.Kalman([[1.0]], [[0.0]], [[1.0]], [[1e-4]], [[1e-2]], [0.0], [[1.0]], gate="channel")
/// >>> kf.predict([0.0])
/// >>> kf.update([0.1])
/// {'used': 1, 'rejected': 0, 'missing': 0}
/// >>> kf.update([float("nan")])
/// {'used': 0, 'rejected': 0, 'missing': 1}
#[pyclass(name = "Kalman", module = "upright")]
#[derive(Clone)]
pub(crate) struct PyKalman {
    inner: Kalman<Dyn, Dyn, Dyn>,
    gate: Gate,
    steady: bool,
    inputs: usize,
    outputs: usize,
    /// How it was built and what was done to it since: a pickled filter is built again and
    /// does it again (the core's filter is deterministic), which gives the same filter bit for
    /// bit, rejection and re-admission counters included.
    origin: Origin,
    history: Tape,
}

/// A filter's construction arguments, as read.
#[derive(Clone)]
struct Origin {
    model: NoiseModel,
    b: DMatrix<f64>,
    x0: DVector<f64>,
    /// `None` for a steady-state filter.
    p0: Option<DMatrix<f64>>,
    resync_after: u32,
}

/// The kinds of call a filter's [`Tape`] holds.
const PREDICT: u8 = 0;
const UPDATE: u8 = 1;
const SET_X: u8 = 2;

/// Everything `Kalman(...)` and `Kalman.steady_state(...)` read, checked.
struct FilterArgs {
    model: NoiseModel,
    b: DMatrix<f64>,
    x0: DVector<f64>,
}

impl FilterArgs {
    fn read(
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        C: &Bound<'_, PyAny>,
        Q: &Bound<'_, PyAny>,
        R: &Bound<'_, PyAny>,
        x0: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let model = NoiseModel::read(A, C, Q, R, ("Q", "R"))?;
        let n = model.a.nrows();
        let b = matrix("B", B)?;
        expect_shape("B", &b, n, b.ncols(), "rows = states of A")?;
        let x0 = vector("x0", x0, Finite::Required)?;
        expect_len("x0", &x0, n, "one entry per state")?;
        Ok(Self { model, b, x0 })
    }
}

impl PyKalman {
    #[allow(clippy::too_many_arguments)]
    fn finish(
        py: Python<'_>,
        filter: Result<Kalman<Dyn, Dyn, Dyn>, upright_core::KalmanError>,
        gate: Option<&Bound<'_, PyAny>>,
        resync_after: u32,
        steady: bool,
        inputs: usize,
        outputs: usize,
        origin: Origin,
    ) -> PyResult<Self> {
        let gate = read_gate(gate, outputs)?;
        let inner = filter
            .map_err(|e| kalman_error(py, e))?
            .with_gate(gate)
            .with_resync_after(resync_after);
        Ok(Self {
            inner,
            gate,
            steady,
            inputs,
            outputs,
            origin,
            history: Tape::default(),
        })
    }
}

#[pymethods]
impl PyKalman {
    /// A full-covariance filter (Joseph-form update) for `x[k+1] = A x + B u + w`,
    /// `y = C x + v`, `w ~ N(0, Q)`, `v ~ N(0, R)`, starting at `x0` with covariance `P0`.
    #[new]
    #[pyo3(signature = (A, B, C, Q, R, x0, P0, gate = None, resync_after = DEFAULT_RESYNC_AFTER))]
    #[pyo3(text_signature = "(A, B, C, Q, R, x0, P0, gate=None, resync_after=3)")]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        C: &Bound<'_, PyAny>,
        Q: &Bound<'_, PyAny>,
        R: &Bound<'_, PyAny>,
        x0: &Bound<'_, PyAny>,
        P0: &Bound<'_, PyAny>,
        gate: Option<&Bound<'_, PyAny>>,
        resync_after: u32,
    ) -> PyResult<Self> {
        let args = FilterArgs::read(A, B, C, Q, R, x0)?;
        let n = args.model.a.nrows();
        let p0 = matrix("P0", P0)?;
        expect_shape("P0", &p0, n, n, "states × states")?;
        let (inputs, outputs) = (args.b.ncols(), args.model.c.nrows());
        let origin = Origin {
            model: args.model.clone(),
            b: args.b.clone(),
            x0: args.x0.clone(),
            p0: Some(p0.clone()),
            resync_after,
        };
        let m = args.model;
        let filter = compute(py, move || {
            Kalman::new(m.a, args.b, m.c, m.qn, m.rn, args.x0, p0)
        })?;
        Self::finish(
            py,
            filter,
            gate,
            resync_after,
            false,
            inputs,
            outputs,
            origin,
        )
    }

    /// A filter with the fixed steady-state gain `M` of `kalman_gain(A, C, Q, R)` (no covariance
    /// propagation), starting at `x0`.
    #[staticmethod]
    #[pyo3(signature = (A, B, C, Q, R, x0, gate = None, resync_after = DEFAULT_RESYNC_AFTER))]
    #[pyo3(text_signature = "(A, B, C, Q, R, x0, gate=None, resync_after=3)")]
    #[allow(clippy::too_many_arguments)]
    fn steady_state(
        py: Python<'_>,
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        C: &Bound<'_, PyAny>,
        Q: &Bound<'_, PyAny>,
        R: &Bound<'_, PyAny>,
        x0: &Bound<'_, PyAny>,
        gate: Option<&Bound<'_, PyAny>>,
        resync_after: u32,
    ) -> PyResult<Self> {
        let args = FilterArgs::read(A, B, C, Q, R, x0)?;
        let (inputs, outputs) = (args.b.ncols(), args.model.c.nrows());
        let origin = Origin {
            model: args.model.clone(),
            b: args.b.clone(),
            x0: args.x0.clone(),
            p0: None,
            resync_after,
        };
        let m = args.model;
        let filter = compute(py, move || {
            Kalman::steady_state(m.a, args.b, m.c, m.qn, m.rn, args.x0)
        })?;
        Self::finish(
            py,
            filter,
            gate,
            resync_after,
            true,
            inputs,
            outputs,
            origin,
        )
    }

    /// A filter for a discrete-time system: `Kalman.from_system(sys, Q, R, x0, P0=None, ...)`
    /// takes `A`, `B`, `C` from a python-control `StateSpace`, a `scipy.signal.dlti`, an
    /// `upright.ss(..., dt=...)` model or an `(A, B, C, D[, dt])` tuple (a continuous-time one
    /// is a `ValueError`, and so is a nonzero `D`: the filter's outputs have no feedthrough);
    /// with `P0` it is `Kalman(A, B, C, Q, R, x0, P0, ...)`, without it
    /// `Kalman.steady_state(A, B, C, Q, R, x0, ...)`.
    #[staticmethod]
    #[pyo3(signature = (sys, Q, R, x0, P0 = None, gate = None, resync_after = DEFAULT_RESYNC_AFTER))]
    #[pyo3(text_signature = "(sys, Q, R, x0, P0=None, gate=None, resync_after=3)")]
    #[allow(clippy::too_many_arguments)]
    fn from_system(
        py: Python<'_>,
        sys: &Bound<'_, PyAny>,
        Q: &Bound<'_, PyAny>,
        R: &Bound<'_, PyAny>,
        x0: &Bound<'_, PyAny>,
        P0: Option<&Bound<'_, PyAny>>,
        gate: Option<&Bound<'_, PyAny>>,
        resync_after: u32,
    ) -> PyResult<Self> {
        let systems = py.import("upright._systems")?;
        let caller = "Kalman.from_system";
        let unpacked = systems.getattr("unpack")?.call1((sys, caller))?;
        let (a, b, c, d, kind, dt) = unpacked.extract::<(
            Bound<'_, PyAny>,
            Bound<'_, PyAny>,
            Bound<'_, PyAny>,
            Bound<'_, PyAny>,
            Bound<'_, PyAny>,
            Bound<'_, PyAny>,
        )>()?;
        systems
            .getattr("require")?
            .call1((kind, dt, "discrete", caller))?;
        if matrix("D", &d)?.iter().any(|v| *v != 0.0) {
            return Err(PyValueError::new_err(format!(
                "{caller}: the system's D is not zero; the filter's model y = C x + v has no \
                 feedthrough (subtract D u from y and pass the system with D = 0)"
            )));
        }
        match P0 {
            Some(p0) => Self::new(py, &a, &b, &c, Q, R, x0, p0, gate, resync_after),
            None => Self::steady_state(py, &a, &b, &c, Q, R, x0, gate, resync_after),
        }
    }

    /// Time update with the input applied over the last period (`None`: zero input).
    #[pyo3(signature = (u = None))]
    fn predict(&mut self, u: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let u = match u {
            Some(u) => vector("u", u, Finite::Required)?,
            None => DVector::zeros(self.inputs),
        };
        expect_len("u", &u, self.inputs, "one entry per input = columns of B")?;
        self.history.record(PREDICT, u.as_slice(), &[]);
        guard(|| {
            self.inner.predict(&u);
            Ok(())
        })
    }

    /// Measurement update. `y` has one entry per output; NaN marks a missing value. `mask`
    /// (optional, one bool per output) is `True` where the channel holds a fresh measurement and
    /// `False` where it is missing. Returns `{"used": n, "rejected": n, "missing": n}`.
    #[pyo3(signature = (y, mask = None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let y = vector("y", y, Finite::Allowed)?;
        expect_len("y", &y, self.outputs, "one entry per output = rows of C")?;
        let fresh = mask.unwrap_or_else(|| vec![true; self.outputs]);
        if fresh.len() != self.outputs {
            return Err(PyValueError::new_err(format!(
                "mask has {} entries, expected {} (one per output)",
                fresh.len(),
                self.outputs
            )));
        }
        self.history.record(UPDATE, y.as_slice(), &fresh);
        let report = guard(|| {
            self.inner
                .update(&y, &fresh)
                .map_err(|e| kalman_error(py, e))
        })?;
        let out = PyDict::new(py);
        out.set_item("used", report.used)?;
        out.set_item("rejected", report.rejected)?;
        out.set_item("missing", report.missing)?;
        Ok(out)
    }

    /// The current estimate (a copy). Assign a vector to reset it.
    #[getter]
    fn get_x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py_vector(py, self.inner.state())
    }

    #[setter]
    fn set_x(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        let x = vector("x", x, Finite::Required)?;
        expect_len("x", &x, self.inner.state().len(), "one entry per state")?;
        self.history.record(SET_X, x.as_slice(), &[]);
        self.inner.set_state(x);
        Ok(())
    }

    /// A copy with the same state (`copy.copy`).
    fn __copy__(&self) -> Self {
        self.clone()
    }

    /// A copy with the same state (`copy.deepcopy`): nothing is shared.
    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    /// Pickling: the filter is built again from its construction arguments and its history
    /// since (predictions, updates, state assignments) is replayed, which gives the same filter
    /// bit for bit; a filter that ran long pickles long, and one whose history passed the
    /// tape's bound (2²² numbers: about 400,000 predict-and-update cycles of Doggo's filter)
    /// no longer pickles (`TypeError`; `copy.deepcopy` still copies it).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        self.history.complete("Kalman filter")?;
        let rebuild = py.import("upright._pickle")?.getattr("kalman")?;
        let o = &self.origin;
        let history = PyList::empty(py);
        for (kind, values, flags) in self.history.iter() {
            let item = match kind {
                PREDICT => ("predict", values.to_vec()).into_pyobject(py)?.into_any(),
                UPDATE => ("update", values.to_vec(), flags.to_vec())
                    .into_pyobject(py)?
                    .into_any(),
                _ => ("x", values.to_vec()).into_pyobject(py)?.into_any(),
            };
            history.append(item)?;
        }
        let args = (
            self.steady,
            to_py_matrix(py, &o.model.a),
            to_py_matrix(py, &o.b),
            to_py_matrix(py, &o.model.c),
            to_py_matrix(py, &o.model.qn),
            to_py_matrix(py, &o.model.rn),
            to_py_vector(py, &o.x0),
            o.p0.as_ref().map(|p| to_py_matrix(py, p)),
            self.gate(),
            o.resync_after,
            history,
        );
        PyTuple::new(py, [rebuild, args.into_pyobject(py)?.into_any()])
    }

    /// Replays a pickled history (see `__reduce__`); for `upright._pickle.kalman`. An update
    /// that failed when it was made fails again and is passed over.
    fn _replay(&mut self, py: Python<'_>, history: &Bound<'_, PyAny>) -> PyResult<()> {
        for item in history.try_iter()? {
            let item = item?;
            let kind: String = item.get_item(0)?.extract()?;
            let first = item.get_item(1)?;
            match kind.as_str() {
                "predict" => self.predict(Some(&first))?,
                "update" => {
                    let mask: Vec<bool> = item.get_item(2)?.extract()?;
                    if let Err(e) = self.update(py, &first, Some(mask)) {
                        if !e.is_instance_of::<crate::errors::UprightError>(py) {
                            return Err(e);
                        }
                    }
                }
                "x" => self.set_x(&first)?,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "a filter's history holds predict, update and x entries, not {other:?}"
                    )))
                }
            }
        }
        Ok(())
    }

    /// The current covariance (a copy; the steady-state prior for a steady-state filter).
    #[getter(P)]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_matrix(py, self.inner.covariance())
    }

    /// Per-channel count of measurements the gate rejected since the start.
    #[getter]
    fn rejections<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        PyArray1::from_slice(py, self.inner.rejections().as_slice())
    }

    /// The gate: `None`, `("channel", threshold)` or `("joint", threshold)`.
    #[getter]
    fn gate(&self) -> Option<(&'static str, f64)> {
        match self.gate {
            Gate::Off => None,
            Gate::PerChannel(t) => Some(("channel", t)),
            Gate::Joint(t) => Some(("joint", t)),
        }
    }

    /// Whether this filter runs on the fixed steady-state gain.
    #[getter]
    fn steady(&self) -> bool {
        self.steady
    }

    /// `(states, inputs, outputs)`.
    #[getter]
    fn dims(&self) -> (usize, usize, usize) {
        (self.inner.state().len(), self.inputs, self.outputs)
    }

    fn __repr__(&self) -> String {
        let (n, m, p) = self.dims();
        let gate = match self.gate() {
            None => "None".to_string(),
            Some((kind, t)) => format!("({kind:?}, {})", number(t)),
        };
        format!(
            "Kalman(states={n}, inputs={m}, outputs={p}, steady={}, gate={gate})",
            if self.steady { "True" } else { "False" },
        )
    }
}
