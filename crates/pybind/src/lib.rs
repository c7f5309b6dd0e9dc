//! upright's Python extension module, `upright._upright`, re-exported by the pure-python package
//! `upright` (`python/upright/__init__.py`).
//!
//! Everything here is a thin layer over `upright-core`'s dynamically sized (`nalgebra::Dyn`)
//! instantiation: arguments are converted once ([`convert`]), the core computes with the
//! interpreter detached, and core errors become Python exceptions in one place ([`errors`]). No
//! Rust panic crosses into Python: computations run under `catch_unwind`.
//!
//! Files, one concept each: [`control`] (LQR, Riccati, gain check), [`cross`] (the cross
//! weight `N` reduced away), [`c2d`] (discretization), [`kalman`] (Kalman gains, `dlqe` and the
//! filter), [`safety`] (the safety layer), [`tape`] (the bounded call record robots, filters and
//! safety layers pickle by), [`report_state`] (a pickled identification report), [`errors`],
//! [`convert`], and
//! the submodules [`sim`] (`upright.sim`: the simulated robots, `upright-sim`), [`sysid`]
//! (`upright.sysid`: identification, `upright-sysid`) and [`log`] (`upright.log`: MCAP logs,
//! through the root package `upright`).
//!
//! Extension points: a later area adds `src/<area>.rs` holding a `#[pymodule] mod` with its
//! classes and functions, exports it below as a submodule, and adds `python/upright/<area>.py`
//! (re-exporting `upright._upright.<area>`, so that `import upright.<area>` works) with its
//! stubs in `<area>.pyi` and tests in `tests/test_<area>.py`.

#![warn(missing_docs)]

pub mod c2d;
pub mod control;
pub mod convert;
pub mod cross;
pub mod errors;
pub mod kalman;
pub mod log;
pub mod mpc;
pub mod report_state;
pub mod safety;
pub mod sim;
pub mod sysid;
pub mod tape;

/// Control design, estimation and safety for balancing robots (Rust core, numpy arrays).
#[pyo3::pymodule(name = "_upright")]
mod upright_module {
    use pyo3::prelude::*;

    #[pymodule_export]
    use crate::c2d::c2d;
    #[pymodule_export]
    use crate::control::{care, check_gain, dare, dlqr, lqr, PyGainCheck};
    #[pymodule_export]
    use crate::errors::{
        panic_guard_selftest, NoConvergenceError, NotDetectableError, NotPersistentlyExcitingError,
        NotPositiveDefiniteError, NotPositiveSemidefiniteError, NotStabilizableError,
        SimulationDivergedError, UprightError,
    };
    #[pymodule_export]
    use crate::kalman::{dlqe, kalman_gain, PyKalman, PyKalmanGains};
    #[pymodule_export]
    use crate::log::log_module;
    #[pymodule_export]
    use crate::mpc::{mpc_solve, PyMpc};
    #[pymodule_export]
    use crate::safety::PySafety;
    #[pymodule_export]
    use crate::sim::sim_module;
    #[pymodule_export]
    use crate::sysid::sysid_module;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("CHI2_1DOF_999", upright_core::kalman::CHI2_1DOF_999)?;
        m.add("MAX_OUTPUTS", upright_core::kalman::MAX_OUTPUTS)?;
        m.add("MAX_SENSORS", crate::safety::MAX_SENSORS)?;
        m.add("MAX_ACTUATORS", crate::safety::MAX_ACTUATORS)?;
        Ok(())
    }
}
