//! The constrained MPC (`upright.Mpc`, `upright.mpc_solve`): the core's ADMM solver on its
//! dynamically sized instantiation, the horizon's stages in a `Vec` sized once at construction.
#![allow(non_snake_case)] // Python-facing argument names follow the math (A, B, Q, R, P).

use nalgebra::{DMatrix, DVector, Dyn};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use upright_core::mpc::{
    Mpc, MpcBounds, MpcError, MpcModel, MpcReport, MpcSettings, MpcSolution, RateMpc, Stage,
};

use crate::convert::{
    expect_len, expect_shape, expect_square, matrix, to_py_matrix, to_py_vector, vector, Finite,
};
use crate::errors::{guard, lqr_error, NoConvergenceError, NotPositiveDefiniteError, Problem};
use crate::tape::Tape;

/// The core solver over a `Vec` of stages.
type CoreMpc = Mpc<Dyn, Dyn, Vec<Stage<Dyn, Dyn>>>;

/// The core solver with input-rate limits (stages of states + inputs).
type CoreRateMpc = RateMpc<Dyn, Dyn, Vec<Stage<Dyn, Dyn>>>;

/// The plain or the rate-limited solver.
// One per Python object, built once: boxing would only add an indirection.
#[allow(clippy::large_enum_variant)]
#[derive(Clone)]
enum Inner {
    Plain(CoreMpc),
    Rate(CoreRateMpc),
}

impl Inner {
    /// The solver that runs the iterations (the augmented one when rates are limited).
    fn core(&self) -> &CoreMpc {
        match self {
            Self::Plain(m) => m,
            Self::Rate(r) => r.inner(),
        }
    }
}

/// Longest horizon accepted (the stages are allocated once, about 1 KB each at 10 states).
const MAX_HORIZON: usize = 10_000;

