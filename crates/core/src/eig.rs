//! Eigenvalues, stability, and the PBH tests that name the mode behind a failed design.

use crate::cancel::{check, Cancel, Cancelled, Never};
use crate::dims::{Alloc, SquareAlloc, SquareDim};
use nalgebra::{Complex, DefaultAllocator, Dim, OMatrix, OVector, Schur, SymmetricEigen};

/// Whether "stable" means inside the unit circle or in the open left half-plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Domain {
    /// Continuous time: stable when every eigenvalue has a negative real part.
    Continuous,
    /// Discrete time: stable when every eigenvalue is inside the unit circle.
    Discrete,
}

impl Domain {
    /// The stability measure of one eigenvalue: its real part (continuous) or its modulus minus
    /// one (discrete). Negative means stable.
    pub fn margin(self, lambda: Complex<f64>) -> f64 {
        match self {
            Domain::Continuous => lambda.re,
            Domain::Discrete => libm::hypot(lambda.re, lambda.im) - 1.0,
        }
    }
}

/// Iteration budget of the Schur and symmetric eigen solvers, per dimension.
const ITERATIONS_PER_DIM: usize = 1_000;

/// Eigenvalues of a real square matrix (through the real Schur form). `None` if the QR
/// iteration did not converge or the matrix is not finite.
pub fn eigenvalues<N: SquareDim>(m: &OMatrix<f64, N, N>) -> Option<OVector<Complex<f64>, N>>
where
    DefaultAllocator: SquareAlloc<N>,
{
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let n = m.nrows().max(1);
    Schur::try_new(m.clone(), f64::EPSILON, ITERATIONS_PER_DIM * n).map(|s| s.complex_eigenvalues())
}

/// The largest stability measure over `eigs` (see [`Domain::margin`]): the spectral abscissa
/// (continuous) or spectral radius minus one (discrete). Negative means stable.
pub fn worst_margin<N: Dim>(eigs: &OVector<Complex<f64>, N>, domain: Domain) -> f64
where
    DefaultAllocator: nalgebra::allocator::Allocator<N>,
{
    eigs.iter()
        .map(|l| domain.margin(*l))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Spectral radius `max |λ|`.
pub fn spectral_radius<N: Dim>(eigs: &OVector<Complex<f64>, N>) -> f64
where
    DefaultAllocator: nalgebra::allocator::Allocator<N>,
{
    eigs.iter()
        .map(|l| libm::hypot(l.re, l.im))
        .fold(0.0, f64::max)
}

/// Smallest and largest eigenvalue modulus `(min |λ|, max |λ|)`.
pub fn modulus_range<N: Dim>(eigs: &OVector<Complex<f64>, N>) -> (f64, f64)
where
    DefaultAllocator: nalgebra::allocator::Allocator<N>,
{
    eigs.iter()
        .map(|l| libm::hypot(l.re, l.im))
        .fold((f64::INFINITY, 0.0), |(lo, hi), m| (lo.min(m), hi.max(m)))
}

/// Smallest eigenvalue of a real symmetric matrix (`None` if the solver did not converge).
pub fn min_symmetric_eigenvalue<N: SquareDim>(m: &OMatrix<f64, N, N>) -> Option<f64>
where
    DefaultAllocator: SquareAlloc<N>,
{
    let n = m.nrows().max(1);
    SymmetricEigen::try_new(m.clone(), f64::EPSILON, ITERATIONS_PER_DIM * n)
        .map(|e| e.eigenvalues.iter().copied().fold(f64::INFINITY, f64::min))
}

/// Largest and smallest eigenvalue of a real symmetric matrix.
pub fn symmetric_eigen_range<N: SquareDim>(m: &OMatrix<f64, N, N>) -> Option<(f64, f64)>
where
    DefaultAllocator: SquareAlloc<N>,
{
    let n = m.nrows().max(1);
    SymmetricEigen::try_new(m.clone(), f64::EPSILON, ITERATIONS_PER_DIM * n).map(|e| {
        let min = e.eigenvalues.iter().copied().fold(f64::INFINITY, f64::min);
        let max = e
            .eigenvalues
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        (min, max)
    })
}

/// Relative threshold on `σ_min²` below which a PBH rank test reports rank deficiency.
const PBH_TOLERANCE: f64 = 1e-13;

/// The PBH controllability test: the first eigenvalue `λ` of `A` that is not strictly stable in
/// `domain` and at which `[A − λI, B]` loses rank, i.e. an unstable mode the input cannot reach.
///
/// The rank test uses `σ_min([A − λI, B])² = λ_min((A − λI)(A − λI)ᴴ + B Bᴴ)`, an `n × n`
/// Hermitian eigenproblem, so no `n × (n+m)` SVD is needed.
pub fn uncontrollable_mode<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    domain: Domain,
) -> Option<Complex<f64>>
where
    DefaultAllocator: Alloc<N, M>,
{
    uncontrollable_mode_with(a, b, domain, &Never).unwrap_or(None)
}

