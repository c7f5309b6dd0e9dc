//! What the DARE and CARE solvers share: input validation (shapes, values and the size limit),
//! the error type, the solution.

use crate::cancel::{Cancel, Cancelled};
use crate::dims::{expect_finite, expect_shape, Alloc, NonFiniteError, ShapeError, SquareDim};
use crate::eig::{self, Domain};
use crate::stein::symmetric_part;
use nalgebra::{Cholesky, Complex, DefaultAllocator, Dim, OMatrix, OVector};

/// Most states a Riccati problem may have. The work grows as the cube of the size and the PBH
/// tests that name a failure's cause solve one `n × n` eigenproblem per unstable mode: at 100
/// states a CARE that fails takes seconds, at 200 minutes. The bound keeps every solve short and
/// every step between two cancellation checks a few milliseconds long.
pub const MAX_STATES: usize = 100;
/// Most inputs (columns of `B`) a Riccati problem may have.
pub const MAX_INPUTS: usize = 100;

/// Why an LQR / Riccati problem has no (computable) stabilizing solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LqrError {
    /// A matrix has the wrong shape.
    Shape(ShapeError),
    /// A matrix holds NaN or an infinity.
    NonFinite(NonFiniteError),
    /// `Q` or `R` is not symmetric.
    NotSymmetric {
        /// `"Q"` or `"R"`.
        name: &'static str,
        /// Largest `|M - Mᵀ|` entry.
        asymmetry: f64,
    },
    /// `Q` has a negative eigenvalue.
    QNotPositiveSemidefinite {
        /// The most negative eigenvalue.
        min_eigenvalue: f64,
    },
    /// `R` is not positive definite (Cholesky failed).
    RNotPositiveDefinite,
    /// An unstable mode of `A` that the inputs cannot reach (PBH test).
    NotStabilizable {
        /// The eigenvalue of `A`.
        mode: Complex<f64>,
    },
    /// A mode on the stability boundary that `Q` does not see: no stabilizing solution exists.
    NotDetectable {
        /// The eigenvalue of `A`.
        mode: Complex<f64>,
    },
    /// The iteration did not produce a stabilizing solution.
    NoConvergence {
        /// Iterations spent.
        iterations: usize,
        /// Closed-loop stability margin reached (≥ 0 means unstable; not finite when the
        /// iteration broke down: a singular matrix or an overflow).
        margin: f64,
    },
    /// CARE: no stabilizing gain to start Newton's iteration from. The discrete LQR of the
    /// plant sampled at each step tried failed, or its gain did not stabilize the continuous
    /// loop (typically a plant that is nearly uncontrollable in floating point).
    NoStartingGain {
        /// The largest (first) sampling step tried, seconds.
        largest_dt: f64,
        /// The smallest (last) sampling step tried, seconds.
        smallest_dt: f64,
        /// Sampling steps tried.
        steps: usize,
    },
    /// The problem is larger than [`MAX_STATES`] states or [`MAX_INPUTS`] inputs.
    TooLarge {
        /// States (rows of `A`).
        states: usize,
        /// Inputs (columns of `B`).
        inputs: usize,
    },
    /// The [`Cancel`] hook stopped the solver.
    Cancelled,
}

impl From<Cancelled> for LqrError {
    fn from(_: Cancelled) -> Self {
        Self::Cancelled
    }
}

impl From<ShapeError> for LqrError {
    fn from(e: ShapeError) -> Self {
        Self::Shape(e)
    }
}
impl From<NonFiniteError> for LqrError {
    fn from(e: NonFiniteError) -> Self {
        Self::NonFinite(e)
    }
}