/// A core MPC error as the Python exception a caller expects.
fn mpc_error(e: MpcError) -> PyErr {
    match e {
        MpcError::NotConvex { .. } => NotPositiveDefiniteError::new_err(e.to_string()),
        MpcError::Diverged { .. } => NoConvergenceError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A per-input or per-state bound: `None` for `default`, one number for all, or one per entry.
fn bound(
    name: &str,
    ob: Option<&Bound<'_, PyAny>>,
    len: usize,
    default: f64,
) -> PyResult<DVector<f64>> {
    let Some(ob) = ob.filter(|o| !o.is_none()) else {
        return Ok(DVector::from_element(len, default));
    };
    let v = vector(name, ob, Finite::Allowed)?;
    if v.len() == 1 && len > 1 {
        return Ok(DVector::from_element(len, v[0]));
    }
    expect_len(name, &v, len, "one per entry, or one number for all")?;
    Ok(v)
}

/// The report as `{"iterations", "converged", "unconstrained", "primal_residual",
/// "dual_residual", "rho_updates"}`.
fn report_dict<'py>(py: Python<'py>, r: &MpcReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("iterations", r.iterations)?;
    d.set_item("converged", r.converged)?;
    d.set_item("unconstrained", r.unconstrained)?;
    d.set_item("primal_residual", r.primal_residual)?;
    d.set_item("dual_residual", r.dual_residual)?;
    d.set_item("rho_updates", r.rho_updates)?;
    Ok(d)
}

/// An MPC's construction arguments (bounds expanded to one per entry), kept so that an
/// unpickled MPC is built again from them.
#[derive(Clone)]
struct Origin {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    /// `P` as given (`None`: the DARE solution, solved again).
    p: Option<DMatrix<f64>>,
    bounds: MpcBounds<Dyn, Dyn>,
    du_max: Option<DVector<f64>>,
    horizon: usize,
    settings: MpcSettings,
}

/// Tape entries: a solve (`x0` then the previous input it used) and a reset.
const SOLVE: u8 = 0;
const RESET: u8 = 1;

/// A constrained linear MPC for ``x[k+1] = A x + B u`` (see the stub for the full story).
#[pyclass(name = "Mpc", module = "upright")]
#[derive(Clone)]
pub(crate) struct PyMpc {
    inner: Inner,
    origin: Origin,
    /// The solves and resets since construction, replayed by an unpickled copy (the warm
    /// start, the penalty and the last command are their result).
    history: Tape,
    p: DMatrix<f64>,
    k: Option<DMatrix<f64>>,
    /// Inputs.
    m: usize,
    /// The last command returned (the default previous input of the next solve).
    last: DVector<f64>,
}

impl PyMpc {
    /// One solve from `x` with previous input `u_prev`, recorded for pickling; the command
    /// becomes the next solve's default previous input. The outer error is a panic caught.
    fn run(
        &mut self,
        x: &DVector<f64>,
        u_prev: &DVector<f64>,
    ) -> PyResult<Result<MpcSolution<Dyn>, MpcError>> {
        let values: Vec<f64> = x.iter().chain(u_prev.iter()).copied().collect();
        self.history.record(SOLVE, &values, &[]);
        let solution = guard(|| {
            Ok(match &mut self.inner {
                Inner::Plain(m) => m.solve(x),
                Inner::Rate(r) => r.solve(x, u_prev),
            })
        })?;
        if let Ok(s) = &solution {
            self.last = s.command.clone();
        }
        Ok(solution)
    }
}

#[pymethods]
impl PyMpc {
    /// `Mpc(A, B, Q, R, u_min, u_max, horizon=20, P=None, x_min=None, x_max=None,
    /// du_max=None, ...)`.
    #[new]
    #[pyo3(signature = (
        A, B, Q, R, u_min, u_max, horizon = 20, P = None, x_min = None, x_max = None,
        max_iterations = 50, eps_abs = 1e-4, eps_rel = 1e-4, rho = 1.0, rho_state = 1.0,
        relaxation = 1.6, rho_updates = 10, warm_start = true, du_max = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        Q: &Bound<'_, PyAny>,
        R: &Bound<'_, PyAny>,
        u_min: &Bound<'_, PyAny>,
        u_max: &Bound<'_, PyAny>,
        horizon: usize,
        P: Option<&Bound<'_, PyAny>>,
        x_min: Option<&Bound<'_, PyAny>>,
        x_max: Option<&Bound<'_, PyAny>>,
        max_iterations: u32,
        eps_abs: f64,
        eps_rel: f64,
        rho: f64,
        rho_state: f64,
        relaxation: f64,
        rho_updates: u32,
        warm_start: bool,
        du_max: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let a = matrix("A", A)?;
        let n = expect_square("A", &a)?;
        let b = matrix("B", B)?;
        let m = b.ncols();
        expect_shape("B", &b, n, m, "rows = states of A")?;
        let q = matrix("Q", Q)?;
        expect_shape("Q", &q, n, n, "states × states")?;
        let r = matrix("R", R)?;
        expect_shape("R", &r, m, m, "inputs × inputs, inputs = columns of B")?;
        if horizon == 0 || horizon > MAX_HORIZON {
            return Err(PyValueError::new_err(format!(
                "horizon = {horizon}: it must be between 1 and {MAX_HORIZON}"
            )));
        }
        let given_p = match P.filter(|o| !o.is_none()) {
            Some(P) => {
                let p = matrix("P", P)?;
                expect_shape("P", &p, n, n, "states × states")?;
                Some(p)
            }
            None => None,
        };
        let (p, k) = match given_p.clone() {
            Some(p) => (p, None),
            None => {
                let lqr = guard(|| Ok(upright_core::dlqr(&a, &b, &q, &r)))?
                    .map_err(|e| lqr_error(py, e, Problem::Regulator))?;
                (lqr.p, Some(lqr.k))
            }
        };
        let bounds = MpcBounds {
            u_min: bound("u_min", Some(u_min), m, f64::NEG_INFINITY)?,
            u_max: bound("u_max", Some(u_max), m, f64::INFINITY)?,
            x_min: bound("x_min", x_min, n, f64::NEG_INFINITY)?,
            x_max: bound("x_max", x_max, n, f64::INFINITY)?,
        };
        let settings = MpcSettings {
            max_iterations,
            eps_abs,
            eps_rel,
            rho,
            rho_state,
            relaxation,
            rho_updates,
            warm_start,
        };
        let model = MpcModel {
            a: &a,
            b: &b,
            q: &q,
            r: &r,
            p: &p,
        };
        let du_max = match du_max.filter(|o| !o.is_none()) {
            Some(du) => Some(bound("du_max", Some(du), m, f64::INFINITY)?),
            None => None,
        };
        let origin = Origin {
            a: a.clone(),
            b: b.clone(),
            q: q.clone(),
            r: r.clone(),
            p: given_p,
            bounds: bounds.clone(),
            du_max: du_max.clone(),
            horizon,
            settings,
        };
        let inner = match du_max {
            None => {
                let stages = vec![Stage::zeros(Dyn(n), Dyn(m)); horizon];
                let mpc = guard(|| Ok(CoreMpc::new(&model, bounds, settings, horizon, stages)))?
                    .map_err(mpc_error)?;
                Inner::Plain(mpc)
            }
            Some(du) => {
                let stages = vec![Stage::zeros(Dyn(n + m), Dyn(m)); horizon];
                let mpc = guard(|| {
                    Ok(CoreRateMpc::new(
                        &model, bounds, du, settings, horizon, stages,
                    ))
                })?
                .map_err(mpc_error)?;
                Inner::Rate(mpc)
            }
        };
        Ok(Self {
            inner,
            origin,
            history: Tape::default(),
            p,
            k,
            m,
            last: DVector::zeros(m),
        })
    }

    /// Plans from `x0`: `u, info = mpc.solve(x0, u_prev=None)`; `u` is the first input
    /// (inside `[u_min, u_max]`, and within `u_prev ± du_max` with rate limits; `u_prev`
    /// defaults to the last command returned, 0 before the first), `info` the solve's report
    /// (see the stub).
    #[pyo3(signature = (x0, u_prev = None))]
    fn solve<'py>(
        &mut self,
        py: Python<'py>,
        x0: &Bound<'py, PyAny>,
        u_prev: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        let x = vector("x0", x0, Finite::Required)?;
        expect_len("x0", &x, self.p.nrows(), "one per state")?;
        let u_prev = match u_prev.filter(|o| !o.is_none()) {
            Some(u) => {
                let u = vector("u_prev", u, Finite::Required)?;
                expect_len("u_prev", &u, self.m, "one per input")?;
                u
            }
            None => self.last.clone(),
        };
        let solution = self.run(&x, &u_prev)?.map_err(mpc_error)?;
        Ok((
            to_py_vector(py, &solution.command),
            report_dict(py, &solution.report)?,
        ))
    }

    /// Forgets the previous solution (and the last command): the next `solve` starts cold.
    fn reset(&mut self) {
        self.history.record(RESET, &[], &[]);
        match &mut self.inner {
            Inner::Plain(m) => m.reset(),
            Inner::Rate(r) => r.reset(),
        }
        self.last.fill(0.0);
    }

    /// The last plan's inputs `u_0 … u_{N-1}`, an `N × m` array.
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let plan = self.inner.core().plan();
        // With rate limits the plan's state holds x_{k+1} and then u_k.
        let u = match &self.inner {
            Inner::Plain(_) => DMatrix::from_fn(plan.len(), self.m, |k, i| plan[k].input()[i]),
            Inner::Rate(_) => {
                let n = self.p.nrows();
                DMatrix::from_fn(plan.len(), self.m, |k, i| plan[k].state()[n + i])
            }
        };
        to_py_matrix(py, &u)
    }

    /// The last plan's states `x_1 … x_N`, an `N × n` array.
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let plan = self.inner.core().plan();
        let x = DMatrix::from_fn(plan.len(), self.p.nrows(), |k, j| plan[k].state()[j]);
        to_py_matrix(py, &x)
    }

    /// The terminal weight `P` (the DARE solution when `P` was not given).
    #[getter]
    fn P<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_matrix(py, &self.p)
    }

    /// The LQR gain `K` of the DARE solution, or `None` when `P` was given.
    #[getter]
    fn K<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.k.as_ref().map(|k| to_py_matrix(py, k))
    }

    /// The horizon `N`.
    #[getter]
    fn horizon(&self) -> usize {
        self.inner.core().horizon()
    }

    /// Multiply-adds of a solve at most (the rollout plus the iteration budget).
    #[getter]
    fn work_bound(&self) -> usize {
        self.inner.core().work_bound()
    }

    /// A copy with the same warm start, penalty and last command (`copy.copy`).
    fn __copy__(&self) -> Self {
        self.clone()
    }

    /// A copy with the same state (`copy.deepcopy`): nothing is shared.
    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    /// Pickling: the MPC is built again from its construction arguments and its solves and
    /// resets since are replayed, which gives the same warm start, penalty and last command bit
    /// for bit, so the copy's next solve is the original's (a history past the tape's bound no
    /// longer pickles: `TypeError`; `copy.deepcopy` still copies).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        self.history.complete("MPC")?;
        let rebuild = py.import("upright._pickle")?.getattr("mpc")?;
        let o = &self.origin;
        let n = o.a.nrows();
        let history = PyList::empty(py);
        for (kind, values, _) in self.history.iter() {
            let item = match kind {
                SOLVE => ("solve", values[..n].to_vec(), values[n..].to_vec())
                    .into_pyobject(py)?
                    .into_any(),
                _ => ("reset",).into_pyobject(py)?.into_any(),
            };
            history.append(item)?;
        }
        let args = (
            to_py_matrix(py, &o.a),
            to_py_matrix(py, &o.b),
            to_py_matrix(py, &o.q),
            to_py_matrix(py, &o.r),
            to_py_vector(py, &o.bounds.u_min),
            to_py_vector(py, &o.bounds.u_max),
        );
        let kwargs = PyDict::new(py);
        let s = &o.settings;
        kwargs.set_item("horizon", o.horizon)?;
        kwargs.set_item("P", o.p.as_ref().map(|p| to_py_matrix(py, p)))?;
        kwargs.set_item("x_min", to_py_vector(py, &o.bounds.x_min))?;
        kwargs.set_item("x_max", to_py_vector(py, &o.bounds.x_max))?;
        kwargs.set_item("max_iterations", s.max_iterations)?;
        kwargs.set_item("eps_abs", s.eps_abs)?;
        kwargs.set_item("eps_rel", s.eps_rel)?;
        kwargs.set_item("rho", s.rho)?;
        kwargs.set_item("rho_state", s.rho_state)?;
        kwargs.set_item("relaxation", s.relaxation)?;
        kwargs.set_item("rho_updates", s.rho_updates)?;
        kwargs.set_item("warm_start", s.warm_start)?;
        kwargs.set_item("du_max", o.du_max.as_ref().map(|d| to_py_vector(py, d)))?;
        let state = (args, kwargs, history).into_pyobject(py)?;
        PyTuple::new(py, [rebuild, state.into_any()])
    }

    /// Replays a pickled history (see `__reduce__`); for `upright._pickle.mpc`. A solve that
    /// failed when it was made fails again and is passed over.
    fn _replay(&mut self, history: &Bound<'_, PyAny>) -> PyResult<()> {
        for item in history.try_iter()? {
            let item = item?;
            let kind: String = item.get_item(0)?.extract()?;
            match kind.as_str() {
                "solve" => {
                    let x: Vec<f64> = item.get_item(1)?.extract()?;
                    let u: Vec<f64> = item.get_item(2)?.extract()?;
                    let (n, m) = (self.p.nrows(), self.m);
                    if x.len() != n || u.len() != m {
                        return Err(PyValueError::new_err(format!(
                            "an MPC's history solves from {n} states and {m} inputs, not \
                             {} and {}",
                            x.len(),
                            u.len()
                        )));
                    }
                    let _failed_then_too =
                        self.run(&DVector::from_vec(x), &DVector::from_vec(u))?;
                }
                "reset" => self.reset(),
                other => {
                    return Err(PyValueError::new_err(format!(
                        "an MPC's history holds solve and reset entries, not {other:?}"
                    )))
                }
            }
        }
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!(
            "Mpc(states={}, inputs={}, horizon={}, max_iterations={}, rate_limited={})",
            self.p.nrows(),
            self.m,
            self.inner.core().horizon(),
            self.inner.core().settings().max_iterations,
            if matches!(self.inner, Inner::Rate(_)) {
                "True"
            } else {
                "False"
            }
        )
    }
}

