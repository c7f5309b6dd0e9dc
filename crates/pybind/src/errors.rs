//! upright's Python exception classes, the one place where core errors become Python exceptions,
//! and the guard that keeps a Rust panic from ever crossing the FFI boundary.
//!
//! Bad *input* (a wrong shape, NaN, an asymmetric weight, an unknown method name) is a
//! `ValueError`, as numpy and scipy do. A well-formed problem that has no answer (not
//! stabilizable, not detectable, no convergence, `Q` not PSD, `R` not PD) is one of upright's own
//! classes, all subclasses of `upright.UprightError`, carrying the evidence as attributes.

use std::cell::{Cell, RefCell};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use nalgebra::Complex;
use pyo3::create_exception;
use pyo3::exceptions::{
    PyException, PyFileNotFoundError, PyKeyboardInterrupt, PyOSError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::PyComplex;
use upright_core::kalman::KalmanError;
use upright_core::model::ModelError;
use upright_core::safety::LimitsError;
use upright_core::{Cancel, LqrError};
use upright_sim::SimError;
use upright_sysid::SysidError;

use crate::convert::number;

create_exception!(
    upright,
    UprightError,
    PyException,
    "Base class of every error upright raises for a well-formed problem it cannot solve."
);
create_exception!(
    upright,
    NotStabilizableError,
    UprightError,
    "An unstable mode no input can reach (PBH test); `.mode` is the eigenvalue of A."
);
create_exception!(
    upright,
    NotDetectableError,
    UprightError,
    "A mode on the stability boundary the weight (or the sensors) cannot see; `.mode` is the eigenvalue."
);
create_exception!(
    upright,
    NoConvergenceError,
    UprightError,
    "The iteration found no stabilizing solution; `.iterations` and `.margin` say how far it got."
);
create_exception!(
    upright,
    NotPositiveSemidefiniteError,
    UprightError,
    "A weight or covariance that must be positive semidefinite (Q, Qn) has a negative eigenvalue; `.min_eigenvalue`."
);
create_exception!(
    upright,
    NotPositiveDefiniteError,
    UprightError,
    "A matrix that must be positive definite (R, Rn, an innovation covariance) is not."
);

create_exception!(
    upright,
    SimulationDivergedError,
    UprightError,
    "The simulated physics produced a non-finite state; `.time` is the sim time (s) it was seen at."
);
create_exception!(
    upright,
    NotPersistentlyExcitingError,
    UprightError,
    "Identification: the input does not excite the model; `.regressor` names the collinear term."
);

/// Which problem a Riccati error came from: the filter DARE is the dual of the regulator DARE, so
/// its `(A, B)` is `(Aᵀ, Cᵀ)` and its weights are the noise covariances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Problem {
    /// `dlqr`, `lqr`, `dare`, `care`, `check_gain`: weights `Q`, `R`.
    Regulator,
    /// `kalman_gain`, `Kalman.steady_state`: the dual problem, covariances `Qn`, `Rn`.
    Estimator,
}

fn complex(mode: Complex<f64>) -> String {
    let sign = if mode.im.is_sign_negative() { '-' } else { '+' };
    format!("{}{sign}{}j", number(mode.re), number(mode.im.abs()))
}

/// Attaches `name = value` to the exception instance (best effort: an exception is raised
/// either way).
fn with_attr<'py, V: IntoPyObject<'py>>(
    py: Python<'py>,
    err: PyErr,
    name: &str,
    value: V,
) -> PyErr {
    // Setting an attribute on a fresh exception instance cannot meaningfully fail; if it does,
    // the exception is still the right class with the right message.
    let _ = err.value(py).setattr(name, value);
    err
}

