//! Evaluating a gain someone hands you: does it stabilize, and how far from optimal is it?
//!
//! The Doggo report prints a `K` that stabilizes its own printed model under neither sign
//! convention; this is the check that says so.

use crate::cancel::{check, Cancel, Never};
use crate::care::care_with;
use crate::dare::dare_with;
use crate::dims::{expect_finite, expect_shape, Alloc, SquareDim};
use crate::eig::{self, Domain};
use crate::riccati::{LqrError, LqrSolution};
use crate::stein::{cayley_shift, solve_lyapunov_with, solve_stein_with};
use nalgebra::allocator::Allocator;
use nalgebra::{Complex, DefaultAllocator, Dim, OMatrix, OVector, U0};

/// The verdict on a given gain `K` (feedback `u = −K x`).
#[derive(Clone, Debug, PartialEq)]
pub struct GainCheck<N: Dim, M: Dim>
where
    DefaultAllocator: Allocator<M, N> + Allocator<N, N> + Allocator<N>,
{
    /// Whether `A − B K` is stable.
    pub stable: bool,
    /// Eigenvalues of `A − B K`.
    pub poles: OVector<Complex<f64>, N>,
    /// Spectral radius (discrete) or abscissa (continuous) of `A − B K`.
    pub stability: f64,
    /// Whether `A + B K` is stable: `true` with `stable == false` means the gain was printed for
    /// the convention `u = +K x`.
    pub stable_with_opposite_sign: bool,
    /// The cost matrix `P_K` of the given gain (`xᵀ P_K x` is its cost from `x`), when stable.
    pub cost: Option<OMatrix<f64, N, N>>,
    /// `trace(P_K) / trace(P*)`, where `P_K` is the cost of the given gain: 1 for the optimal
    /// gain, larger for worse; `None` when unstable (infinite cost) or the optimum is unavailable.
    pub cost_ratio: Option<f64>,
    /// `‖K − K*‖_F / ‖K*‖_F`, when the optimum is available.
    pub distance_to_optimal: Option<f64>,
    /// The optimal design, or why there is none.
    pub optimal: Result<LqrSolution<N, M>, LqrError>,
}

/// Checks `k` against the LQR problem `(A, B, Q, R)` in `domain`.
pub fn check_gain<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    k: &OMatrix<f64, M, N>,
    domain: Domain,
) -> Result<GainCheck<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M> + Allocator<N, U0>,
{
    check_gain_with(a, b, q, r, k, domain, &Never)
}

/// [`check_gain`] that asks `cancel` once per iteration of its solvers.
pub fn check_gain_with<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    k: &OMatrix<f64, M, N>,
    domain: Domain,
    cancel: &dyn Cancel,
) -> Result<GainCheck<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M> + Allocator<N, U0>,
{
    expect_shape("K", k, b.ncols(), a.nrows())?;
    expect_finite("K", k)?;
    let optimal = match domain {
        Domain::Discrete => dare_with(a, b, q, r, cancel),
        Domain::Continuous => care_with(a, b, q, r, cancel),
    };
    if let Err(
        e @ (LqrError::Shape(_)
        | LqrError::NonFinite(_)
        | LqrError::TooLarge { .. }
        | LqrError::Cancelled),
    ) = optimal
    {
        return Err(e);
    }
    let closed = a - b * k;
    let poles = eig::eigenvalues::<N>(&closed).ok_or(LqrError::NoConvergence {
        iterations: 0,
        margin: f64::NAN,
    })?;
    let margin = eig::worst_margin(&poles, domain);
    let stable = margin < 0.0;
    let opposite =
        eig::eigenvalues::<N>(&(a + b * k)).is_some_and(|e| eig::worst_margin(&e, domain) < 0.0);
    let stability = match domain {
        Domain::Discrete => margin + 1.0,
        Domain::Continuous => margin,
    };
    let cost = if stable {
        cost_of_gain(&closed, q, r, k, domain, &poles, cancel)
    } else {
        None
    };
    check(cancel)?;
    let (cost_ratio, distance_to_optimal) = match &optimal {
        Ok(opt) => {
            let distance = (k - &opt.k).norm() / opt.k.norm().max(f64::MIN_POSITIVE);
            let ratio = cost
                .as_ref()
                .map(|p| p.trace() / opt.p.trace().max(f64::MIN_POSITIVE));
            (ratio, Some(distance))
        }
        Err(_) => (None, None),
    };
    Ok(GainCheck {
        stable,
        poles,
        stability,
        stable_with_opposite_sign: opposite,
        cost,
        cost_ratio,
        distance_to_optimal,
        optimal,
    })
}

/// The cost matrix `P_K` of a stabilizing gain: `P = A_clᵀ P A_cl + Q + KᵀRK` (discrete) or
/// `A_clᵀ P + P A_cl + Q + KᵀRK = 0` (continuous).
fn cost_of_gain<N: SquareDim, M: Dim>(
    closed: &OMatrix<f64, N, N>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    k: &OMatrix<f64, M, N>,
    domain: Domain,
    poles: &OVector<Complex<f64>, N>,
    cancel: &dyn Cancel,
) -> Option<OMatrix<f64, N, N>>
where
    DefaultAllocator: Alloc<N, M>,
{
    let w = q + k.transpose() * r * k;
    match domain {
        Domain::Discrete => solve_stein_with(closed, &w, cancel).ok(),
        Domain::Continuous => {
            let (min, max) = eig::modulus_range(poles);
            solve_lyapunov_with(closed, &w, cayley_shift(min, max), cancel).ok()
        }
    }
}
