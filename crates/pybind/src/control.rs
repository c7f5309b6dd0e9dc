//! Control design: `dlqr`, `lqr`, `dare`, `care`, `c2d` and `check_gain`, with python-control's
//! names and return conventions (feedback `u = -K x`).
#![allow(non_snake_case)] // Python-facing argument names follow the math (A, B, Q, R).

use nalgebra::{DMatrix, Dyn};
use numpy::{Complex64, PyArray1, PyArray2};
use pyo3::exceptions::PyOverflowError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use upright_core::{Cancel, Discretization, Domain, LqrError, LqrSolution};

use crate::convert::{
    expect_nonempty, expect_shape, expect_square, matrix, number, to_py_complex, to_py_matrix,
};
use crate::errors::{compute, compute_cancellable, lqr_error, model_error, Problem};

/// `(matrix, matrix, eigenvalues)`: what `dlqr`/`lqr` return as `(K, S, E)`.
type GainTriple<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<Complex64>>,
);
/// `(X, L, G)`: what `dare`/`care` return.
type RiccatiTriple<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<Complex64>>,
    Bound<'py, PyArray2<f64>>,
);

/// The matrices of an LQR problem, shape-checked: `A` n×n, `B` n×m, `Q` n×n, `R` m×m.
#[derive(Clone)]
pub(crate) struct LqrProblem {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    /// The cross weight `N` (n×m) of `2xᵀNu`, if given.
    pub n: Option<DMatrix<f64>>,
}

impl LqrProblem {
    /// Reads and shape-checks the four matrices; `Q`/`R` default to identities when `None`.
    pub(crate) fn read(
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        Q: Option<&Bound<'_, PyAny>>,
        R: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let a = matrix("A", A)?;
        let n = expect_square("A", &a)?;
        let b = matrix("B", B)?;
        let m = b.ncols();
        expect_shape("B", &b, n, m, "rows = states of A")?;
        expect_nonempty("B", m, "columns (inputs)")?;
        let q = match Q {
            Some(q) => matrix("Q", q)?,
            None => DMatrix::identity(n, n),
        };
        expect_shape("Q", &q, n, n, "states × states")?;
        let r = match R {
            Some(r) => matrix("R", r)?,
            None => DMatrix::identity(m, m),
        };
        expect_shape("R", &r, m, m, "inputs × inputs, inputs = columns of B")?;
        Ok(Self {
            a,
            b,
            q,
            r,
            n: None,
        })
    }

    /// Reads the cross weight `N` (named `name`: `N` or `S`), states × inputs.
    pub(crate) fn with_cross(mut self, name: &str, N: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        if let Some(cross) = N {
            let cross = matrix(name, cross)?;
            expect_shape(
                name,
                &cross,
                self.a.nrows(),
                self.b.ncols(),
                "states × inputs",
            )?;
            self.n = Some(cross);
        }
        Ok(self)
    }
}

/// A solved LQR problem of the core, dynamically sized.
pub(crate) type Solved = LqrSolution<Dyn, Dyn>;
/// A Riccati solver of the core, on dynamically sized matrices, with its cancellation hook.
pub(crate) type Solver = fn(
    &DMatrix<f64>,
    &DMatrix<f64>,
    &DMatrix<f64>,
    &DMatrix<f64>,
    &dyn Cancel,
) -> Result<Solved, LqrError>;
/// `(Ad, Bd)` as numpy arrays.
type PyPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Solves with Ctrl-C checked every iteration (`KeyboardInterrupt`); a cross weight is reduced
/// away first and its gain offset added back ([`crate::cross`]). `cross_name` is how the weight is
/// called in messages (`N`, `S` or `NN`); `problem` names the weights in errors.
pub(crate) fn solve(
    py: Python<'_>,
    p: LqrProblem,
    solver: Solver,
    cross_name: &str,
    problem: Problem,
) -> PyResult<Solved> {
    let reduced = match &p.n {
        Some(n) => crate::cross::reduce(&p.a, &p.b, &p.q, &p.r, n),
        None => None,
    };
    let has_cross = reduced.is_some();
    let result = compute_cancellable(py, move |cancel| match reduced {
        Some(red) => solver(&red.a, &p.b, &red.q, &p.r, cancel).map(|mut s| {
            s.k += &red.offset;
            s
        }),
        None => solver(&p.a, &p.b, &p.q, &p.r, cancel),
    })?;
    result.map_err(|e| match e {
        LqrError::QNotPositiveSemidefinite { min_eigenvalue } if has_cross => {
            let (q, r) = match problem {
                Problem::Regulator => ("Q", "R"),
                Problem::Estimator => ("G Qn G'", "Rn"),
            };
            crate::cross::reduced_not_psd(py, q, cross_name, r, min_eigenvalue)
        }
        e => lqr_error(py, e, problem),
    })
}

