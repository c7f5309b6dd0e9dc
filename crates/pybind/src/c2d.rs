//! Discretization of a continuous state-space model `(A, B, C, D)`: `c2d`, with the methods and
//! the formulas of `scipy.signal.cont2discrete` (zero- and first-order hold, the generalized
//! bilinear transform and its special cases, impulse invariance) plus `exp_euler`.
//!
//! The matrix exponentials are the core's (`upright_core::expm`), the same code the runtime
//! discretizes its models with.
#![allow(non_snake_case)] // Python-facing argument names follow the math (A, B, C, D).

use nalgebra::DMatrix;
use pyo3::exceptions::{PyOverflowError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use upright_core::expm::{exp_and_integral, expm};

use crate::convert::{expect_nonempty, expect_shape, expect_square, matrix, number, to_py_matrix};
use crate::errors::compute;

/// How a continuous model is sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Method {
    /// Exact zero-order hold.
    Zoh,
    /// Triangle (first-order) hold.
    Foh,
    /// Generalized bilinear transform with weight `alpha` (0: forward Euler, 1/2: Tustin,
    /// 1: backward difference).
    Gbt(f64),
    /// Impulse invariance (strictly proper models only).
    Impulse,
    /// `(e^{A dt}, B dt)`, the approximation Stanford Doggo's Kalman filter used.
    ExpEuler,
}

/// The method a name (and, for `"gbt"`, `alpha`) stands for.
pub(crate) fn method(name: &str, alpha: Option<f64>) -> PyResult<Method> {
    let method = match name {
        "zoh" => Method::Zoh,
        "foh" => Method::Foh,
        "tustin" | "bilinear" => Method::Gbt(0.5),
        "euler" | "forward_diff" => Method::Gbt(0.0),
        "backward_diff" => Method::Gbt(1.0),
        "impulse" => Method::Impulse,
        "exp_euler" => Method::ExpEuler,
        "gbt" => match alpha {
            Some(a) if (0.0..=1.0).contains(&a) => Method::Gbt(a),
            Some(a) => {
                return Err(PyValueError::new_err(format!(
                    "alpha = {} is outside [0, 1] (method \"gbt\")",
                    number(a)
                )))
            }
            None => {
                return Err(PyValueError::new_err(
                    "method \"gbt\" needs alpha in [0, 1]",
                ))
            }
        },
        other => {
            return Err(PyValueError::new_err(format!(
                "unknown discretization method {other:?}: expected \"zoh\", \"foh\", \"tustin\" \
                 (or \"bilinear\"), \"euler\" (or \"forward_diff\"), \"backward_diff\", \"gbt\", \
                 \"impulse\" or \"exp_euler\""
            )))
        }
    };
    if alpha.is_some() && name != "gbt" {
        return Err(PyValueError::new_err(format!(
            "alpha is only used by method \"gbt\", not {name:?}"
        )));
    }
    Ok(method)
}

/// A continuous (or, after [`sample`], discrete) model `(A, B, C, D)`.
#[derive(Clone, Debug)]
pub(crate) struct Model {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
}

/// Why a model could not be sampled.
#[derive(Debug)]
pub(crate) enum SampleError {
    /// The sample time is not a positive finite number.
    BadSampleTime(f64),
    /// `I - alpha dt A` is singular: the bilinear transform has a pole at `1 / (alpha dt)`.
    Singular,
    /// Impulse invariance of a model with a direct feedthrough.
    NotStrictlyProper,
}

fn sample_error(e: SampleError, dt: f64) -> PyErr {
    PyValueError::new_err(match e {
        SampleError::BadSampleTime(dt) => {
            format!(
                "the sample time dt must be positive and finite, got {}",
                number(dt)
            )
        }
        SampleError::Singular => format!(
            "I - alpha dt A is singular at dt = {}: A has an eigenvalue at 1/(alpha dt)",
            number(dt)
        ),
        SampleError::NotStrictlyProper => {
            "method \"impulse\" needs a strictly proper model (D = 0)".to_string()
        }
    })
}

/// Samples `model` every `dt` seconds with `how` (the formulas of `scipy.signal.cont2discrete`).
pub(crate) fn sample(model: &Model, dt: f64, how: Method) -> Result<Model, SampleError> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(SampleError::BadSampleTime(dt));
    }
    let Model { a, b, c, d } = model;
    let n = a.nrows();
    Ok(match how {
        Method::Zoh => {
            let (ad, bd) = exp_and_integral(a, b, dt);
            Model {
                a: ad,
                b: bd,
                c: c.clone(),
                d: d.clone(),
            }
        }
        Method::Foh => first_order_hold(model, dt),
        Method::Gbt(alpha) => {
            let ima = DMatrix::identity(n, n) - a * (alpha * dt);
            let lu = ima.clone().lu();
            let solve = |rhs: &DMatrix<f64>| lu.solve(rhs).ok_or(SampleError::Singular);
            let ad = solve(&(DMatrix::identity(n, n) + a * ((1.0 - alpha) * dt)))?;
            let bd = solve(&(b * dt))?;
            // C (I - alpha dt A)^-1, through the transposed system.
            let cd = ima
                .transpose()
                .lu()
                .solve(&c.transpose())
                .ok_or(SampleError::Singular)?
                .transpose();
            let dd = d + c * &bd * alpha;
            Model {
                a: ad,
                b: bd,
                c: cd,
                d: dd,
            }
        }
        Method::Impulse => {
            if d.iter().any(|v| *v != 0.0) {
                return Err(SampleError::NotStrictlyProper);
            }
            let ad = expm(a, dt);
            let bd = &ad * b * dt;
            let dd = c * b * dt;
            Model {
                a: ad,
                b: bd,
                c: c.clone(),
                d: dd,
            }
        }
        Method::ExpEuler => Model {
            a: expm(a, dt),
            b: b * dt,
            c: c.clone(),
            d: d.clone(),
        },
    })
}