impl core::fmt::Display for LqrError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Shape(e) => e.fmt(f),
            Self::NonFinite(e) => e.fmt(f),
            Self::NotSymmetric { name, asymmetry } => {
                write!(f, "{name} is not symmetric (max |{name} - {name}ᵀ| = {asymmetry:e})")
            }
            Self::QNotPositiveSemidefinite { min_eigenvalue } => write!(
                f,
                "Q is not positive semidefinite (smallest eigenvalue {min_eigenvalue:e})"
            ),
            Self::RNotPositiveDefinite => write!(f, "R is not positive definite"),
            Self::NotStabilizable { mode } => write!(
                f,
                "(A, B) is not stabilizable: the mode at {} + {}i is unstable and no input reaches it",
                mode.re, mode.im
            ),
            Self::NotDetectable { mode } => write!(
                f,
                "(A, Q) is not detectable: the mode at {} + {}i is on the stability boundary and Q does not weight it",
                mode.re, mode.im
            ),
            Self::NoConvergence { iterations, margin } if margin.is_finite() => write!(
                f,
                "no stabilizing solution after {iterations} iterations (closed-loop margin {margin:e})"
            ),
            Self::NoConvergence { iterations, .. } => write!(
                f,
                "no stabilizing solution: the iteration broke down (a singular matrix or an \
                 overflow) within {iterations} iterations"
            ),
            Self::NoStartingGain {
                largest_dt,
                smallest_dt,
                steps,
            } => write!(
                f,
                "no stabilizing gain to start the continuous Riccati iteration from: the discrete \
                 LQR of the plant sampled at {steps} steps from {largest_dt:.3e} s down to \
                 {smallest_dt:.3e} s failed or did not stabilize A - BK (the plant is stabilizable \
                 by the PBH test, but may be too close to uncontrollable for double precision)"
            ),
            Self::TooLarge { states, inputs } => write!(
                f,
                "the problem has {states} states and {inputs} inputs: the Riccati solvers take at \
                 most {MAX_STATES} states and {MAX_INPUTS} inputs"
            ),
            Self::Cancelled => f.write_str("the Riccati solver was cancelled before it finished"),
        }
    }
}

/// A solved LQR problem. Feedback is `u = −K x`.
#[derive(Clone, Debug, PartialEq)]
pub struct LqrSolution<N: Dim, M: Dim>
where
    DefaultAllocator: nalgebra::allocator::Allocator<M, N>
        + nalgebra::allocator::Allocator<N, N>
        + nalgebra::allocator::Allocator<N>,
{
    /// The optimal gain.
    pub k: OMatrix<f64, M, N>,
    /// The stabilizing Riccati solution (the cost-to-go `xᵀ P x`).
    pub p: OMatrix<f64, N, N>,
    /// Eigenvalues of `A − B K`.
    pub poles: OVector<Complex<f64>, N>,
    /// Discrete: spectral radius of `A − BK`. Continuous: spectral abscissa (largest real part).
    pub stability: f64,
    /// Riccati residual `max|Res(P)| / max(1, max|P|)` at the returned `P`.
    pub relative_residual: f64,
    /// Time domain of the problem.
    pub domain: Domain,
}

/// Validated inputs of a Riccati problem: `R`'s Cholesky factor and the scale of the data.
pub(crate) struct Validated<M: Dim>
where
    DefaultAllocator: nalgebra::allocator::Allocator<M, M>,
{
    pub chol_r: Cholesky<f64, M>,
}

/// The validated inputs and `G = B R⁻¹ Bᵀ`, as [`prepare`] gives them.
pub(crate) type Prepared<N, M> = (Validated<M>, OMatrix<f64, N, N>);

/// What the continuous and the discrete solver both establish before iterating: valid inputs
/// (with `R`'s Cholesky factor), a detectable `(A, Q)` in `domain` (else no stabilizing solution
/// exists and [`LqrError::NotDetectable`] names the mode), and `G = B R⁻¹ Bᵀ`.
pub(crate) fn prepare<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
    domain: Domain,
    cancel: &dyn Cancel,
) -> Result<Prepared<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M>,
{
    let v = validate(a, b, q, r)?;
    if let Some(mode) = eig::unobservable_mode_with(a, q, domain, true, cancel)? {
        return Err(LqrError::NotDetectable { mode });
    }
    let g = symmetric_part(&(b * v.chol_r.solve(&b.transpose())));
    Ok((v, g))
}