/// [`uncontrollable_mode`] that asks `cancel` before each eigenvalue's rank test (one `n × n`
/// Hermitian eigenproblem each: seconds in all for a few hundred states).
pub fn uncontrollable_mode_with<N: SquareDim, M: Dim>(
    a: &OMatrix<f64, N, N>,
    b: &OMatrix<f64, N, M>,
    domain: Domain,
    cancel: &dyn Cancel,
) -> Result<Option<Complex<f64>>, Cancelled>
where
    DefaultAllocator: Alloc<N, M>,
{
    let bbt = b * b.transpose();
    deficient_mode(a, &bbt, domain, false, cancel)
}

/// The dual PBH test for `(A, W)` with `W = CᵀC` (or `Q`): the first eigenvalue not strictly
/// stable at which `[A − λI; C]` loses rank. With `on_boundary_only`, only modes on the stability
/// boundary (|λ| = 1, or Re λ = 0) count: those are the ones that leave a Riccati equation without
/// a stabilizing solution.
pub fn unobservable_mode<N: SquareDim>(
    a: &OMatrix<f64, N, N>,
    w: &OMatrix<f64, N, N>,
    domain: Domain,
    on_boundary_only: bool,
) -> Option<Complex<f64>>
where
    DefaultAllocator: SquareAlloc<N>,
{
    unobservable_mode_with(a, w, domain, on_boundary_only, &Never).unwrap_or(None)
}

/// [`unobservable_mode`] that asks `cancel` before each eigenvalue's rank test.
pub fn unobservable_mode_with<N: SquareDim>(
    a: &OMatrix<f64, N, N>,
    w: &OMatrix<f64, N, N>,
    domain: Domain,
    on_boundary_only: bool,
    cancel: &dyn Cancel,
) -> Result<Option<Complex<f64>>, Cancelled>
where
    DefaultAllocator: SquareAlloc<N>,
{
    deficient_mode(&a.transpose(), w, domain, on_boundary_only, cancel)
}

/// Shared body of both PBH tests: `λ_min((A − λI)(A − λI)ᴴ + W)` at the unstable eigenvalues.
fn deficient_mode<N: SquareDim>(
    a: &OMatrix<f64, N, N>,
    w: &OMatrix<f64, N, N>,
    domain: Domain,
    on_boundary_only: bool,
    cancel: &dyn Cancel,
) -> Result<Option<Complex<f64>>, Cancelled>
where
    DefaultAllocator: SquareAlloc<N>,
{
    check(cancel)?;
    let Some(eigs) = eigenvalues::<N>(a) else {
        return Ok(None);
    };
    let scale = a.norm_squared() + w.amax() * (a.nrows() as f64) + f64::MIN_POSITIVE;
    let boundary_tol = 1e-9 * (1.0 + spectral_radius(&eigs));
    let (n, _) = a.shape_generic();
    for &lambda in eigs.iter() {
        let margin = domain.margin(lambda);
        let considered = if on_boundary_only {
            margin.abs() <= boundary_tol
        } else {
            margin >= -boundary_tol
        };
        if !considered {
            continue;
        }
        check(cancel)?;
        let shifted =
            a.map(Complex::from) - OMatrix::<Complex<f64>, N, N>::identity_generic(n, n) * lambda;
        let h = &shifted * shifted.adjoint() + w.map(Complex::from);
        let min = SymmetricEigen::try_new(h, f64::EPSILON, ITERATIONS_PER_DIM * a.nrows().max(1))
            .map(|e| e.eigenvalues.iter().copied().fold(f64::INFINITY, f64::min));
        if matches!(min, Some(v) if v <= PBH_TOLERANCE * scale) {
            return Ok(Some(lambda));
        }
    }
    Ok(None)
}