/// Triangle hold: the exponential of `[[A dt, B dt, 0], [0, 0, I], [0, 0, 0]]` gives `e^{A dt}`
/// and the two input integrals the ramp between samples needs.
fn first_order_hold(model: &Model, dt: f64) -> Model {
    let Model { a, b, c, d } = model;
    let (n, m) = b.shape();
    let mut em = DMatrix::zeros(n + 2 * m, n + 2 * m);
    em.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    em.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    em.view_mut((n, n + m), (m, m)).fill_with_identity();
    let ms = expm(&em, 1.0);
    let ms11 = ms.view((0, 0), (n, n)).into_owned();
    let ms12 = ms.view((0, n), (n, m)).into_owned();
    let ms13 = ms.view((0, n + m), (n, m)).into_owned();
    let bd = &ms12 - &ms13 + &ms11 * &ms13;
    let dd = d + c * &ms13;
    Model {
        a: ms11,
        b: bd,
        c: c.clone(),
        d: dd,
    }
}

/// Reads and shape-checks `(A, B, C, D)`; `C` defaults to no outputs and `D` to zeros.
fn read_model(
    A: &Bound<'_, PyAny>,
    B: &Bound<'_, PyAny>,
    C: Option<&Bound<'_, PyAny>>,
    D: Option<&Bound<'_, PyAny>>,
) -> PyResult<Model> {
    let a = matrix("A", A)?;
    let n = expect_square("A", &a)?;
    let b = matrix("B", B)?;
    let m = b.ncols();
    expect_shape("B", &b, n, m, "rows = states of A")?;
    expect_nonempty("B", m, "columns (inputs)")?;
    let c = match C {
        Some(c) => matrix("C", c)?,
        None => DMatrix::zeros(0, n),
    };
    let p = c.nrows();
    expect_shape("C", &c, p, n, "columns = states of A")?;
    let d = match D {
        Some(d) => matrix("D", d)?,
        None => DMatrix::zeros(p, m),
    };
    expect_shape("D", &d, p, m, "rows = outputs of C, columns = inputs of B")?;
    Ok(Model { a, b, c, d })
}

/// Samples with the interpreter detached and checks that the result is finite.
pub(crate) fn sample_checked(
    py: Python<'_>,
    model: Model,
    dt: f64,
    how: Method,
) -> PyResult<Model> {
    let sampled = compute(py, move || sample(&model, dt, how))?.map_err(|e| sample_error(e, dt))?;
    let all = [&sampled.a, &sampled.b, &sampled.c, &sampled.d];
    if all.iter().any(|m| m.iter().any(|v| !v.is_finite())) {
        return Err(PyOverflowError::new_err(format!(
            "discretizing at dt = {} overflows double precision (e^(A dt) is not finite)",
            number(dt)
        )));
    }
    Ok(sampled)
}

/// Discretizes `ẋ = Ax + Bu, y = Cx + Du`: `Ad, Bd = c2d(A, B, dt, method="zoh")`, or
/// `Ad, Bd, Cd, Dd = c2d(A, B, dt, method, C=C, D=D)`. `upright.c2d` (the Python function)
/// also takes systems; this is the array form it calls.
///
/// Methods (as `scipy.signal.cont2discrete`): `"zoh"` exact zero-order hold; `"foh"` triangle
/// hold; `"tustin"`/`"bilinear"`; `"euler"`/`"forward_diff"` (`I + A dt`, `B dt`);
/// `"backward_diff"`; `"gbt"` with `alpha`; `"impulse"`; and `"exp_euler"` (`e^{A dt}`, `B dt`),
/// the approximation Stanford Doggo's Kalman filter used.
///
/// >>> Ad, Bd = upright.c2d([[0, 1], [0, 0]], [[0], [1]], 0.1)
/// >>> np.allclose(Bd, [[0.005], [0.1]])
/// True
#[pyfunction]
#[pyo3(signature = (A, B, dt, method = "zoh", C = None, D = None, alpha = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn c2d<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    dt: f64,
    method: &str,
    C: Option<&Bound<'py, PyAny>>,
    D: Option<&Bound<'py, PyAny>>,
    alpha: Option<f64>,
) -> PyResult<Bound<'py, PyTuple>> {
    let how = self::method(method, alpha)?;
    let with_outputs = C.is_some() || D.is_some();
    let model = read_model(A, B, C, D)?;
    let s = sample_checked(py, model, dt, how)?;
    let mut out = vec![to_py_matrix(py, &s.a), to_py_matrix(py, &s.b)];
    if with_outputs {
        out.push(to_py_matrix(py, &s.c));
        out.push(to_py_matrix(py, &s.d));
    }
    PyTuple::new(py, out)
}
