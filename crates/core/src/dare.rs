//! Discrete algebraic Riccati equation and discrete LQR.
//!
//! `P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q`, `K = (R + BᵀPB)⁻¹ BᵀPA`.
//!
//! Two stages, both multiplication-and-inversion only:
//! 1. the structure-preserving doubling algorithm (SDA, Chu–Fan–Lin 2005) converges
//!    quadratically to the stabilizing solution from `(A, BR⁻¹Bᵀ, Q)`;
//! 2. Newton–Hewer refinement in correction form, `P ← P + ΔP` with
//!    `ΔP = A_clᵀ ΔP A_cl + Res(P)` solved by doubling ([`crate::stein`]). Solving for the small
//!    correction rather than for `P` itself is what brings the ill-conditioned Doggo problem at
//!    1 kHz (‖P‖ ≈ 4e9, cond(ctrb) ≈ 6e9) to a few 1e-8 of the 40-digit gain.
//!
//! When `Q` leaves an unstable mode unweighted (e.g. minimum-energy control, `Q = 0`) SDA finds a
//! non-stabilizing solution; the solver then restarts SDA on `Q + δI`, whose solution is
//! stabilizing, and lets the Newton stage (which keeps a stabilizing gain stabilizing) converge to
//! the true stabilizing solution of the original `Q`.

use crate::cancel::{check, Cancel, Cancelled, Never};
use crate::dims::{Alloc, SquareAlloc, SquareDim};
use crate::eig::{self, Domain};
use crate::riccati::{diagnose, prepare, solution, LqrError, LqrSolution};
use crate::stein::{solve_stein_with, symmetric_part, SteinError};
use nalgebra::{Cholesky, DefaultAllocator, Dim, OMatrix};

/// SDA iteration cap (it converges quadratically: 10-30 steps on hard problems).
const SDA_MAX_ITERATIONS: usize = 100;
/// Newton refinement cap.
const NEWTON_MAX_ITERATIONS: usize = 12;
/// Regularizations `δ / scale` tried on `Q` when plain SDA does not stabilize.
const REGULARIZATIONS: [f64; 3] = [1e-8, 1e-5, 1e-2];

/// Solves the DARE and returns the stabilizing solution with its gain and closed loop.
pub fn dare<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M>,
{
    dare_with(a, b, q, r, &Never)
}

/// [`dare`] that asks `cancel` once per iteration and returns [`LqrError::Cancelled`] when it
/// says stop.
pub fn dare_with<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    cancel: &dyn Cancel,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M>,
{
    match undiagnosed_dare(a, b, q, r, cancel) {
        Err(e @ LqrError::NoConvergence { .. }) => {
            Err(diagnose(a, b, q, Domain::Discrete, e, cancel))
        }
        other => other,
    }
}

/// The DARE without the PBH tests that name the cause of a failure: the CARE's starting-gain
/// search tries several sampled plants and diagnoses once, on the continuous one.
pub(crate) fn undiagnosed_dare<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    cancel: &dyn Cancel,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M>,
{
    let (_, g) = prepare(a, b, q, r, Domain::Discrete, cancel)?;
    let (p, iterations) = stabilizing_start(a, b, q, r, &g, cancel)?;
    let (p, k, residual) = match newton_refine(a, b, q, r, p, cancel) {
        Ok(Some(refined)) => refined,
        Ok(None) => {
            return Err(LqrError::NoConvergence {
                iterations,
                margin: f64::INFINITY,
            })
        }
        Err(Cancelled) => return Err(LqrError::Cancelled),
    };
    solution(a, b, k, p, residual, Domain::Discrete, iterations)
}

/// A stabilizing `P` from SDA on `Q`, or else on `Q + δI` for growing `δ`, and the SDA
/// iterations it took. The error reports the margin of the last non-stabilizing solution, or an
/// infinite one when no attempt gave a finite solution at all.
fn stabilizing_start<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    g: &OMatrix<f64, N, N>,
    cancel: &dyn Cancel,
) -> Result<(OMatrix<f64, N, N>, usize), LqrError>
where
    DefaultAllocator: Alloc<N, M>,
{
    let (n, _) = a.shape_generic();
    let identity = OMatrix::<f64, N, N>::identity_generic(n, n);
    let scale = 1.0 + q.amax() + g.amax();
    let mut iterations = 0;
    let mut margin = f64::INFINITY;
    for delta in core::iter::once(0.0).chain(REGULARIZATIONS) {
        let regularized;
        let h = if delta == 0.0 {
            q
        } else {
            regularized = q + &identity * (delta * scale);
            &regularized
        };
        let (p, used) = sda::<N>(a, g, h, cancel)?;
        iterations += used;
        if let Some(p) = p {
            match closed_loop_margin(a, b, r, &p) {
                Some(m) if m < 0.0 => return Ok((p, iterations)),
                Some(m) => margin = m,
                None => margin = f64::INFINITY,
            }
        }
    }
    Err(LqrError::NoConvergence { iterations, margin })
}

/// Discrete LQR: the DARE solution, named as in MATLAB / python-control.
pub fn dlqr<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M>,
{
    dare(a, b, q, r)
}

/// [`dlqr`] with a cancellation hook (see [`dare_with`]).
pub fn dlqr_with<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    cancel: &dyn Cancel,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M>,
{
    dare_with(a, b, q, r, cancel)
}