fn gain_triple<'py>(py: Python<'py>, s: &Solved) -> GainTriple<'py> {
    (
        to_py_matrix(py, &s.k),
        to_py_matrix(py, &s.p),
        to_py_complex(py, &s.poles),
    )
}

fn riccati_triple<'py>(py: Python<'py>, s: &Solved) -> RiccatiTriple<'py> {
    (
        to_py_matrix(py, &s.p),
        to_py_complex(py, &s.poles),
        to_py_matrix(py, &s.k),
    )
}

/// Discrete-time LQR: `K, S, E = dlqr(A, B, Q, R, N=None)` (the array form `upright.dlqr` calls).
///
/// Minimizes `sum x[k]ᵀ Q x[k] + u[k]ᵀ R u[k]` for `x[k+1] = A x[k] + B u[k]` with `u = -K x`:
/// `K = (R + BᵀSB)⁻¹ BᵀSA`, `S` the stabilizing DARE solution, `E` the eigenvalues of `A - BK`
/// (complex). With a cross weight `N` the cost gains `2 x[k]ᵀ N u[k]` and
/// `K = (R + BᵀSB)⁻¹ (BᵀSA + Nᵀ)`. Same convention as `control.dlqr`.
///
/// Raises `ValueError` for bad shapes, NaN, asymmetric weights or more than 100 states or inputs;
/// `KeyboardInterrupt` on Ctrl-C; `NotStabilizableError`,
/// `NotDetectableError`, `NoConvergenceError`, `NotPositiveSemidefiniteError` (Q),
/// `NotPositiveDefiniteError` (R).
///
/// >>> K, S, E = upright.dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
/// >>> round(float(K[0, 0]), 12)   # 1/φ
/// 0.61803398875
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, N = None))]
pub(crate) fn dlqr<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    N: Option<&Bound<'py, PyAny>>,
) -> PyResult<GainTriple<'py>> {
    let p = LqrProblem::read(A, B, Some(Q), Some(R))?.with_cross("N", N)?;
    let s = solve(py, p, upright_core::dlqr_with, "N", Problem::Regulator)?;
    Ok(gain_triple(py, &s))
}

/// Continuous-time LQR: `K, S, E = lqr(A, B, Q, R, N=None)` (the array form `upright.lqr` calls).
///
/// Minimizes `∫ xᵀQx + uᵀRu dt` for `ẋ = Ax + Bu` with `u = -Kx`: `K = R⁻¹BᵀS`, `S` the
/// stabilizing CARE solution, `E` the eigenvalues of `A - BK`; with `N` (cost term `2xᵀNu`),
/// `K = R⁻¹(BᵀS + Nᵀ)`. Same convention as `control.lqr`.
///
/// >>> K, S, E = upright.lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), [[1]])
/// >>> np.allclose(K, [[1, 3 ** 0.5]])
/// True
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, N = None))]
pub(crate) fn lqr<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    N: Option<&Bound<'py, PyAny>>,
) -> PyResult<GainTriple<'py>> {
    let p = LqrProblem::read(A, B, Some(Q), Some(R))?.with_cross("N", N)?;
    let s = solve(py, p, upright_core::lqr_with, "N", Problem::Regulator)?;
    Ok(gain_triple(py, &s))
}