/// Converts a Riccati / LQR error into the Python exception for `problem`.
pub(crate) fn lqr_error(py: Python<'_>, e: LqrError, problem: Problem) -> PyErr {
    let (q, r) = match problem {
        Problem::Regulator => ("Q", "R"),
        Problem::Estimator => ("Qn", "Rn"),
    };
    match e {
        LqrError::Shape(s) => PyValueError::new_err(s.to_string()),
        LqrError::NonFinite(n) => PyValueError::new_err(n.to_string()),
        LqrError::NotSymmetric { name, asymmetry } => {
            let name = if name == "Q" { q } else { r };
            PyValueError::new_err(format!(
                "{name} is not symmetric (max |{name} - {name}.T| = {})",
                number(asymmetry)
            ))
        }
        LqrError::QNotPositiveSemidefinite { min_eigenvalue } => with_attr(
            py,
            NotPositiveSemidefiniteError::new_err(format!(
                "{q} is not positive semidefinite (smallest eigenvalue {})",
                number(min_eigenvalue)
            )),
            "min_eigenvalue",
            min_eigenvalue,
        ),
        LqrError::RNotPositiveDefinite => {
            NotPositiveDefiniteError::new_err(format!("{r} is not positive definite"))
        }
        LqrError::NotStabilizable { mode } => {
            let msg = match problem {
                Problem::Regulator => format!(
                    "(A, B) is not stabilizable: the mode at {} is unstable and no input reaches it",
                    complex(mode)
                ),
                // Dual: an unstable mode of Aᵀ that Cᵀ does not reach is a mode C does not see.
                Problem::Estimator => format!(
                    "(A, C) is not detectable: the mode at {} is unstable and no sensor sees it",
                    complex(mode)
                ),
            };
            let err = match problem {
                Problem::Regulator => NotStabilizableError::new_err(msg),
                Problem::Estimator => NotDetectableError::new_err(msg),
            };
            with_attr(py, err, "mode", mode_py(py, mode))
        }
        LqrError::NotDetectable { mode } => {
            let msg = match problem {
                Problem::Regulator => format!(
                    "(A, Q) is not detectable: the mode at {} is on the stability boundary and Q does not weight it",
                    complex(mode)
                ),
                // Dual: a boundary mode the process noise does not excite.
                Problem::Estimator => format!(
                    "(A, Qn) is not stabilizable: the mode at {} is on the stability boundary and no process noise excites it",
                    complex(mode)
                ),
            };
            let err = match problem {
                Problem::Regulator => NotDetectableError::new_err(msg),
                Problem::Estimator => NotStabilizableError::new_err(msg),
            };
            with_attr(py, err, "mode", mode_py(py, mode))
        }
        LqrError::NoConvergence { iterations, margin } => {
            let err = NoConvergenceError::new_err(e.to_string());
            let err = with_attr(py, err, "iterations", iterations);
            with_attr(py, err, "margin", margin)
        }
        LqrError::NoStartingGain { .. } => {
            let err = NoConvergenceError::new_err(e.to_string());
            let err = with_attr(py, err, "iterations", 0);
            with_attr(py, err, "margin", f64::NAN)
        }
        LqrError::TooLarge { .. } => PyValueError::new_err(e.to_string()),
        // Only reached when a cancel hook stopped the solver without a pending Python signal.
        LqrError::Cancelled => PyKeyboardInterrupt::new_err(e.to_string()),
    }
}

