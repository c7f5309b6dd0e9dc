//! Instrumental-variable refinement of an ARX fit, consistent when the noise is on the measured
//! output rather than in the difference equation.
//!
//! Under output-error noise the past measured outputs in the ARX regressor carry the noise of
//! the target, so least squares is biased (the poles shrink towards zero) and any extra term
//! that soaks up the bias looks significant. The instruments here are the regressors built from
//! the model's own free-run simulation: correlated with the true regressors through the input,
//! uncorrelated with noise independent of the input. θ = (Σ ζ φᵀ)⁻¹ Σ ζ y, with ζ the simulated
//! regressor, repeated a few times with the refined model's simulation.

use crate::arx::{fill_row, ArxModel};
use nalgebra::{DMatrix, DVector};

/// Refinement passes: the second pass already uses instruments from a nearly unbiased model.
const PASSES: usize = 3;
/// A simulation whose output exceeds the measured range by this factor has diverged.
const DIVERGED: f64 = 1e3;

/// The IV estimate started from `model` (a least-squares fit on the same data), or None when a
/// simulation diverges or the instrument matrix is singular. Rows whose output or past outputs
/// are flagged in `excluded` are left out, as in the least-squares fit.
pub fn refine(model: &ArxModel, u: &[f64], y: &[f64], excluded: &[bool]) -> Option<ArxModel> {
    let orders = model.orders;
    let terms = model.terms();
    let n = u.len().min(y.len());
    let start = orders.first_index(terms);
    let p = orders.parameter_count(terms);
    let range = y.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    let is_excluded = |k: usize| {
        (0..=orders.na).any(|i| {
            k.checked_sub(i)
                .and_then(|j| excluded.get(j))
                .copied()
                .unwrap_or(false)
        })
    };
    let mut current = model.clone();
    for _ in 0..PASSES {
        let x = current.simulate(u, y);
        if x.iter()
            .any(|v| !v.is_finite() || v.abs() > DIVERGED * range)
        {
            return None;
        }
        // Plain arrays in the loop: it runs once per sample per pass.
        let mut sums = vec![0.0; p * p];
        let mut rhs = vec![0.0; p];
        let (mut phi, mut zeta) = (vec![0.0; p], vec![0.0; p]);
        for k in (start..n).filter(|&k| !is_excluded(k)) {
            fill_row(orders, terms, u, y, k, &mut phi);
            fill_row(orders, terms, u, &x, k, &mut zeta);
            for (i, zi) in zeta.iter().enumerate() {
                rhs[i] += zi * y[k];
                for (j, pj) in phi.iter().enumerate() {
                    sums[i * p + j] += zi * pj;
                }
            }
        }
        let mut m = DMatrix::<f64>::from_row_slice(p, p, &sums);
        let v = DVector::<f64>::from_vec(rhs);
        // Column scaling keeps the solve independent of units.
        let scales: Vec<f64> = (0..p)
            .map(|j| m.column(j).norm().max(f64::MIN_POSITIVE))
            .collect();
        for (j, s) in scales.iter().enumerate() {
            m.column_mut(j).scale_mut(1.0 / s);
        }
        let theta = m.full_piv_lu().solve(&v)?;
        let theta: Vec<f64> = theta.iter().zip(&scales).map(|(t, s)| t / s).collect();
        if theta.iter().any(|t| !t.is_finite()) {
            return None;
        }
        current = ArxModel::from_parameters(orders, terms, &theta);
    }
    let x = current.simulate(u, y);
    x.iter()
        .all(|v| v.is_finite() && v.abs() <= DIVERGED * range)
        .then_some(current)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arx::noisy_second_order;

    #[test]
    fn output_noise_biases_least_squares_but_not_the_instruments() {
        let (u, y, ls) = noisy_second_order(0x2545_f491_4f6c_dd1d, 6000, 0.05);
        let iv = refine(&ls, &u, &y, &[]).unwrap();
        let gain = |m: &ArxModel| m.dc_gain();
        assert!((gain(&ls) - 1.0).abs() > 0.1, "LS gain {}", gain(&ls));
        assert!((gain(&iv) - 1.0).abs() < 0.05, "IV gain {}", gain(&iv));
        assert!(
            (iv.a[0] - 1.8).abs() < 0.02 && (iv.a[1] + 0.82).abs() < 0.02,
            "{:?}",
            iv.a
        );
    }
}