/// Discrete algebraic Riccati equation: `X, L, G = dare(A, B, Q, R, S=None)`, as `control.dare`
/// (`S` the cross weight).
///
/// `X` solves `X = AᵀXA − AᵀXB (R + BᵀXB)⁻¹ BᵀXA + Q` and stabilizes; `L` are the closed-loop
/// eigenvalues; `G = (R + BᵀXB)⁻¹ BᵀXA` is the gain.
///
/// >>> X, L, G = upright.dare([[2.0]], [[1.0]], [[1.0]], [[1.0]])
/// >>> round(float(X[0, 0]), 12)   # 2 + √5
/// 4.2360679775
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, S = None))]
pub(crate) fn dare<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    S: Option<&Bound<'py, PyAny>>,
) -> PyResult<RiccatiTriple<'py>> {
    let p = LqrProblem::read(A, B, Some(Q), Some(R))?.with_cross("S", S)?;
    let s = solve(py, p, upright_core::dare_with, "S", Problem::Regulator)?;
    Ok(riccati_triple(py, &s))
}

/// Continuous algebraic Riccati equation: `X, L, G = care(A, B, Q, R, S=None)`, as
/// `control.care` (`S` the cross weight).
///
/// `X` solves `AᵀX + XA − XBR⁻¹BᵀX + Q = 0` and stabilizes; `L` are the closed-loop
/// eigenvalues; `G = R⁻¹BᵀX`.
///
/// >>> X, L, G = upright.care([[1.0]], [[1.0]], [[1.0]], [[1.0]])
/// >>> round(float(X[0, 0]), 12)   # 1 + √2
/// 2.414213562373
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, S = None))]
pub(crate) fn care<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    S: Option<&Bound<'py, PyAny>>,
) -> PyResult<RiccatiTriple<'py>> {
    let p = LqrProblem::read(A, B, Some(Q), Some(R))?.with_cross("S", S)?;
    let s = solve(py, p, upright_core::care_with, "S", Problem::Regulator)?;
    Ok(riccati_triple(py, &s))
}

/// `(A_d, B_d)` of `(A, B)` sampled every `dt` seconds, after shape checks.
fn discretize(
    py: Python<'_>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    dt: f64,
    how: Discretization,
) -> PyResult<(DMatrix<f64>, DMatrix<f64>)> {
    let (ad, bd) = compute(py, move || upright_core::model::discretize(&a, &b, dt, how))?
        .map_err(model_error)?;
    if ad.iter().chain(bd.iter()).any(|v| !v.is_finite()) {
        return Err(PyOverflowError::new_err(format!(
            "discretizing at dt = {} overflows double precision (e^(A dt) is not finite)",
            number(dt)
        )));
    }
    Ok((ad, bd))
}

/// The verdict of `check_gain` on a gain `K` (feedback `u = -K x`).
///
/// >>> g = upright.check_gain([[0, 1], [0, 0]], [[0], [1]], [[-1, -2]])
/// >>> g.stable, g.stable_with_opposite_sign   # printed for u = +K x
/// (False, True)
#[pyclass(name = "GainCheck", module = "upright", frozen)]
pub(crate) struct PyGainCheck {
    /// Whether `A - B K` is stable.
    #[pyo3(get)]
    stable: bool,
    /// Whether `A + B K` is stable (the gain was printed for `u = +K x`).
    #[pyo3(get)]
    stable_with_opposite_sign: bool,
    /// Spectral radius (discrete) or spectral abscissa (continuous) of `A - B K`.
    #[pyo3(get)]
    stability: f64,
    /// `trace(P_K) / trace(P*)`: 1 for the optimal gain, larger for worse; `None` if unstable.
    #[pyo3(get)]
    cost_ratio: Option<f64>,
    /// `‖K − K*‖_F / ‖K*‖_F`; `None` if the optimum is unavailable.
    #[pyo3(get)]
    distance_to_optimal: Option<f64>,
    /// Why the optimum is unavailable, if it is.
    #[pyo3(get)]
    optimal_error: Option<String>,
    /// `"continuous"` or `"discrete"`.
    #[pyo3(get)]
    domain: &'static str,
    /// The ZOH sample time used, if the check discretized the model.
    #[pyo3(get)]
    dt: Option<f64>,
    poles: nalgebra::DVector<nalgebra::Complex<f64>>,
    cost: Option<DMatrix<f64>>,
    optimal: Option<(DMatrix<f64>, DMatrix<f64>)>,
    discrete_model: Option<(DMatrix<f64>, DMatrix<f64>)>,
    /// `(A, B, K, Q, R)` as given (`Q`, `R` resolved) and `discrete`: pickling checks again.
    inputs: (LqrProblem, DMatrix<f64>, bool),
}