/// The structure-preserving doubling iteration for `X = Aᵀ X (I + G X)⁻¹ A + H`, and the
/// iterations it ran. `None` on breakdown (singular `I + GH`, overflow) or no convergence.
#[allow(clippy::type_complexity)]
fn sda<N: SquareDim>(
    a: &OMatrix<f64, N, N>,
    g: &OMatrix<f64, N, N>,
    h: &OMatrix<f64, N, N>,
    cancel: &dyn Cancel,
) -> Result<(Option<OMatrix<f64, N, N>>, usize), Cancelled>
where
    DefaultAllocator: SquareAlloc<N>,
{
    let (n, _) = a.shape_generic();
    let identity = OMatrix::<f64, N, N>::identity_generic(n, n);
    let (mut ak, mut gk, mut hk) = (a.clone(), g.clone(), h.clone());
    for iteration in 1..=SDA_MAX_ITERATIONS {
        check(cancel)?;
        let lu = (&identity + &gk * &hk).lu();
        let (Some(w_a), Some(w_g)) = (lu.solve(&ak), lu.solve(&gk)) else {
            return Ok((None, iteration));
        };
        let h_next = symmetric_part(&(&hk + ak.transpose() * &hk * &w_a));
        gk = symmetric_part(&(&gk + &ak * &w_g * ak.transpose()));
        ak = &ak * &w_a;
        let change = (&h_next - &hk).amax();
        hk = h_next;
        if !hk.amax().is_finite() {
            return Ok((None, iteration));
        }
        if change <= 4.0 * f64::EPSILON * hk.amax() {
            return Ok((Some(hk), iteration));
        }
    }
    Ok((None, SDA_MAX_ITERATIONS))
}

/// `K = (R + BᵀPB)⁻¹ BᵀPA` and the Cholesky factor of `R + BᵀPB`.
pub(crate) fn discrete_gain<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    r: &OMatrix<f64, M, M>,
    p: &OMatrix<f64, N, N>,
) -> Option<OMatrix<f64, M, N>>
where
    DefaultAllocator: Alloc<N, M>,
{
    let btp = b.transpose() * p;
    let s = symmetric_part(&(r + &btp * b));
    Cholesky::new(s).map(|c| c.solve(&(btp * a)))
}

fn closed_loop_margin<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    r: &OMatrix<f64, M, M>,
    p: &OMatrix<f64, N, N>,
) -> Option<f64>
where
    DefaultAllocator: Alloc<N, M>,
{
    let k = discrete_gain(a, b, r, p)?;
    let eigs = eig::eigenvalues::<N>(&(a - b * k))?;
    Some(eig::worst_margin(&eigs, Domain::Discrete))
}

/// DARE residual `Res(P) = Q − P + AᵀPA − (BᵀPA)ᵀ K` for the gain `K` of `P`.
fn residual<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    p: &OMatrix<f64, N, N>,
    k: &OMatrix<f64, M, N>,
) -> OMatrix<f64, N, N>
where
    DefaultAllocator: Alloc<N, M>,
{
    let pa = p * a;
    let btpa = b.transpose() * &pa;
    symmetric_part(&(q - p + a.transpose() * pa - btpa.transpose() * k))
}

/// `(P, K, relative residual)` of a refined solution.
type Refined<N, M> = (OMatrix<f64, N, N>, OMatrix<f64, M, N>, f64);

/// Newton–Hewer steps in correction form from a stabilizing `P`; keeps the best iterate.
/// `Ok(None)` when `P` has no gain (`R + BᵀPB` not positive definite).
fn newton_refine<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    mut p: OMatrix<f64, N, N>,
    cancel: &dyn Cancel,
) -> Result<Option<Refined<N, M>>, Cancelled>
where
    DefaultAllocator: Alloc<N, M>,
{
    let Some(mut k) = discrete_gain(a, b, r, &p) else {
        return Ok(None);
    };
    let mut res = residual(a, b, q, &p, &k);
    let mut best = res.amax();
    // Already at rounding level (a well-conditioned problem that doubling solved to the last
    // digits): a Newton step, one Stein solve, could not improve it. Ill-conditioned problems
    // (Doggo at 1 kHz) leave a larger residual and are refined.
    let (n, _) = a.shape_generic();
    let rounding = 4.0 * f64::EPSILON * n.value() as f64 * (1.0 + q.amax() + p.amax());
    if best <= rounding {
        return Ok(Some((p.clone(), k, best / p.amax().max(1.0))));
    }
    for _ in 0..NEWTON_MAX_ITERATIONS {
        check(cancel)?;
        let closed = a - b * &k;
        let dp = match solve_stein_with(&closed, &res, cancel) {
            Ok(dp) => dp,
            Err(SteinError::Cancelled) => return Err(Cancelled),
            Err(_) => break,
        };
        let p_next = symmetric_part(&(&p + &dp));
        let Some(k_next) = discrete_gain(a, b, r, &p_next) else {
            break;
        };
        let res_next = residual(a, b, q, &p_next, &k_next);
        let size = res_next.amax();
        if size.partial_cmp(&best) != Some(core::cmp::Ordering::Less) {
            // The residual is at rounding level: keep the best iterate.
            break;
        }
        p = p_next;
        k = k_next;
        res = res_next;
        best = size;
        if dp.amax() <= 4.0 * f64::EPSILON * p.amax() {
            break;
        }
    }
    Ok(Some((p.clone(), k, best / p.amax().max(1.0))))
}
