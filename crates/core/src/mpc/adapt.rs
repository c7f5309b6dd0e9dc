//! Adaptive penalty: ADMM with a fixed `ρ` converges fast only when `ρ` suits the problem, and
//! no single scale suits every problem (a bound on a lightly weighted state wants a far softer
//! penalty than the inputs). As OSQP does, the penalty is rescaled by the square root of the
//! ratio of the normalized primal and dual residuals when they drift more than a factor
//! [`TRIGGER`] apart; each rescale costs one pass of the cached Riccati recursion, and
//! [`super::MpcSettings::rho_updates`] bounds their number per solve so the worst-case time
//! stays bounded. With `rho_updates = 0` the factorization built with the problem is used as is.

use super::admm::Residuals;

/// Iterations between two checks of the residual balance.
pub(crate) const INTERVAL: u32 = 10;
/// Rescale when the balance is off by more than this factor either way.
pub(crate) const TRIGGER: f64 = 5.0;
/// Largest rescale at once.
const MAX_STEP: f64 = 1e3;
/// The penalty stays within this factor of its initial value either way: on an infeasible
/// problem the residuals never balance, and unbounded rescales would overflow.
pub(crate) const MAX_DRIFT: f64 = 1e6;

/// The factor to multiply the penalties by, or `None` when they are balanced (or a residual is
/// zero, so the ratio says nothing).
/// `drift` is the product of the rescales so far; the factor keeps it within [`MAX_DRIFT`].
pub(crate) fn rescale(res: &Residuals, drift: f64) -> Option<f64> {
    let primal = res.primal / res.primal_scale.max(f64::MIN_POSITIVE);
    let dual = res.dual / res.dual_scale.max(f64::MIN_POSITIVE);
    if !(primal > 0.0 && dual > 0.0) {
        return None;
    }
    let factor = libm::sqrt(primal / dual)
        .clamp(1.0 / MAX_STEP, MAX_STEP)
        .clamp(1.0 / (MAX_DRIFT * drift), MAX_DRIFT / drift);
    if !factor.is_finite() || (1.0 / TRIGGER..=TRIGGER).contains(&factor) {
        None
    } else {
        Some(factor)
    }
}