#[pymethods]
impl PyGainCheck {
    /// Eigenvalues of `A - B K` (complex).
    #[getter]
    fn poles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        to_py_complex(py, &self.poles)
    }

    /// The cost matrix `P_K` of the given gain (`xᵀ P_K x` from `x`), or `None` if unstable.
    #[getter]
    fn cost<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.cost.as_ref().map(|p| to_py_matrix(py, p))
    }

    /// The optimal gain `K*` for the same problem, or `None`.
    #[getter]
    fn optimal_gain<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.optimal.as_ref().map(|(k, _)| to_py_matrix(py, k))
    }

    /// The optimal cost matrix `P*` (the Riccati solution), or `None`.
    #[getter]
    fn optimal_cost<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.optimal.as_ref().map(|(_, p)| to_py_matrix(py, p))
    }

    /// `(Ad, Bd)` the check was done on when it discretized the model (`dt` given), else `None`.
    #[getter]
    fn discrete_model<'py>(&self, py: Python<'py>) -> Option<PyPair<'py>> {
        self.discrete_model
            .as_ref()
            .map(|(a, b)| (to_py_matrix(py, a), to_py_matrix(py, b)))
    }

    /// Pickling and copying: `check_gain` run again on the same arguments (bit for bit the
    /// same verdict).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let check = py.import("upright._upright")?.getattr("check_gain")?;
        let (p, k, discrete) = &self.inputs;
        let args = (
            to_py_matrix(py, &p.a),
            to_py_matrix(py, &p.b),
            to_py_matrix(py, k),
            to_py_matrix(py, &p.q),
            to_py_matrix(py, &p.r),
            self.dt,
            *discrete,
        );
        PyTuple::new(py, [check, args.into_pyobject(py)?.into_any()])
    }

    /// The verdict as an HTML table (Jupyter shows it for a `GainCheck` at the end of a cell).
    fn _repr_html_(&self) -> String {
        let opt = |v: Option<f64>| v.map_or("—".to_string(), number);
        let yes = |b: bool| if b { "yes" } else { "no" };
        let poles: Vec<String> = self
            .poles
            .iter()
            .map(|z| {
                if z.im == 0.0 {
                    number(z.re)
                } else {
                    let sign = if z.im < 0.0 { "−" } else { "+" };
                    format!("{}{sign}{}j", number(z.re), number(z.im.abs()))
                }
            })
            .collect();
        let radius = match self.domain {
            "discrete" => "spectral radius of A − BK",
            _ => "spectral abscissa of A − BK (1/s)",
        };
        let mut rows = vec![
            ("domain", self.domain.to_string()),
            ("stable (u = −Kx)", yes(self.stable).to_string()),
            (
                "stable with the opposite sign (u = +Kx)",
                yes(self.stable_with_opposite_sign).to_string(),
            ),
            (radius, number(self.stability)),
            ("cost ratio trace(P_K) / trace(P*)", opt(self.cost_ratio)),
            (
                "distance to the optimal gain ‖K − K*‖ / ‖K*‖",
                opt(self.distance_to_optimal),
            ),
            ("closed-loop poles", poles.join(", ")),
        ];
        if let Some(dt) = self.dt {
            rows.insert(1, ("sample time (s)", number(dt)));
        }
        if let Some(why) = &self.optimal_error {
            rows.push(("no optimum", escape_html(why)));
        }
        let body: String = rows
            .iter()
            .map(|(k, v)| format!("<tr><th style=\"text-align:left\">{k}</th><td>{v}</td></tr>"))
            .collect();
        format!("<table><caption>upright.GainCheck</caption>{body}</table>")
    }

    fn __repr__(&self) -> String {
        let opt = |v: Option<f64>| v.map_or("None".to_string(), number);
        format!(
            "GainCheck(domain={:?}, stable={}, stable_with_opposite_sign={}, stability={}, \
             cost_ratio={}, distance_to_optimal={})",
            self.domain,
            if self.stable { "True" } else { "False" },
            if self.stable_with_opposite_sign {
                "True"
            } else {
                "False"
            },
            number(self.stability),
            opt(self.cost_ratio),
            opt(self.distance_to_optimal),
        )
    }
}

