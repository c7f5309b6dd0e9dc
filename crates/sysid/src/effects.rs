//! Candidate effects: for each kind, the structure with that effect's term added, its parameter
//! found by a grid search refined by golden section (separable least squares: for each value
//! of the nonlinear parameter the rest of the model is a linear LS problem).

use crate::kind::EffectKind;
use crate::rails::Rails;
use crate::residual::abs_quantiles;
use crate::structure::{estimation_loss, estimation_scale, Prepared, Structure};

/// Largest extra input delay searched, in samples.
pub const MAX_EXTRA_DELAY: usize = 20;
/// Golden-section iterations after the grid: shrinks the bracket (two grid steps) by
/// 0.618^25 (~6e-6), far below the noise on any identified parameter.
const GOLDEN_ITERATIONS: usize = 25;

/// A structure with one more effect, and the effect's searched parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The effect added.
    pub kind: EffectKind,
    /// The structure with the effect.
    pub structure: Structure,
    /// The searched parameter (NaN for effects whose term is purely linear).
    pub parameter: f64,
}

/// Least share of estimation samples moving each way for Coulomb friction to be identifiable:
/// when the velocity keeps one sign, sign(v) is a constant and friction is just an offset.
const MIN_REVERSAL_SHARE: f64 = 0.05;

/// Whether the velocity the friction term uses moves both ways often enough.
fn velocity_reverses(prepared: &Prepared) -> bool {
    let v: &[f64] = match prepared {
        Prepared::Arx { est, .. } => &est.y,
        Prepared::Idim { est, .. } => &est.velocity,
    };
    let share = |f: fn(&f64) -> bool| v.iter().filter(|x| f(x)).count() as f64 / v.len() as f64;
    share(|x| *x > 0.0) >= MIN_REVERSAL_SHARE && share(|x| *x < 0.0) >= MIN_REVERSAL_SHARE
}

/// Whether `kind` can be added to `current` for this kind of model.
pub fn applies(kind: EffectKind, prepared: &Prepared, current: &Structure) -> bool {
    let arx = matches!(prepared, Prepared::Arx { .. });
    match kind {
        EffectKind::Deadband => arx && current.deadband.is_none(),
        EffectKind::Saturation => arx && current.saturation.is_none(),
        EffectKind::InputDelay => arx && current.extra_delay == 0,
        EffectKind::Backlash => arx && current.backlash.is_none(),
        EffectKind::OutputOffset => arx && !current.offset,
        EffectKind::InputCurve => arx && !current.input_curve,
        EffectKind::OutputSaturation => {
            current.output_rails.is_none()
                && matches!(prepared, Prepared::Arx { est, .. } if Rails::find(&est.y).is_some())
        }
        EffectKind::CoulombFriction => !current.coulomb && velocity_reverses(prepared),
        EffectKind::AsymmetricFriction => !arx && current.coulomb && !current.asymmetric,
        EffectKind::Outliers => !current.outliers,
        // Quantization changes no term of the model: it is judged on the final residual.
        EffectKind::Quantization => false,
    }
}