/// One cold solve: `u0, U, X, info = mpc_solve(A, B, Q, R, P, x0, u_min, u_max, horizon, ...)`.
#[pyfunction]
#[pyo3(signature = (
    A, B, Q, R, P, x0, u_min, u_max, horizon, x_min = None, x_max = None,
    max_iterations = 50, eps_abs = 1e-4, eps_rel = 1e-4, rho = 1.0, rho_state = 1.0,
    relaxation = 1.6, rho_updates = 10, du_max = None, u_prev = None
))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(crate) fn mpc_solve<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    P: Option<&Bound<'py, PyAny>>,
    x0: &Bound<'py, PyAny>,
    u_min: &Bound<'py, PyAny>,
    u_max: &Bound<'py, PyAny>,
    horizon: usize,
    x_min: Option<&Bound<'py, PyAny>>,
    x_max: Option<&Bound<'py, PyAny>>,
    max_iterations: u32,
    eps_abs: f64,
    eps_rel: f64,
    rho: f64,
    rho_state: f64,
    relaxation: f64,
    rho_updates: u32,
    du_max: Option<&Bound<'py, PyAny>>,
    u_prev: Option<&Bound<'py, PyAny>>,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyDict>,
)> {
    let mut mpc = PyMpc::new(
        py,
        A,
        B,
        Q,
        R,
        u_min,
        u_max,
        horizon,
        P,
        x_min,
        x_max,
        max_iterations,
        eps_abs,
        eps_rel,
        rho,
        rho_state,
        relaxation,
        rho_updates,
        false,
        du_max,
    )?;
    let (u, info) = mpc.solve(py, x0, u_prev)?;
    Ok((u, mpc.inputs(py), mpc.states(py), info))
}
