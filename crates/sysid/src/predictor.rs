//! The prediction error that scores a candidate: y = G(q) u + v with v = e / D(q), a
//! Box-Jenkins model whose noise part is autoregressive. The innovation is
//! ε = D(q) (y - G(q) u): the free-run (simulation) error of the deterministic part, whitened
//! by an AR model identified on the estimation data.
//!
//! Why: the one-step ARX residual is white only when the noise enters the difference equation
//! (equation error). With noise on the measured output it is coloured and the ARX estimate is
//! biased, so a BIC on it rewards any term that soaks up the bias (an input delay of one
//! sample on a correctly declared second-order plant, in every seed). The free-run error is
//! white under white output noise and coloured (e / A) under equation error; the AR model
//! whitens both, and coloured output noise too. ARX itself is the special case G = B/A,
//! D = A, so nothing is lost where ARX was right.

use crate::arx::ArxModel;
use crate::rails::Rails;
use crate::residual::{filter_fir, whitening_filter};

/// The order of the AR noise model for a declared ARX model: the declared na (D = A recovers
/// the ARX innovation), plus two for coloured output noise.
pub fn noise_order(na: usize) -> usize {
    na.max(1) + 2
}

/// A deterministic model with its noise filter, scored on the estimation data.
#[derive(Debug, Clone)]
pub struct Whitened {
    /// The deterministic part.
    pub model: ArxModel,
    /// The prediction-error filter [1, d_1, .., d_p].
    pub filter: Vec<f64>,
    /// Innovation on the estimation data (from sample start + p on), spikes included.
    pub innovation: Vec<f64>,
    /// Its sum of squares, flagged samples left out.
    pub cost: f64,
    /// The innovation that cost is the sum of squares of (flagged samples bridged).
    pub scored: Vec<f64>,
}

impl Whitened {
    /// Identifies D on the free-run error of `model` from sample `start` on. Samples flagged as
    /// outliers are bridged by straight lines between their neighbours, so spikes do not shape
    /// the noise model (a zero in a slowly varying error would, as much as the spike).
    pub fn fit(
        model: ArxModel,
        u: &[f64],
        y: &[f64],
        start: usize,
        flagged: &[bool],
        order: usize,
        rails: Option<Rails>,
    ) -> Option<Self> {
        let w = free_run_error(&model, u, y, start, rails);
        if w.iter().any(|v| !v.is_finite()) || w.len() <= 2 * order {
            return None;
        }
        let masked = bridge(&w, |i| flagged.get(i + start).copied().unwrap_or(false));
        let mut filter = whitening_filter(&masked, order);
        filter.resize(order + 1, 0.0);
        let scored = filter_fir(&filter, &masked);
        let cost = scored.iter().map(|e| e * e).sum();
        let innovation = filter_fir(&filter, &w);
        Some(Self {
            model,
            filter,
            innovation,
            cost,
            scored,
        })
    }
}

/// `w` with the samples `masked(i)` replaced by the straight line between the nearest kept
/// neighbours (held flat at the ends).
fn bridge(w: &[f64], masked: impl Fn(usize) -> bool) -> Vec<f64> {
    let kept: Vec<usize> = (0..w.len()).filter(|&i| !masked(i)).collect();
    if kept.is_empty() {
        return vec![0.0; w.len()];
    }
    let mut out = w.to_vec();
    let mut next = 0;
    for (i, v) in out.iter_mut().enumerate() {
        if !masked(i) {
            continue;
        }
        while next < kept.len() && kept[next] < i {
            next += 1;
        }
        let after = kept.get(next).copied();
        let before = next.checked_sub(1).map(|j| kept[j]);
        *v = match (before, after) {
            (Some(b), Some(a)) => w[b] + (w[a] - w[b]) * (i - b) as f64 / (a - b) as f64,
            (Some(b), None) => w[b],
            (None, Some(a)) => w[a],
            (None, None) => 0.0,
        };
    }
    out
}

/// y - simulated output (clipped at the output's rails), from sample `start` on.
pub fn free_run_error(
    model: &ArxModel,
    u: &[f64],
    y: &[f64],
    start: usize,
    rails: Option<Rails>,
) -> Vec<f64> {
    let sim = model.simulate(u, y);
    y.iter()
        .zip(&sim)
        .skip(start)
        .map(|(a, b)| a - rails.map_or(*b, |r| r.clip(*b)))
        .collect()
}