/// Checks shapes, finiteness, symmetry, `Q ⪰ 0` and `R ≻ 0`.
pub(crate) fn validate<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    r: &OMatrix<f64, M, M>,
) -> Result<Validated<M>, LqrError>
where
    DefaultAllocator: Alloc<N, M>,
{
    let (n, m) = (a.nrows(), b.ncols());
    expect_shape("A", a, n, n)?;
    expect_shape("B", b, n, m)?;
    expect_shape("Q", q, n, n)?;
    expect_shape("R", r, m, m)?;
    if n > MAX_STATES || m > MAX_INPUTS {
        return Err(LqrError::TooLarge {
            states: n,
            inputs: m,
        });
    }
    expect_finite("A", a)?;
    expect_finite("B", b)?;
    expect_finite("Q", q)?;
    expect_finite("R", r)?;
    check_symmetric("Q", q)?;
    check_symmetric("R", r)?;
    let q_scale = q.amax().max(f64::MIN_POSITIVE);
    match eig::min_symmetric_eigenvalue::<N>(q) {
        Some(min) if min >= -1e-12 * q_scale => {}
        Some(min) => {
            return Err(LqrError::QNotPositiveSemidefinite {
                min_eigenvalue: min,
            })
        }
        None => {
            return Err(LqrError::QNotPositiveSemidefinite {
                min_eigenvalue: f64::NAN,
            })
        }
    }
    let chol_r = Cholesky::new(r.clone()).ok_or(LqrError::RNotPositiveDefinite)?;
    Ok(Validated { chol_r })
}

fn check_symmetric<N: Dim>(name: &'static str, m: &OMatrix<f64, N, N>) -> Result<(), LqrError>
where
    DefaultAllocator: nalgebra::allocator::Allocator<N, N>,
{
    let asymmetry = (m - m.transpose()).amax();
    if asymmetry <= 1e-12 * m.amax().max(f64::MIN_POSITIVE) {
        Ok(())
    } else {
        Err(LqrError::NotSymmetric { name, asymmetry })
    }
}

/// Names the reason no stabilizing solution was found: an uncontrollable unstable mode, an
/// unobservable boundary mode, or else `failure` (what the iteration itself reported).
pub(crate) fn diagnose<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    q: &OMatrix<f64, N, N>,
    domain: Domain,
    failure: LqrError,
    cancel: &dyn Cancel,
) -> LqrError
where
    DefaultAllocator: Alloc<N, M>,
{
    match eig::uncontrollable_mode_with(a, b, domain, cancel) {
        Err(Cancelled) => return LqrError::Cancelled,
        Ok(Some(mode)) => return LqrError::NotStabilizable { mode },
        Ok(None) => {}
    }
    match eig::unobservable_mode_with(a, q, domain, true, cancel) {
        Err(Cancelled) => LqrError::Cancelled,
        Ok(Some(mode)) => LqrError::NotDetectable { mode },
        Ok(None) => failure,
    }
}

/// Packs `K`, `P` and the closed loop into a solution.
pub(crate) fn solution<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    k: OMatrix<f64, M, N>,
    p: OMatrix<f64, N, N>,
    relative_residual: f64,
    domain: Domain,
    iterations: usize,
) -> Result<LqrSolution<N, M>, LqrError>
where
    DefaultAllocator: Alloc<N, M>,
{
    let closed = a - b * &k;
    let poles = eig::eigenvalues::<N>(&closed).ok_or(LqrError::NoConvergence {
        iterations,
        margin: f64::NAN,
    })?;
    let margin = eig::worst_margin(&poles, domain);
    if margin >= 0.0 || !margin.is_finite() {
        return Err(LqrError::NoConvergence { iterations, margin });
    }
    let stability = match domain {
        Domain::Discrete => margin + 1.0,
        Domain::Continuous => margin,
    };
    Ok(LqrSolution {
        k,
        p,
        poles,
        stability,
        relative_residual,
        domain,
    })
}
