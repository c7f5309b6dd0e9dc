//! The continuous-time model whose zero-order hold is a sampled one: `(A, B)` from `(Ad, Bd)`.
//!
//! The ZOH of `(A, B)` over `dt` is the top rows of `exp([[A, B], [0, 0]] dt)`, so `(A, B)` is
//! the matrix logarithm of `[[Ad, Bd], [0, I]]` divided by `dt`. The logarithm is taken by
//! inverse scaling and squaring: square roots (Denman–Beavers, product form) until the matrix is
//! close to the identity, a series there, and the scale put back. A sampled model with an
//! eigenvalue on the closed negative real axis has no real logarithm; the round trip through
//! `zoh` at the end refuses anything that did not come back.

use nalgebra::DMatrix;

/// `(A, B)` of the continuous-time model.
pub(crate) type Pair = (DMatrix<f64>, DMatrix<f64>);

/// Square roots are taken until `‖M − I‖₁` is below this; the series then needs few terms.
const NEAR_IDENTITY: f64 = 0.2;
/// Most square roots (each halves the logarithm; 2⁻⁴⁰ is far below any model's resolution).
const MAX_ROOTS: usize = 40;
/// Most Denman–Beavers iterations per square root (it converges quadratically).
const MAX_ITERATIONS: usize = 60;
/// Terms of the series `log(I + X) = X − X²/2 + X³/3 − …` at `‖X‖ ≤ 0.2`: 0.2³⁰/30 ≈ 4e-23.
const SERIES_TERMS: usize = 30;
/// Largest relative difference between `zoh(A, B, dt)` and the sampled model that is accepted.
const ROUND_TRIP: f64 = 1e-6;

/// The `(A, B)` whose zero-order hold over `dt` is `(ad, bd)`.
pub(crate) fn from_sampled(ad: &DMatrix<f64>, bd: &DMatrix<f64>, dt: f64) -> Result<Pair, String> {
    let (n, m) = (ad.nrows(), bd.ncols());
    let mut block = DMatrix::identity(n + m, n + m);
    block.view_mut((0, 0), (n, n)).copy_from(ad);
    block.view_mut((0, n), (n, m)).copy_from(bd);
    let log = logm(&block)? / dt;
    let a = log.view((0, 0), (n, n)).into_owned();
    let b = log.view((0, n), (n, m)).into_owned();
    let (ad2, bd2) = upright_core::zoh(&a, &b, dt).map_err(|e| e.to_string())?;
    let scale = ad.amax().max(bd.amax()).max(1.0);
    let error = (&ad2 - ad).amax().max((&bd2 - bd).amax()) / scale;
    if error.is_nan() || error > ROUND_TRIP {
        return Err(format!(
            "the sampled model has no real continuous-time counterpart (the ZOH of the matrix \
             logarithm differs by {error:.1e}): use linearize(discrete=True)"
        ));
    }
    Ok((a, b))
}

/// The principal matrix logarithm of `m` (no eigenvalue on the closed negative real axis).
fn logm(m: &DMatrix<f64>) -> Result<DMatrix<f64>, String> {
    let n = m.nrows();
    let identity = DMatrix::<f64>::identity(n, n);
    let mut x = m.clone();
    let mut roots = 0;
    while (&x - &identity).lp_norm(1) > NEAR_IDENTITY {
        if roots == MAX_ROOTS {
            return Err(
                "the sampled model's matrix logarithm did not converge (an eigenvalue near \
                 zero or on the negative real axis): use linearize(discrete=True)"
                    .into(),
            );
        }
        x = sqrtm(&x)?;
        roots += 1;
    }
    let e = &x - &identity;
    let mut power = e.clone();
    let mut log = e.clone();
    for k in 2..=SERIES_TERMS {
        power = &power * &e;
        let sign = if k % 2 == 0 { -1.0 } else { 1.0 };
        log += &power * (sign / k as f64);
    }
    Ok(log * 2f64.powi(roots as i32))
}

/// The principal square root of `a` by the product form of the Denman–Beavers iteration.
fn sqrtm(a: &DMatrix<f64>) -> Result<DMatrix<f64>, String> {
    let n = a.nrows();
    let identity = DMatrix::<f64>::identity(n, n);
    let singular = || {
        "the sampled model is singular (an eigenvalue at zero): it has no continuous-time \
         counterpart, use linearize(discrete=True)"
            .to_string()
    };
    let (mut m, mut y) = (a.clone(), a.clone());
    for _ in 0..MAX_ITERATIONS {
        let inv = m.clone().try_inverse().ok_or_else(singular)?;
        y = &y * (&identity + &inv) * 0.5;
        m = (&identity + (&m + &inv) * 0.5) * 0.5;
        if !y.iter().all(|v| v.is_finite()) {
            return Err(singular());
        }
        if (&m - &identity).lp_norm(1) < 1e-13 * (n * n) as f64 {
            return Ok(y);
        }
    }
    Err(
        "the sampled model's square root did not converge (an eigenvalue on the negative real \
         axis): use linearize(discrete=True)"
            .into(),
    )
}
