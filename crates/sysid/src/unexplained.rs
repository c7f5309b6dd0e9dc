//! What the final model leaves unexplained: when its residual is still not white or still
//! depends on the input, the report says so, with the test statistics and the signals the
//! residual correlates with, instead of naming the closest catalogue effect.

use crate::residual::{autocorrelation, ResidualSummary};
use crate::stats::correlation;
use crate::structure::Evaluation;
use serde::{Deserialize, Deserializer, Serialize};

/// The residual's correlation with one signal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Correlate {
    /// `abs_input`, `output`, `sign_output_rate` or `time`.
    #[serde(deserialize_with = "signal")]
    pub signal: crate::report::KnownName,
    /// Pearson correlation with the final model's free-run error.
    pub correlation: f64,
    /// Its 99.9 % bound, widened for the autocorrelation of both series.
    pub bound: f64,
    /// Outside the 99 % bound 2.58/√N.
    pub significant: bool,
}

/// [`Correlate::signal`] read back: one of the names it is written with.
fn signal<'de, D: Deserializer<'de>>(d: D) -> Result<&'static str, D::Error> {
    crate::report::known_name(d, &["abs_input", "output", "sign_output_rate", "time"])
}

/// The part of the data no accepted effect explains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unexplained {
    /// Ljung-Box Q of the final residual over lags 1..=20.
    pub ljung_box_q: f64,
    /// Its p-value (white above 0.01).
    pub ljung_box_p: f64,
    /// Whether the residual is white (Ljung-Box p above 0.001).
    pub white: bool,
    /// Whether the portmanteau test finds the innovation independent of the input.
    pub independent: bool,
    /// Its Q statistic and p-value.
    pub independence_q: f64,
    /// p-value of the independence test.
    pub independence_p: f64,
    /// Largest |cross-correlation| with the input, and its lag.
    pub ccf_peak: f64,
    /// Lag of that peak.
    pub ccf_peak_lag: usize,
    /// Kurtosis of the final residual.
    pub kurtosis: f64,
    /// The 99 % bound 2.58/√N on the innovation's ACF and CCF.
    pub bound: f64,
    /// Correlation of the free-run error with |u|, the simulated output y, the sign of its rate
    /// and time: a static even nonlinearity, an output-dependent effect (clipping, a
    /// square-root outflow), a direction-dependent one, a drift.
    pub correlates_with: Vec<Correlate>,
}

/// Level of each of the six tests (whiteness, independence, four correlations): together about
/// 0.6 % false alarms on a model that explains the data.
const SIGNIFICANCE: f64 = 0.001;
/// Two-sided 99.9 % quantile of the standard normal.
const Z999: f64 = 3.29;

/// Lags of the Bartlett sum that widens the bound for autocorrelated series.
const BARTLETT_LAGS: usize = 50;

/// corr(w, x) and its 99.9 % bound, 3.29 √((1 + 2 Σ ρ_w(k) ρ_x(k)) / N) (Bartlett): the
/// free-run error and the signals are slowly varying, so the white-noise bound 2.58/√N would
/// call chance correlation significant.
fn correlate(signal: &'static str, w: &[f64], x: &[f64]) -> Correlate {
    let n = w.len().min(x.len());
    let c = correlation(&w[..n], &x[..n]);
    let (rw, rx) = (
        autocorrelation(&w[..n], BARTLETT_LAGS),
        autocorrelation(&x[..n], BARTLETT_LAGS),
    );
    let sum: f64 = rw.iter().zip(&rx).skip(1).map(|(a, b)| a * b).sum();
    let bound = Z999 * ((1.0 + 2.0 * sum).max(1.0) / n as f64).sqrt();
    Correlate {
        signal,
        correlation: c,
        bound,
        significant: c.abs() > bound,
    }
}

/// The unexplained part of the final model: None when its innovation is white and independent
/// of the input and its free-run error follows none of |u|, y, sign(Δy) and time, or when that
/// error is only rounding (below [`crate::structure::ROUNDING`] of the output's RMS).
pub fn unexplained(last: &Evaluation, summary: &ResidualSummary) -> Option<Unexplained> {
    let y = &last.val_measured;
    let w: Vec<f64> = y
        .iter()
        .zip(&last.val_simulated)
        .map(|(a, b)| a - b)
        .collect();
    // The output and its rate as the model simulates them: the measured ones carry the very
    // noise that is in w, and would correlate with it on clean data.
    let sim = &last.val_simulated;
    let rate_sign: Vec<f64> = (0..sim.len())
        .map(|k| {
            k.checked_sub(1)
                .map_or(0.0, |p| crate::arx::signum0(sim[k] - sim[p]))
        })
        .collect();
    // An error at rounding level is no model error: its whiteness is that of the arithmetic.
    let power = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64;
    if power(&w) <= crate::structure::ROUNDING.powi(2) * power(y) {
        return None;
    }
    let time: Vec<f64> = (0..w.len()).map(|k| k as f64).collect();
    let mut correlates_with = Vec::new();
    if let Some(u) = &last.val_input {
        let abs: Vec<f64> = u.iter().map(|v| v.abs()).collect();
        correlates_with.push(correlate("abs_input", &w, &abs));
    }
    correlates_with.push(correlate("output", &w, sim));
    correlates_with.push(correlate("sign_output_rate", &w, &rate_sign));
    correlates_with.push(correlate("time", &w, &time));
    let follows = correlates_with.iter().any(|c| c.significant);
    let white = summary.ljung_box_p > SIGNIFICANCE;
    let independent = summary.independence_p > SIGNIFICANCE;
    if white && independent && !follows {
        return None;
    }
    Some(Unexplained {
        ljung_box_q: summary.ljung_box_q,
        ljung_box_p: summary.ljung_box_p,
        white: summary.ljung_box_p > SIGNIFICANCE,
        independent: summary.independence_p > SIGNIFICANCE,
        independence_q: summary.independence_q,
        independence_p: summary.independence_p,
        ccf_peak: summary.ccf_peak,
        ccf_peak_lag: summary.ccf_peak_lag,
        kurtosis: summary.kurtosis,
        bound: summary.bound,
        correlates_with,
    })
}