/// The candidate for `kind`, its parameter searched on the estimation data. The search asks
/// `cancel` before every fit and stops early (with any answer) once it says stop. With
/// `robust` (the current model's residual is heavy-tailed) the search minimises Huber's loss
/// at [`crate::trace::HUBER_CLIP`] robust σ of the current model's one-step residual instead
/// of the sum of squares, for the reason the criterion does: a few huge residuals (a push, a
/// start-up transient the declared model cannot follow) would otherwise pick the parameter.
pub fn propose(
    kind: EffectKind,
    prepared: &Prepared,
    current: &Structure,
    robust: bool,
    cancel: &dyn Fn() -> bool,
) -> Option<Candidate> {
    let u = match prepared {
        Prepared::Arx { est, .. } => est.u.as_slice(),
        Prepared::Idim { .. } => &[],
    };
    let with = |f: &dyn Fn(&mut Structure)| {
        let mut s = *current;
        f(&mut s);
        s
    };
    // A cancelled search sees every cost as infinite: it ends at once, with no candidate.
    let block = search_block(prepared);
    let searched = block.as_ref().unwrap_or(prepared);
    let clip = robust
        .then(|| estimation_scale(searched, current))
        .flatten()
        .map(|scale| crate::trace::HUBER_CLIP * scale);
    let cost = |s: Structure| {
        if cancel() {
            f64::INFINITY
        } else {
            estimation_loss(searched, &s, clip)
        }
    };
    let linear = |structure: Structure| Candidate {
        kind,
        structure,
        parameter: f64::NAN,
    };
    match kind {
        EffectKind::Deadband => {
            let grid = abs_quantiles(u, (1..=35).map(|i| 0.02 * i as f64));
            let build = |d: f64| with(&|s| s.deadband = Some(d));
            search(&grid, |d| cost(build(d))).map(|d| Candidate {
                kind,
                structure: build(d),
                parameter: d,
            })
        }
        EffectKind::Saturation => {
            let grid = abs_quantiles(u, (2..=99).step_by(2).map(|i| 0.01 * i as f64));
            let build = |l: f64| with(&|s| s.saturation = Some(l));
            search(&grid, |l| cost(build(l))).map(|l| Candidate {
                kind,
                structure: build(l),
                parameter: l,
            })
        }
        EffectKind::Backlash => {
            let (lo, hi) = u
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            let span = (hi - lo).max(0.0);
            let grid: Vec<f64> = (1..=40).map(|i| span * 0.0125 * i as f64).collect();
            let build = |b: f64| with(&|s| s.backlash = Some(b));
            search(&grid, |b| cost(build(b))).map(|b| Candidate {
                kind,
                structure: build(b),
                parameter: b,
            })
        }
        EffectKind::InputDelay => {
            let max = MAX_EXTRA_DELAY.min(u.len() / 20).max(1);
            (1..=max)
                .map(|d| (d, cost(with(&|s| s.extra_delay = d))))
                .filter(|(_, c)| c.is_finite())
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(d, _)| Candidate {
                    kind,
                    structure: with(&|s| s.extra_delay = d),
                    parameter: d as f64,
                })
        }
        // Dry friction on an ARX velocity output comes with its constant part: levels that
        // differ by direction are a symmetric level plus an intercept, and without the
        // intercept the symmetric term alone can lose to the linear model.
        EffectKind::CoulombFriction => Some(linear(with(&|s| {
            s.coulomb = true;
            s.offset |= matches!(prepared, Prepared::Arx { .. });
        }))),
        EffectKind::AsymmetricFriction => Some(linear(with(&|s| s.asymmetric = true))),
        EffectKind::OutputOffset => Some(linear(with(&|s| s.offset = true))),
        EffectKind::Outliers => Some(linear(with(&|s| s.outliers = true))),
        EffectKind::InputCurve => Some(linear(with(&|s| s.input_curve = true))),
        EffectKind::OutputSaturation => {
            let Prepared::Arx { est, .. } = prepared else {
                return None;
            };
            let rails = Rails::find(&est.y)?;
            Some(Candidate {
                kind,
                structure: with(&|s| s.output_rails = Some(rails)),
                parameter: rails.high.or(rails.low).unwrap_or(f64::NAN),
            })
        }
        EffectKind::Quantization => None,
    }
}

/// Estimation samples the parameter searches use at most: each search point is a fit, and a
/// block this long pins a threshold or a delay far more finely than the noise allows; the
/// candidate found is then fitted and scored on all the data.
pub const SEARCH_SAMPLES: usize = 100_000;

/// The first [`SEARCH_SAMPLES`] estimation samples of a longer ARX data set (None otherwise).
fn search_block(prepared: &Prepared) -> Option<Prepared> {
    match prepared {
        Prepared::Arx {
            orders,
            est,
            contiguous,
            ..
        } if est.y.len() > SEARCH_SAMPLES => Some(Prepared::Arx {
            orders: *orders,
            est: crate::structure::IoData {
                u: est.u[..SEARCH_SAMPLES].to_vec(),
                y: est.y[..SEARCH_SAMPLES].to_vec(),
            },
            val: crate::structure::IoData {
                u: Vec::new(),
                y: Vec::new(),
            },
            contiguous: *contiguous,
        }),
        _ => None,
    }
}

/// Minimises `cost` over `grid` (ascending), then refines by golden section between the best
/// point's neighbours. None when every cost is infinite (every fit failed).
///
/// Repeated grid values are dropped first: the input's quantiles repeat where one held step
/// level spans several of them, and a bracket from the best point to its own copy is empty
/// (a saturation at 0.132 of a first-order plant was found at the grid point 0.095 below it,
/// the next distinct level being 0.232).
fn search(grid: &[f64], cost: impl Fn(f64) -> f64) -> Option<f64> {
    let mut grid = grid.to_vec();
    grid.dedup();
    let costs: Vec<f64> = grid.iter().map(|p| cost(*p)).collect();
    let (best, best_cost) = costs
        .iter()
        .enumerate()
        .filter(|(_, c)| c.is_finite())
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let lo = grid.get(best.wrapping_sub(1)).or(grid.get(best)).copied()?;
    let hi = grid.get(best + 1).or(grid.get(best)).copied()?;
    let refined = golden_section(lo, hi, &cost);
    Some(if cost(refined) < *best_cost {
        refined
    } else {
        grid.get(best).copied().unwrap_or(refined)
    })
}

/// Golden-section minimisation of a unimodal function on [lo, hi].
fn golden_section(mut lo: f64, mut hi: f64, f: &impl Fn(f64) -> f64) -> f64 {
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - ratio * (hi - lo);
    let mut x2 = lo + ratio * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..GOLDEN_ITERATIONS {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - ratio * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + ratio * (hi - lo);
            f2 = f(x2);
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_then_golden_finds_a_minimum_between_grid_points() {
        let grid: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let best = search(&grid, |x| (x - 3.3).powi(2)).unwrap();
        // 25 golden-section steps shrink the two-step bracket to about 1e-5.
        assert!((best - 3.3).abs() < 1e-4, "{best}");
        assert!(search(&grid, |_| f64::INFINITY).is_none());
    }
}
