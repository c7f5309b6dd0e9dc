//! The steady-state Kalman gain, with the filter gain `M` and the predictor gain `L = A·M` kept
//! apart (python-control's `dlqe` returns `L` under the name users expect for `M`: its #1173).

use crate::cancel::{Cancel, Never};
use crate::dare::dare_with;
use crate::dims::{Alloc, SquareDim};
use crate::riccati::LqrError;
use crate::stein::symmetric_part;
use nalgebra::{Cholesky, DefaultAllocator, Dim, OMatrix};

/// Steady-state gains of the filter `x[k+1] = A x[k] + w`, `y = C x + v`, `w ~ N(0, Qn)`,
/// `v ~ N(0, Rn)`.
#[derive(Clone, Debug, PartialEq)]
pub struct KalmanGains<N: Dim, P: Dim>
where
    DefaultAllocator: nalgebra::allocator::Allocator<N, N> + nalgebra::allocator::Allocator<N, P>,
{
    /// Filter (innovation) gain `M = P Cᵀ (C P Cᵀ + R)⁻¹`: `x̂[k|k] = x̂[k|k−1] + M (y − C x̂[k|k−1])`.
    /// MATLAB's `M`.
    pub filter_gain: OMatrix<f64, N, P>,
    /// Predictor gain `L = A M`: `x̂[k+1|k] = A x̂[k|k−1] + B u + L (y − C x̂[k|k−1])`.
    /// What `control.dlqe` returns.
    pub predictor_gain: OMatrix<f64, N, P>,
    /// Prior (predicted) covariance, the DARE solution.
    pub p_prior: OMatrix<f64, N, N>,
    /// Posterior covariance `(I − M C) P_prior`.
    pub p_post: OMatrix<f64, N, N>,
}

/// Solves the filter DARE `P = A P Aᵀ − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ + Q` (the dual of the LQR
/// DARE) and returns both gains.
pub fn kalman_gain<N: SquareDim, P: Dim>(
    a: &OMatrix<f64, N, N>,
    c: &OMatrix<f64, P, N>,
    qn: &OMatrix<f64, N, N>,
    rn: &OMatrix<f64, P, P>,
) -> Result<KalmanGains<N, P>, LqrError>
where
    DefaultAllocator: Alloc<N, P>,
{
    kalman_gain_with(a, c, qn, rn, &Never)
}

/// [`kalman_gain`] that asks `cancel` once per iteration of the DARE.
pub fn kalman_gain_with<N: SquareDim, P: Dim>(
    a: &OMatrix<f64, N, N>,
    c: &OMatrix<f64, P, N>,
    qn: &OMatrix<f64, N, N>,
    rn: &OMatrix<f64, P, P>,
    cancel: &dyn Cancel,
) -> Result<KalmanGains<N, P>, LqrError>
where
    DefaultAllocator: Alloc<N, P>,
{
    let dual = dare_with::<N, P>(&a.transpose(), &c.transpose(), qn, rn, cancel)?;
    let p_prior = dual.p;
    let pct = &p_prior * c.transpose();
    let s = symmetric_part(&(c * &pct + rn));
    let chol = Cholesky::new(s).ok_or(LqrError::RNotPositiveDefinite)?;
    let filter_gain = chol.solve(&pct.transpose()).transpose();
    let predictor_gain = a * &filter_gain;
    let (n, _) = a.shape_generic();
    let identity = OMatrix::<f64, N, N>::identity_generic(n, n);
    let p_post = symmetric_part(&((identity - &filter_gain * c) * &p_prior));
    Ok(KalmanGains {
        filter_gain,
        predictor_gain,
        p_prior,
        p_post,
    })
}
