//! The cross weight `N` of an LQR cost `xᵀQx + uᵀRu + 2xᵀNu` (python-control's `N`, scipy's
//! `s`), reduced to a problem without it so that the core's solvers apply unchanged.
//!
//! Substituting `u = v − R⁻¹Nᵀx` turns the cost into `xᵀ(Q − NR⁻¹Nᵀ)x + vᵀRv` and the dynamics
//! into `(A − BR⁻¹Nᵀ)x + Bv`, in both continuous and discrete time. The Riccati solution `S` and
//! the closed-loop eigenvalues are the same for both problems, and the gains differ by `R⁻¹Nᵀ`:
//! `K = K̄ + R⁻¹Nᵀ`.

use nalgebra::DMatrix;
use pyo3::prelude::*;

use crate::convert::number;
use crate::errors::NotPositiveSemidefiniteError;

/// The reduced problem's `(Ā, Q̄)` and the gain offset `R⁻¹Nᵀ`, or `None` when `R` is singular
/// (the core then reports `R` not positive definite on the original problem).
pub(crate) struct Reduced {
    /// `A − B R⁻¹ Nᵀ`.
    pub a: DMatrix<f64>,
    /// `Q − N R⁻¹ Nᵀ`, symmetrized so that rounding does not read as an asymmetric weight.
    pub q: DMatrix<f64>,
    /// `R⁻¹ Nᵀ`, added back to the reduced gain.
    pub offset: DMatrix<f64>,
}

/// Reduces `(A, B, Q, R, N)`; `None` when `R` cannot be inverted.
pub(crate) fn reduce(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    n: &DMatrix<f64>,
) -> Option<Reduced> {
    let offset = r.clone().lu().solve(&n.transpose())?;
    let correction = n * &offset;
    let correction = (&correction + correction.transpose()) * 0.5;
    Some(Reduced {
        a: a - b * &offset,
        q: q - correction,
        offset,
    })
}

/// The error for a reduced weight that is not positive semidefinite, naming what was reduced.
pub(crate) fn reduced_not_psd(py: Python<'_>, q: &str, n: &str, r: &str, min: f64) -> PyErr {
    let err = NotPositiveSemidefiniteError::new_err(format!(
        "{q} - {n} {r}^-1 {n}' is not positive semidefinite (smallest eigenvalue {}): the cross \
         term {n} is too large for the weights {q} and {r}",
        number(min)
    ));
    // Best effort: the exception is the right class with the right message either way.
    let _ = err.value(py).setattr("min_eigenvalue", min);
    err
}
