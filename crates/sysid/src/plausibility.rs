//! Physical bounds on a candidate's parameter: a finding outside them is an artefact of the
//! fit (a term standing in for something else), never reported.
//!
//! - an output offset larger than the output's whole range;
//! - a deadband or backlash as wide as the input's span, a saturation limit at or beyond the
//!   largest input (it clips nothing);
//! - an input delay longer than the data's correlation time: the output's autocorrelation
//!   falls below 1/e by then, so a longer delay has nothing left in the data to be told from;
//! - a Coulomb level that is not positive (dry friction opposes the motion);
//! - an input curve whose slope changes sign over the input's span (an actuator's gain curve
//!   is monotonic).

use crate::kind::EffectKind;
use crate::residual::autocorrelation;
use crate::structure::{Evaluation, FittedModel, Prepared};

/// Why a candidate is implausible, or None when it is within bounds.
pub fn violation(
    kind: EffectKind,
    parameter: f64,
    after: &Evaluation,
    prepared: &Prepared,
) -> Option<String> {
    let Prepared::Arx { est, .. } = prepared else {
        return None;
    };
    let (lo, hi) = range(&est.u);
    let largest = lo.abs().max(hi.abs());
    match kind {
        EffectKind::OutputOffset => {
            let FittedModel::Arx(m) = &after.model else {
                return None;
            };
            let offset = m.output_offset()?;
            let (ylo, yhi) = range(&est.y);
            (offset.abs() > yhi - ylo).then(|| {
                format!(
                    "offset {offset} is larger than the output's range {}",
                    yhi - ylo
                )
            })
        }
        EffectKind::Deadband | EffectKind::Backlash => (parameter >= hi - lo).then(|| {
            format!(
                "width {parameter} is as wide as the input's span {}",
                hi - lo
            )
        }),
        EffectKind::Saturation => (parameter >= largest)
            .then(|| format!("limit {parameter} is beyond the largest input {largest}")),
        EffectKind::CoulombFriction => {
            let FittedModel::Arx(m) = &after.model else {
                return None;
            };
            let level = m.coulomb?;
            (level <= 0.0).then(|| {
                format!("Coulomb level {level} does not oppose the motion (it must be positive)")
            })
        }
        EffectKind::InputCurve => {
            let FittedModel::Arx(m) = &after.model else {
                return None;
            };
            let (quadratic, cubic) = m.input_curve()?;
            // A gain curve keeps the sign of its slope over the input's span: f'(u) > 0.
            let slope = |u: f64| 1.0 + 2.0 * quadratic * u + 3.0 * cubic * u * u;
            let falls = (0..=50)
                .map(|i| lo + (hi - lo) * i as f64 / 50.0)
                .find(|u| slope(*u) <= 0.0);
            falls.map(|u| {
                format!(
                    "the curve u + {quadratic:.3}u² + {cubic:.3}u³ is not monotonic over the \
                     input's span (its slope changes sign at u = {u:.3})"
                )
            })
        }
        EffectKind::InputDelay => {
            let tau = correlation_time(&est.y);
            (parameter > tau as f64).then(|| {
                format!("delay {parameter} is longer than the output's correlation time {tau}")
            })
        }
        _ => None,
    }
}

/// (min, max) of a series.
fn range(x: &[f64]) -> (f64, f64) {
    x.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        })
}

/// Longest lag examined for the correlation time.
const MAX_CORRELATION_LAG: usize = 200;

/// The first lag at which the autocorrelation of `y` falls below 1/e (the longest lag examined
/// when it never does).
pub fn correlation_time(y: &[f64]) -> usize {
    let acf = autocorrelation(y, MAX_CORRELATION_LAG.min(y.len().saturating_sub(1)));
    acf.iter()
        .position(|r| *r < (-1.0f64).exp())
        .unwrap_or(acf.len().saturating_sub(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correlation_time_of_a_first_order_response() {
        // AR(1) with pole 0.9: ACF 0.9^k, below 1/e from k = 10 on.
        let mut s = 0x2545_f491_4f6c_dd1d_u64;
        let mut x = 0.0;
        let y: Vec<f64> = (0..20_000)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                x = 0.9 * x + ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
                x
            })
            .collect();
        let tau = correlation_time(&y);
        assert!((9..=11).contains(&tau), "{tau}");
    }
}