/// `text` with HTML's special characters escaped.
fn escape_html(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Checks a gain someone hands you: `check_gain(A, B, K, Q=None, R=None, dt=None, discrete=False)`.
///
/// Time domain: by default `(A, B)` is continuous and `K` a continuous gain. With `dt`, `(A, B)`
/// is still the *continuous* model: it is discretized by exact ZOH at `dt` first and `K` is
/// checked as the discrete gain at that rate (`Q`, `R` per sample). With `discrete=True`,
/// `(A, B)` is taken as already discrete (and `dt`, if given, is only recorded).
/// `Q` and `R` default to identities. Returns a `GainCheck`.
///
/// >>> g = upright.check_gain([[0, 1], [0, 0]], [[0], [1]], [[1, 3 ** 0.5]])
/// >>> g.stable, round(g.cost_ratio, 9)
/// (True, 1.0)
#[pyfunction]
#[pyo3(signature = (A, B, K, Q = None, R = None, dt = None, discrete = false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn check_gain(
    py: Python<'_>,
    A: &Bound<'_, PyAny>,
    B: &Bound<'_, PyAny>,
    K: &Bound<'_, PyAny>,
    Q: Option<&Bound<'_, PyAny>>,
    R: Option<&Bound<'_, PyAny>>,
    dt: Option<f64>,
    discrete: bool,
) -> PyResult<PyGainCheck> {
    let mut p = LqrProblem::read(A, B, Q, R)?;
    let (n, m) = p.b.shape();
    let k = matrix("K", K)?;
    expect_shape("K", &k, m, n, "inputs × states")?;
    let inputs = (p.clone(), k.clone(), discrete);
    let (domain, discrete_model) = match (discrete, dt) {
        (true, _) => (Domain::Discrete, None),
        (false, None) => (Domain::Continuous, None),
        (false, Some(dt)) => {
            let (ad, bd) = discretize(py, p.a, p.b, dt, Discretization::ZeroOrderHold)?;
            p.a = ad.clone();
            p.b = bd.clone();
            (Domain::Discrete, Some((ad, bd)))
        }
    };
    let check = compute_cancellable(py, move |cancel| {
        upright_core::check_gain_with(&p.a, &p.b, &p.q, &p.r, &k, domain, cancel)
    })?
    .map_err(|e| lqr_error(py, e, Problem::Regulator))?;
    let (optimal, optimal_error) = match check.optimal {
        Ok(s) => (Some((s.k, s.p)), None),
        Err(e) => (None, Some(lqr_error(py, e, Problem::Regulator).to_string())),
    };
    Ok(PyGainCheck {
        stable: check.stable,
        stable_with_opposite_sign: check.stable_with_opposite_sign,
        stability: check.stability,
        cost_ratio: check.cost_ratio,
        distance_to_optimal: check.distance_to_optimal,
        optimal_error,
        domain: match domain {
            Domain::Continuous => "continuous",
            Domain::Discrete => "discrete",
        },
        dt,
        poles: check.poles,
        cost: check.cost,
        optimal,
        discrete_model,
        inputs,
    })
}
