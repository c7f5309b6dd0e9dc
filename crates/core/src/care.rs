//! Continuous algebraic Riccati equation and continuous LQR.
//!
//! `AᵀP + PA − PBR⁻¹BᵀP + Q = 0`, `K = R⁻¹BᵀP`.
//!
//! Newton–Kleinman in correction form: from a stabilizing gain, `P ← P + ΔP` where
//! `A_clᵀΔP + ΔP A_cl + Res(P) = 0` is solved through the Cayley transform and doubling
//! ([`crate::stein::solve_lyapunov`]). The first stabilizing gain comes from the discrete LQR of
//! the same plant sampled fast (ZOH at `dt = 0.2 / ‖A‖₁`, weights `Q dt`, `R dt`), whose gain
//! tends to the continuous one as `dt → 0`; if it does not stabilize the continuous loop, `dt` is
//! halved. Only multiplications and inversions.

use crate::cancel::{check, Cancel, Never};
use crate::dare::undiagnosed_dare;
use crate::dims::{Alloc, SquareDim};
use crate::eig::{self, Domain};
use crate::expm::{exp_and_integral, norm1};
use crate::riccati::{diagnose, prepare, solution, LqrError, LqrSolution};
use crate::stein::{cayley_shift, solve_lyapunov_with, symmetric_part, SteinError};
use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix};

/// Newton–Kleinman iteration cap (quadratic convergence: 5-15 steps).
const NEWTON_MAX_ITERATIONS: usize = 40;
/// Halvings of the sampling step tried for the starting gain.
const START_HALVINGS: usize = 8;

/// Solves the CARE and returns the stabilizing solution with its gain and closed loop.
pub fn care<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M> + Allocator<N, nalgebra::U0>,
{
    care_with(a, b, q, r, &Never)
}

/// [`care`] that asks `cancel` once per iteration and returns [`LqrError::Cancelled`] when it
/// says stop.
pub fn care_with<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    cancel: &dyn Cancel,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M> + Allocator<N, nalgebra::U0>,
{
    let (v, g) = prepare(a, b, q, r, Domain::Continuous, cancel)?;
    let fail = |e: LqrError| match e {
        LqrError::Cancelled => e,
        _ => diagnose(a, b, q, Domain::Continuous, e, cancel),
    };

    let mut p = starting_solution(a, b, q, r, &g, cancel).map_err(fail)?;
    let mut best = care_residual(a, q, &g, &p).amax();
    let mut iterations = 0;
    for _ in 0..NEWTON_MAX_ITERATIONS {
        check(cancel)?;
        iterations += 1;
        let closed = a - &g * &p;
        let Some(eigs) = eig::eigenvalues::<N>(&closed) else {
            break;
        };
        let (min, max) = eig::modulus_range(&eigs);
        let res = care_residual(a, q, &g, &p);
        let dp = match solve_lyapunov_with(&closed, &res, cayley_shift(min, max), cancel) {
            Ok(dp) => dp,
            Err(SteinError::Cancelled) => return Err(LqrError::Cancelled),
            Err(_) => break,
        };
        let p_next = symmetric_part(&(&p + &dp));
        let size = care_residual(a, q, &g, &p_next).amax();
        // Far from the solution Newton's residual need not shrink monotonically; near it, a step
        // that does not lower the residual only moves P within its rounding noise.
        let refining = dp.amax() <= 1e-8 * p.amax();
        if refining && size.partial_cmp(&best) != Some(core::cmp::Ordering::Less) {
            break;
        }
        p = p_next;
        best = size;
        if dp.amax() <= 4.0 * f64::EPSILON * p.amax() {
            break;
        }
    }
    let k = v.chol_r.solve(&(b.transpose() * &p));
    let residual = best / p.amax().max(1.0);
    solution(a, b, k, p, residual, Domain::Continuous, iterations).map_err(|e| match e {
        e @ LqrError::NoConvergence { .. } => fail(e),
        other => other,
    })
}

/// Continuous LQR: the CARE solution, named as in MATLAB / python-control.
pub fn lqr<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M> + Allocator<N, nalgebra::U0>,
{
    care(a, b, q, r)
}

/// [`lqr`] with a cancellation hook (see [`care_with`]).
pub fn lqr_with<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    cancel: &dyn Cancel,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M> + Allocator<N, nalgebra::U0>,
{
    care_with(a, b, q, r, cancel)
}

/// `AᵀP + PA − PGP + Q`.
fn care_residual<N: Dim>(
    a: &OMatrix<f64, N, N>,
    q: &OMatrix<f64, N, N>,
    g: &OMatrix<f64, N, N>,
    p: &OMatrix<f64, N, N>,
) -> OMatrix<f64, N, N>
where
    DefaultAllocator: Allocator<N, N>,
{
    let pa = p * a;
    symmetric_part(&(pa.transpose() + &pa - p * g * p + q))
}

/// A `P` whose gain stabilizes the continuous loop, from the discrete LQR of the fast-sampled
/// plant; [`LqrError::NoStartingGain`] names the steps tried when none does.
fn starting_solution<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    g: &OMatrix<f64, N, N>,
    cancel: &dyn Cancel,
) -> Result<OMatrix<f64, N, N>, LqrError>
where
    DefaultAllocator: Alloc<N, M> + Allocator<N, nalgebra::U0>,
{
    let largest_dt = 0.2 / norm1(a).max(1e-3);
    let mut dt = largest_dt;
    for step in 1..=START_HALVINGS {
        check(cancel)?;
        let (ad, bd) = exp_and_integral(a, b, dt);
        match undiagnosed_dare(&ad, &bd, &(q * dt), &(r * dt), cancel) {
            Ok(s) => {
                // The continuous gain of this P, R⁻¹BᵀP, is what Newton's first step will use.
                let closed = a - g * &s.p;
                let stable = eig::eigenvalues::<N>(&closed)
                    .is_some_and(|e| eig::worst_margin(&e, Domain::Continuous) < 0.0);
                if stable {
                    return Ok(s.p);
                }
            }
            Err(LqrError::Cancelled) => return Err(LqrError::Cancelled),
            Err(_) => {}
        }
        if step < START_HALVINGS {
            dt *= 0.5;
        }
    }
    Err(LqrError::NoStartingGain {
        largest_dt,
        smallest_dt: dt,
        steps: START_HALVINGS,
    })
}
