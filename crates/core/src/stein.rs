//! Stein (discrete Lyapunov) and continuous Lyapunov equations, by doubling.
//!
//! `X = Fᵀ X F + W` is solved by Smith's doubling `X ← X + Fᵀ X F`, `F ← F²`: after `k` steps
//! `X = Σ_{j<2ᵏ} (Fᵀ)ʲ W Fʲ`, so a spectral radius of 0.9987 (Doggo at 1 kHz) needs about 15
//! steps. The continuous equation `AᵀX + XA + W = 0` is mapped onto a Stein equation by the
//! Cayley transform `F = (A + γI)(A − γI)⁻¹`, `W_d = 2γ (A − γI)⁻ᵀ W (A − γI)⁻¹`, which only
//! needs an LU solve. Only multiplications and one inversion: no LAPACK.

use crate::cancel::{Cancel, Never};
use crate::dims::{SquareAlloc, SquareDim};
use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix};

/// Most doubling steps: `2⁶⁴` terms of the series, far past any spectral radius below 1 - 1e-15.
const MAX_DOUBLINGS: usize = 64;

/// Why a Stein or Lyapunov equation could not be solved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SteinError {
    /// The series did not converge: `F` is not stable (spectral radius ≥ 1) or `A` not Hurwitz.
    NotStable,
    /// `A − γI` is singular for the chosen shift.
    SingularShift,
    /// The [`Cancel`] hook stopped the doubling.
    Cancelled,
}

/// Solves `X = Fᵀ X F + W` for stable `F` (spectral radius < 1).
pub fn solve_stein<N: Dim>(
    f: &OMatrix<f64, N, N>,
    w: &OMatrix<f64, N, N>,
) -> Result<OMatrix<f64, N, N>, SteinError>
where
    DefaultAllocator: Allocator<N, N>,
{
    solve_stein_with(f, w, &Never)
}

/// [`solve_stein`] that asks `cancel` before every doubling step.
pub fn solve_stein_with<N: Dim>(
    f: &OMatrix<f64, N, N>,
    w: &OMatrix<f64, N, N>,
    cancel: &dyn Cancel,
) -> Result<OMatrix<f64, N, N>, SteinError>
where
    DefaultAllocator: Allocator<N, N>,
{
    let mut x = symmetric_part(w);
    let mut fk = f.clone();
    for _ in 0..MAX_DOUBLINGS {
        if cancel.cancelled() {
            return Err(SteinError::Cancelled);
        }
        let step = fk.transpose() * &x * &fk;
        let step_norm = step.amax();
        x += step;
        x = symmetric_part(&x);
        if !step_norm.is_finite() || !x.amax().is_finite() {
            return Err(SteinError::NotStable);
        }
        if step_norm <= f64::EPSILON * x.amax() * 0.5 || step_norm == 0.0 {
            return Ok(x);
        }
        fk = &fk * &fk;
    }
    Err(SteinError::NotStable)
}

/// Solves `Aᵀ X + X A + W = 0` for Hurwitz `A`, with Cayley shift `gamma > 0`.
///
/// A good shift is the geometric mean of the smallest and largest eigenvalue moduli of `A`;
/// see [`cayley_shift`].
pub fn solve_lyapunov<N: SquareDim>(
    a: &OMatrix<f64, N, N>,
    w: &OMatrix<f64, N, N>,
    gamma: f64,
) -> Result<OMatrix<f64, N, N>, SteinError>
where
    DefaultAllocator: SquareAlloc<N>,
{
    solve_lyapunov_with(a, w, gamma, &Never)
}

/// [`solve_lyapunov`] that asks `cancel` before every doubling step.
pub fn solve_lyapunov_with<N: SquareDim>(
    a: &OMatrix<f64, N, N>,
    w: &OMatrix<f64, N, N>,
    gamma: f64,
    cancel: &dyn Cancel,
) -> Result<OMatrix<f64, N, N>, SteinError>
where
    DefaultAllocator: SquareAlloc<N>,
{
    let (n, _) = a.shape_generic();
    let identity = OMatrix::<f64, N, N>::identity_generic(n, n);
    let shifted = a - &identity * gamma;
    let lu = shifted.lu();
    // V = (A − γI)⁻¹ ;  F = (A + γI) V = I + 2γ V (the two factors commute)
    let v = lu.try_inverse().ok_or(SteinError::SingularShift)?;
    let f = &identity + &v * (2.0 * gamma);
    let wd = v.transpose() * w * &v * (2.0 * gamma);
    solve_stein_with(&f, &wd, cancel)
}

/// The Cayley shift `γ = √(|λ|min · |λ|max)` from eigenvalue moduli, clamped away from zero.
pub fn cayley_shift(min_modulus: f64, max_modulus: f64) -> f64 {
    let g = libm::sqrt(min_modulus.max(1e-6 * max_modulus) * max_modulus);
    if g.is_finite() && g > 0.0 {
        g
    } else {
        1.0
    }
}

/// `(M + Mᵀ) / 2`.
pub fn symmetric_part<N: Dim>(m: &OMatrix<f64, N, N>) -> OMatrix<f64, N, N>
where
    DefaultAllocator: Allocator<N, N>,
{
    (m + m.transpose()) * 0.5
}
