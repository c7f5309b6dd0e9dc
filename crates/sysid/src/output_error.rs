//! The output-error fit: the model parameters that minimise the free-run (simulation) error
//! Σ (y - x(θ))², by Levenberg-Marquardt from a starting model (the IV estimate).
//!
//! This is the prediction-error estimate when the noise is white and on the output, and the
//! instrumental-variable estimate it starts from is consistent but noisy at low SNR (a third
//! order plant at 12 dB: the IV fit stays far from the plant and an extra delay then fits
//! better). The sensitivity of the simulated output to θ is the simulated regressor filtered by
//! 1/A(q): ∂x[k]/∂θ = φ_x[k] + Σ aᵢ ∂x[k-i]/∂θ.

use crate::arx::{fill_row, ArxModel};
use nalgebra::{DMatrix, DVector};

/// Most Levenberg-Marquardt steps.
const STEPS: usize = 12;
/// A simulation whose output exceeds the measured range by this factor has diverged.
const DIVERGED: f64 = 1e3;

/// The output-error estimate from `start` (same layout), or None when no step improves on it.
/// Samples flagged in `excluded` do not count in the error.
pub fn refine(start: &ArxModel, u: &[f64], y: &[f64], excluded: &[bool]) -> Option<ArxModel> {
    let orders = start.orders;
    let terms = start.terms();
    let first = orders.first_index(terms);
    let p = orders.parameter_count(terms);
    let n = u.len().min(y.len());
    let range = y.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    let kept = |k: usize| !excluded.get(k).copied().unwrap_or(false);
    let cost_of = |m: &ArxModel| -> Option<(f64, Vec<f64>)> {
        let x = m.simulate(u, y);
        if x.iter()
            .any(|v| !v.is_finite() || v.abs() > DIVERGED * range)
        {
            return None;
        }
        let c = (first..n)
            .filter(|&k| kept(k))
            .map(|k| (y[k] - x[k]).powi(2))
            .sum();
        Some((c, x))
    };
    let (mut cost, mut x) = cost_of(start)?;
    let mut model = start.clone();
    let mut lambda = 1e-3;
    let mut improved = false;
    for _ in 0..STEPS {
        // Sensitivities through 1/A, row k at sens[k p..(k + 1) p]: one flat buffer, as the
        // loop runs once per sample per step.
        let mut sens = vec![0.0; n * p];
        let mut phi = vec![0.0; p];
        let mut jtj_sums = vec![0.0; p * p];
        let mut jtr_sums = vec![0.0; p];
        for k in first..n {
            fill_row(orders, terms, u, &x, k, &mut phi);
            for j in 0..p {
                let mut s = phi[j];
                for (i, a) in model.a.iter().enumerate() {
                    if let Some(t) = k.checked_sub(i + 1) {
                        s += a * sens[t * p + j];
                    }
                }
                sens[k * p + j] = s;
            }
            if kept(k) {
                let r = y[k] - x[k];
                let row = &sens[k * p..(k + 1) * p];
                for i in 0..p {
                    jtr_sums[i] += row[i] * r;
                    for j in 0..p {
                        jtj_sums[i * p + j] += row[i] * row[j];
                    }
                }
            }
        }
        let jtj = DMatrix::<f64>::from_row_slice(p, p, &jtj_sums);
        let jtr = DVector::<f64>::from_vec(jtr_sums);
        if jtj.iter().any(|v| !v.is_finite()) {
            break;
        }
        let theta = model.parameters();
        let mut stepped = false;
        for _ in 0..8 {
            let mut damped = jtj.clone();
            for i in 0..p {
                damped[(i, i)] += lambda * jtj[(i, i)].max(1e-300);
            }
            let Some(delta) = damped.cholesky().map(|c| c.solve(&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let next: Vec<f64> = theta.iter().zip(delta.iter()).map(|(t, d)| t + d).collect();
            let candidate = ArxModel::from_parameters(orders, terms, &next);
            match cost_of(&candidate) {
                Some((c, xc)) if c < cost => {
                    let converged = cost - c < 1e-9 * cost;
                    (cost, x, model) = (c, xc, candidate);
                    lambda = (lambda * 0.3).max(1e-9);
                    stepped = true;
                    improved = true;
                    if converged {
                        return Some(model);
                    }
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !stepped {
            break;
        }
    }
    improved.then_some(model)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arx::noisy_second_order;

    #[test]
    fn reaches_the_plant_from_a_biased_start() {
        let (u, y, ls) = noisy_second_order(0x9e37_79b9_7f4a_7c15, 4000, 0.1);
        let oe = refine(&ls, &u, &y, &[]).unwrap();
        assert!(
            (oe.dc_gain() - 1.0).abs() < 0.05,
            "OE gain {}",
            oe.dc_gain()
        );
        assert!((oe.a[0] - 1.8).abs() < 0.03, "{:?}", oe.a);
    }
}
