//! The factorizations cached once per problem: the Riccati recursion of the ADMM subproblem
//! (cost `Q + diag ρ_x`, `R + diag ρ_u`, terminal `P + diag ρ_x`) and of the plain problem
//! (`Q`, `R`, `P`), from the terminal stage back to the first.
//!
//! With them one ADMM iteration is two sweeps of matrix-vector products (no factorization, no
//! division), which is what makes the iteration cheap enough for a 1 kHz loop. The gains vary
//! along the horizon because the subproblem's terminal cost is `P + diag ρ_x`, not the
//! subproblem's own Riccati fixed point: caching one gain (as TinyMPC does) would solve a
//! slightly different problem.

use super::error::MpcError;
use super::problem::MpcProblem;
use super::stage::Stage;
use crate::dims::{Alloc, SquareDim};
use crate::stein::symmetric_part;
use nalgebra::{Cholesky, DefaultAllocator, Dim, OMatrix, OVector};

/// Which gain of the stages a recursion fills.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Recursion {
    /// The ADMM subproblem's (penalized) gains, closed loops and `S⁻¹`.
    Admm,
    /// The plain problem's gains.
    Plain,
}

/// Runs the recursion of `w`'s model and weights over `stages` (already cut to the horizon) with penalties `rho_x`,
/// `rho_u` (zero for [`Recursion::Plain`]).
pub(crate) fn factor<NX: SquareDim, NU: Dim>(
    w: &MpcProblem<NX, NU>,
    rho_x: &OVector<f64, NX>,
    rho_u: &OVector<f64, NU>,
    stages: &mut [Stage<NX, NU>],
    which: Recursion,
) -> Result<(), MpcError>
where
    DefaultAllocator: Alloc<NX, NU>,
{
    let q = &w.q + OMatrix::from_diagonal(rho_x);
    let r = &w.r + OMatrix::from_diagonal(rho_u);
    // Cost-to-go Hessian at x_{k+1}, starting with the terminal one.
    let mut p_next = &w.p + OMatrix::from_diagonal(rho_x);
    for (stage_index, stage) in stages.iter_mut().enumerate().rev() {
        let btp = w.b.transpose() * &p_next;
        let s = symmetric_part(&(&r + &btp * &w.b));
        let chol = Cholesky::new(s).ok_or(MpcError::NotConvex { stage: stage_index })?;
        let gain = chol.solve(&(btp * &w.a));
        let closed = &w.a - &w.b * &gain;
        // Joseph-like form: symmetric and positive semidefinite by construction.
        p_next = symmetric_part(
            &(&q + gain.transpose() * &r * &gain + closed.transpose() * &p_next * &closed),
        );
        if !(gain.iter().all(|v| v.is_finite()) && p_next.iter().all(|v| v.is_finite())) {
            return Err(MpcError::NotConvex { stage: stage_index });
        }
        match which {
            Recursion::Admm => {
                stage.s_inv = chol.inverse();
                stage.gain = gain;
                stage.closed = closed;
            }
            Recursion::Plain => stage.plain_gain = gain,
        }
    }
    Ok(())
}