fn mode_py(py: Python<'_>, mode: Complex<f64>) -> Bound<'_, PyComplex> {
    PyComplex::from_doubles(py, mode.re, mode.im)
}

/// Converts a discretization error (bad sample time, shapes, NaN): always bad input.
pub(crate) fn model_error(e: ModelError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Converts a Kalman filter error.
pub(crate) fn kalman_error(py: Python<'_>, e: KalmanError) -> PyErr {
    match e {
        KalmanError::Shape(s) => PyValueError::new_err(s.to_string()),
        KalmanError::NonFinite(n) => PyValueError::new_err(n.to_string()),
        KalmanError::InnovationNotPositiveDefinite => NotPositiveDefiniteError::new_err(
            "innovation covariance C P C.T + R is not positive definite (check R, P0 and Q)",
        ),
        KalmanError::Design(d) => lqr_error(py, d, Problem::Estimator),
    }
}

/// Converts a safety-limits error: the limits table is bad input.
pub(crate) fn limits_error(e: LimitsError) -> PyErr {
    let msg = match e {
        LimitsError::EmptyCommandWindow { actuator } => {
            format!("command window of actuator {actuator} is empty or NaN (need min <= max)")
        }
        LimitsError::BadRate { actuator } => {
            format!("rate limit of actuator {actuator} is negative or NaN")
        }
        LimitsError::BadTilt => {
            "tilt: the channel does not exist or the cutoff is not positive".to_string()
        }
    };
    PyValueError::new_err(msg)
}

/// Converts a simulation error: a bad configuration is bad input (`ValueError`), a diverged
/// physics run is [`SimulationDivergedError`] with `.time`, anything else (an unreadable URDF)
/// is `UprightError`.
pub(crate) fn sim_error(py: Python<'_>, e: SimError) -> PyErr {
    match e {
        SimError::InvalidConfig { .. } => PyValueError::new_err(e.to_string()),
        SimError::Diverged { time_s } => with_attr(
            py,
            SimulationDivergedError::new_err(format!(
                "{e}: the command or the state left the range the physics can integrate"
            )),
            "time",
            time_s,
        ),
        other => UprightError::new_err(other.to_string()),
    }
}

/// Converts an identification error: unreadable files are `OSError`, input that does not excite
/// the model is [`NotPersistentlyExcitingError`] (`.regressor`), everything else (columns, NaN,
/// too few samples, sample time, model spec, options) is bad input, `ValueError`.
pub(crate) fn sysid_error(py: Python<'_>, e: SysidError) -> PyErr {
    match e {
        SysidError::Io { ref source, .. } => io_error(source.kind(), e.to_string()),
        SysidError::NotPersistentlyExciting { ref regressor } => {
            let regressor = regressor.clone();
            with_attr(
                py,
                NotPersistentlyExcitingError::new_err(e.to_string()),
                "regressor",
                regressor,
            )
        }
        // Only reached when the stop flag was set without a pending Python signal.
        SysidError::Cancelled => PyKeyboardInterrupt::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// Converts a log-reading error: a missing or unreadable file is `FileNotFoundError` /
/// `OSError`; a file that is not MCAP, is empty or is corrupted (the message names the file and
/// the byte offset) is `ValueError`.
pub(crate) fn log_error(e: upright_log::LogReadError) -> PyErr {
    use upright_log::LogReadError;
    match e {
        LogReadError::Io { ref source, .. } => io_error(source.kind(), e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// `FileNotFoundError` for a missing file, `OSError` otherwise, with `message`.
pub(crate) fn io_error(kind: std::io::ErrorKind, message: String) -> PyErr {
    if kind == std::io::ErrorKind::NotFound {
        PyFileNotFoundError::new_err(message)
    } else {
        PyOSError::new_err(message)
    }
}

/// Runs a computation with the interpreter detached (other Python threads keep running) and with
/// any Rust panic caught and turned into `UprightError`, so that nothing unwinds across the FFI.
/// The computation's own error comes back as the inner `Result` for the caller to convert.
pub(crate) fn compute<T, E, F>(py: Python<'_>, f: F) -> PyResult<Result<T, E>>
where
    T: Send,
    E: Send,
    F: FnOnce() -> Result<T, E> + Send,
{
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|payload| internal_error(payload.as_ref()))
}

/// How often a long computation looks for a pending signal: Ctrl-C raises `KeyboardInterrupt`
/// within this (plus one solver step, a few milliseconds at the size limits).
const SIGNAL_POLL: Duration = Duration::from_millis(10);

/// Python's signal handlers, run from a detached computation on the thread that called it: at
/// most every [`SIGNAL_POLL`] it attaches and runs them, keeps the first exception they raise
/// (`KeyboardInterrupt` for Ctrl-C) and from then on asks the computation to stop.
struct PythonSignals {
    last: Cell<Instant>,
    raised: RefCell<Option<PyErr>>,
}

impl PythonSignals {
    fn new() -> Self {
        Self {
            last: Cell::new(Instant::now()),
            raised: RefCell::new(None),
        }
    }

    /// Runs the handlers now; their exception, if any.
    fn poll() -> Option<PyErr> {
        Python::attach(|py| py.check_signals()).err()
    }
}

impl Cancel for PythonSignals {
    fn cancelled(&self) -> bool {
        if self.raised.borrow().is_some() {
            return true;
        }
        if self.last.get().elapsed() < SIGNAL_POLL {
            return false;
        }
        self.last.set(Instant::now());
        let raised = Self::poll();
        let stop = raised.is_some();
        *self.raised.borrow_mut() = raised;
        stop
    }
}

/// [`compute`] for an iterative solver: `f` gets a [`Cancel`] hook that runs Python's signal
/// handlers every [`SIGNAL_POLL`], so Ctrl-C stops it and its `KeyboardInterrupt` is raised.
pub(crate) fn compute_cancellable<T, E, F>(py: Python<'_>, f: F) -> PyResult<Result<T, E>>
where
    T: Send,
    E: Send,
    F: FnOnce(&dyn Cancel) -> Result<T, E> + Send,
{
    let (result, raised) = py.detach(|| {
        let signals = PythonSignals::new();
        let result = catch_unwind(AssertUnwindSafe(|| f(&signals)));
        (result, signals.raised.into_inner())
    });
    if let Some(e) = raised {
        return Err(e);
    }
    result.map_err(|payload| internal_error(payload.as_ref()))
}

/// Runs `f` on a thread of its own while the calling thread, detached, runs Python's signal
/// handlers every [`SIGNAL_POLL`]: the first exception they raise (`KeyboardInterrupt`) is
/// raised at once, and `f`'s stop flag is set so that it ends at its next check. For work with
/// long steps that cannot be interrupted inside (a least-squares fit of a million samples).
pub(crate) fn compute_interruptible<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce(&dyn Fn() -> bool) -> T + Send + 'static,
{
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name("upright-compute".into())
        .spawn(move || {
            let result = catch_unwind(AssertUnwindSafe(|| f(&|| flag.load(Ordering::Relaxed))))
                .map_err(|payload| panic_text(payload.as_ref()));
            // The receiver is gone when the call was interrupted: nobody waits for the result.
            let _ = tx.send(result);
        })
        .map_err(|e| UprightError::new_err(format!("cannot start a worker thread: {e}")))?;
    let outcome = py.detach(move || loop {
        match rx.recv_timeout(SIGNAL_POLL) {
            Ok(result) => break Ok(result),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                break Ok(Err("the worker thread ended without a result".to_string()))
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Some(e) = PythonSignals::poll() {
                    stop.store(true, Ordering::Relaxed);
                    break Err(e);
                }
            }
        }
    })?;
    outcome.map_err(|what| {
        UprightError::new_err(format!("internal error in upright (please report): {what}"))
    })
}

/// Runs `f` (which needs the interpreter) with any Rust panic turned into `UprightError`.
pub(crate) fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f))
        .unwrap_or_else(|payload| Err(internal_error(payload.as_ref())))
}

fn internal_error(payload: &(dyn std::any::Any + Send)) -> PyErr {
    let what = panic_text(payload);
    UprightError::new_err(format!("internal error in upright (please report): {what}"))
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string())
}

/// Self-test of the panic guard (used by the test suite): panics inside [`compute`] (detached)
/// or [`guard`] and lets the guard turn it into `UprightError`. Never panics across the FFI.
#[pyfunction]
#[pyo3(name = "_panic_guard_selftest")]
pub(crate) fn panic_guard_selftest(py: Python<'_>, detached: bool) -> PyResult<()> {
    if detached {
        compute(py, || -> Result<(), ()> { panic!("panic guard self-test") })?
            .map_err(|()| UprightError::new_err("unreachable"))
    } else {
        guard(|| panic!("panic guard self-test"))
    }
}
