//! Residual analysis: whiteness (ACF, Ljung-Box), independence from the input (CCF), and one
//! probe per effect, each a regressor the residual is correlated with under a 99 % bound.

use crate::kind::EffectKind;
use crate::stats::{chi_square_sf, correlation, kurtosis, mean, robust_scale};
use serde::{Deserialize, Serialize};

/// Two-sided 99 % quantile of the standard normal: the bound is ±2.58/√N, as MATLAB `resid`.
pub const Z99: f64 = 2.58;
/// Residuals beyond this many robust standard deviations count as outliers.
pub const OUTLIER_Z: f64 = 5.0;
/// Lags examined by the ACF, the CCF and the Ljung-Box test.
pub const MAX_LAG: usize = 20;

/// The signals a residual is probed with, all aligned sample by sample with it.
#[derive(Debug, Clone, Copy)]
pub struct ProbeContext<'a> {
    /// The input as it enters the model's first input coefficient (None for inverse models).
    pub input: Option<&'a [f64]>,
    /// The velocity the friction term uses.
    pub velocity: Option<&'a [f64]>,
    /// The measured output.
    pub output: &'a [f64],
}

/// One probe's verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    /// The effect the probe flags.
    pub kind: EffectKind,
    /// The probe's statistic: a correlation with the residual (for outliers the fraction of
    /// samples beyond 5 robust σ, for quantization the lag-1 ACF).
    pub statistic: f64,
    /// The probe parameter where the statistic peaks (grid value, lag, step or count).
    pub parameter: Option<f64>,
    /// Whether the statistic is outside the 99 % bound.
    pub significant: bool,
}

/// Whiteness and independence statistics of a residual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualSummary {
    /// Samples analysed.
    pub samples: usize,
    /// The 99 % bound 2.58/√N.
    pub bound: f64,
    /// Mean of the residual.
    pub mean: f64,
    /// Standard deviation of the residual.
    pub std: f64,
    /// Kurtosis (3 for Gaussian).
    pub kurtosis: f64,
    /// Autocorrelation at lags 0..=MAX_LAG.
    pub acf: Vec<f64>,
    /// Number of lags 1..=MAX_LAG outside the bound.
    pub acf_outside: usize,
    /// Ljung-Box Q over lags 1..=MAX_LAG.
    pub ljung_box_q: f64,
    /// Its p-value against chi-square(MAX_LAG).
    pub ljung_box_p: f64,
    /// Cross-correlation with the input at lags 0..=MAX_LAG (empty without an input).
    pub ccf: Vec<f64>,
    /// Lag of the largest |CCF|.
    pub ccf_peak_lag: usize,
    /// Value of the CCF at that lag.
    pub ccf_peak: f64,
    /// Cross-correlation of the residual with the input at negative lags, corr(e(t), u(t + k))
    /// for k = 1..=MAX_LAG: inputs later than any the model uses (empty without an input).
    pub ccf_negative: Vec<f64>,
    /// p-value of N Σ ccf_negative² against chi-square(MAX_LAG) (1 without an input).
    pub feedback_p: f64,
    /// The input responds to past residuals (feedback_p below 0.01): the data were taken in
    /// closed loop. Not a model error, but open-loop error measures are then optimistic.
    pub closed_loop: bool,
    /// Ljung-Box p-value above 0.01.
    pub white: bool,
    /// All CCF lags inside the bound (21 separate 99 % bounds: on a white, independent residual
    /// one lag or more falls outside in about one run in five; see `independence_p`).
    pub independent: bool,
    /// Portmanteau test of input independence: Q = N Σ r_k² over lags 0..=MAX_LAG of the
    /// cross-correlation of the residual with the input, both through the input's whitening
    /// filter (so the chi-square(MAX_LAG + 1) law holds for a slowly varying input).
    pub independence_q: f64,
    /// Its p-value (1 without an input).
    pub independence_p: f64,
    /// One probe per effect that applies.
    pub probes: Vec<Probe>,
}

/// Sample autocorrelation r_k = Σ (e_t - ē)(e_{t+k} - ē) / Σ (e_t - ē)², k = 0..=max_lag.
pub fn autocorrelation(e: &[f64], max_lag: usize) -> Vec<f64> {
    let m = mean(e);
    let denom: f64 = e.iter().map(|v| (v - m).powi(2)).sum();
    (0..=max_lag.min(e.len().saturating_sub(1)))
        .map(|k| {
            let num: f64 = e.iter().zip(&e[k..]).map(|(a, b)| (a - m) * (b - m)).sum();
            if denom > 0.0 {
                num / denom
            } else {
                0.0
            }
        })
        .collect()
}

/// Normalised cross-correlation of e(t) with u(t - k) for k = 0..=max_lag.
pub fn cross_correlation(e: &[f64], u: &[f64], max_lag: usize) -> Vec<f64> {
    let n = e.len().min(u.len());
    let (me, mu) = (mean(&e[..n]), mean(&u[..n]));
    let se: f64 = e[..n].iter().map(|v| (v - me).powi(2)).sum::<f64>().sqrt();
    let su: f64 = u[..n].iter().map(|v| (v - mu).powi(2)).sum::<f64>().sqrt();
    (0..=max_lag.min(n.saturating_sub(1)))
        .map(|k| {
            let num: f64 = e[k..n]
                .iter()
                .zip(&u[..n - k])
                .map(|(a, b)| (a - me) * (b - mu))
                .sum();
            if se > 0.0 && su > 0.0 {
                num / (se * su)
            } else {
                0.0
            }
        })
        .collect()
}

/// Order of the autoregressive model that whitens the input before the feedback test.
pub const WHITENING_ORDER: usize = 10;

/// The prediction-error filter [1, -a_1, .., -a_p] of the AR(p) model of `u`, from its
/// autocorrelation by the Levinson-Durbin recursion; [1] when `u` is constant or too short.
pub fn whitening_filter(u: &[f64], order: usize) -> Vec<f64> {
    let r = autocorrelation(u, order);
    let mut a = vec![1.0];
    let mut error = r.first().copied().unwrap_or(0.0);
    for k in 1..r.len() {
        if error <= 1e-12 {
            break;
        }
        let acc: f64 = (0..k).map(|j| a[j] * r[k - j]).sum();
        let reflection = -acc / error;
        let previous = a.clone();
        a.push(0.0);
        for j in 1..=k {
            a[j] = previous.get(j).copied().unwrap_or(0.0) + reflection * previous[k - j];
        }
        error *= 1.0 - reflection * reflection;
    }
    a
}

/// `x` filtered by the FIR taps `h`: y_t = Σ_j h_j x_{t-j}, dropping the first len(h) - 1
/// samples, whose history is unknown.
pub fn filter_fir(h: &[f64], x: &[f64]) -> Vec<f64> {
    let skip = h.len().saturating_sub(1);
    (skip..x.len())
        .map(|t| h.iter().enumerate().map(|(j, c)| c * x[t - j]).sum())
        .collect()
}

/// The portmanteau test of the negative-lag cross-correlation: Q = N Σ r_k² over the lags of
/// `ccf_negative`, and its chi-square p-value. Under no feedback and a white residual each r_k
/// is about N(0, 1/N), so a single test replaces 20 separate bounds (which would fire by chance
/// on one run in five).
pub fn feedback_test(ccf_negative: &[f64], n: usize) -> (f64, f64) {
    let q = n as f64 * ccf_negative.iter().map(|r| r * r).sum::<f64>();
    (q, chi_square_sf(q, ccf_negative.len().max(1)))
}

/// Ljung-Box Q = N(N+2) Σ r_k² / (N-k) over lags 1..=h, and its chi-square(h) p-value.
pub fn ljung_box(acf: &[f64], n: usize) -> (f64, f64) {
    let nf = n as f64;
    let h = acf.len().saturating_sub(1);
    let q = nf
        * (nf + 2.0)
        * acf
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, r)| r * r / (nf - k as f64))
            .sum::<f64>();
    (q, chi_square_sf(q, h.max(1)))
}

/// The regressor of the deadband probe: u inside the band, 0 outside.
pub fn deadband_probe(u: &[f64], width: f64) -> Vec<f64> {
    u.iter()
        .map(|v| if v.abs() < width { *v } else { 0.0 })
        .collect()
}

/// The regressor of the saturation probe: the part of u beyond ±limit.
pub fn saturation_probe(u: &[f64], limit: f64) -> Vec<f64> {
    u.iter().map(|v| v - v.clamp(-limit, limit)).collect()
}

/// The regressor of the backlash probe: the sign of the last nonzero change of u (its memory).
pub fn backlash_probe(u: &[f64]) -> Vec<f64> {
    let mut last = 0.0;
    let mut previous = u.first().copied().unwrap_or(0.0);
    u.iter()
        .map(|v| {
            let d = v - previous;
            previous = *v;
            if d != 0.0 {
                last = d.signum();
            }
            last
        })
        .collect()
}

/// The smallest nonzero |Δy| and the fraction of steps that are integer multiples of it.
pub fn quantization_step(y: &[f64]) -> Option<(f64, f64)> {
    let steps: Vec<f64> = y
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 0.0)
        .collect();
    let q = steps.iter().copied().fold(f64::INFINITY, f64::min);
    if !q.is_finite() {
        return None;
    }
    let on_grid = steps
        .iter()
        .filter(|d| {
            let m = *d / q;
            (m - m.round()).abs() < 1e-3 * m.max(1.0)
        })
        .count();
    Some((q, on_grid as f64 / steps.len() as f64))
}

/// Indices whose robust z-score |e - median| / (1.4826 MAD) exceeds [`OUTLIER_Z`].
pub fn outlier_indices(e: &[f64]) -> Vec<usize> {
    let scale = robust_scale(e);
    let Some(centre) = crate::data::median(e) else {
        return Vec::new();
    };
    if scale <= 0.0 {
        return Vec::new();
    }
    e.iter()
        .enumerate()
        .filter(|(_, v)| ((*v - centre) / scale).abs() > OUTLIER_Z)
        .map(|(i, _)| i)
        .collect()
}

/// Number of distinct outlier events among sorted residual indices: in a model that feeds
/// past outputs back, one bad sample also spoils the next `echo` residuals, so flagged indices
/// closer than that to the previous one belong to the same event.
pub fn distinct_events(indices: &[usize], echo: usize) -> usize {
    let mut last: Option<usize> = None;
    indices
        .iter()
        .filter(|&&i| {
            let fresh = last.is_none_or(|l| i > l + echo);
            last = Some(i);
            fresh
        })
        .count()
}

/// Number of spikes among the flagged (sorted) indices of a residual that went through the FIR
/// `filter` ([1, d_1, ..]): a spike s at sample i also shows as d_j s at i + j, so each flagged
/// sample has the echoes of the spikes before it subtracted, and is a spike of its own only if
/// what is left is still beyond [`OUTLIER_Z`] robust σ. Two spikes closer than the filter's
/// length stay two; a large spike's small echoes stay one event.
pub fn spike_events(e: &[f64], flagged: &[usize], filter: &[f64]) -> usize {
    let scale = robust_scale(e);
    let centre = crate::data::median(e).unwrap_or(0.0);
    let mut spikes: Vec<(usize, f64)> = Vec::new();
    for &j in flagged {
        let echo: f64 = spikes
            .iter()
            .rev()
            .take_while(|(i, _)| j - i < filter.len())
            .map(|(i, size)| filter[j - i] * size)
            .sum();
        let rest = e[j] - echo;
        if ((rest - centre) / scale).abs() > OUTLIER_Z {
            spikes.push((j, rest));
        }
    }
    spikes.len()
}

/// Quantiles of |u| at the given fractions, the probe grids for thresholds in input space.
pub fn abs_quantiles(u: &[f64], fractions: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut a: Vec<f64> = u.iter().map(|v| v.abs()).collect();
    a.sort_by(f64::total_cmp);
    let last = a.len().saturating_sub(1);
    fractions
        .filter_map(|f| {
            a.get(((f * last as f64).round() as usize).min(last))
                .copied()
        })
        .collect()
}

/// The largest |corr(e, probe(p))| over a grid of p.
fn best_over_grid(e: &[f64], grid: &[f64], probe: impl Fn(f64) -> Vec<f64>) -> (f64, f64) {
    grid.iter()
        .map(|&p| (correlation(e, &probe(p)), p))
        .fold((0.0, f64::NAN), |best, c| {
            if c.0.abs() > best.0.abs() {
                c
            } else {
                best
            }
        })
}

fn probe(kind: EffectKind, statistic: f64, parameter: Option<f64>, bound: f64) -> Probe {
    Probe {
        kind,
        statistic,
        parameter,
        significant: statistic.abs() > bound,
    }
}

/// Runs every applicable probe on residual `e`.
pub fn run_probes(e: &[f64], ctx: &ProbeContext<'_>) -> Vec<Probe> {
    let n = e.len();
    let bound = Z99 / (n as f64).sqrt();
    let mut out = Vec::new();
    if let Some(u) = ctx.input {
        let grid = abs_quantiles(u, (1..=12).map(|i| 0.05 * i as f64));
        let (c, p) = best_over_grid(e, &grid, |d| deadband_probe(u, d));
        out.push(probe(EffectKind::Deadband, c, Some(p), bound));
        let grid = abs_quantiles(u, (8..=19).map(|i| 0.05 * i as f64));
        let (c, p) = best_over_grid(e, &grid, |s| saturation_probe(u, s));
        out.push(probe(EffectKind::Saturation, c, Some(p), bound));
        let ccf = cross_correlation(e, u, MAX_LAG);
        let (lag, c) = peak(&ccf, 1);
        out.push(probe(EffectKind::InputDelay, c, Some(lag as f64), bound));
        let c = correlation(e, &backlash_probe(u));
        out.push(probe(EffectKind::Backlash, c, None, bound));
    }
    if let Some(v) = ctx.velocity {
        let sign: Vec<f64> = v.iter().map(|x| crate::arx::signum0(*x)).collect();
        out.push(probe(
            EffectKind::CoulombFriction,
            correlation(e, &sign),
            None,
            bound,
        ));
    }
    let rms = (e.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let offset = if rms > 0.0 { mean(e) / rms } else { 0.0 };
    out.push(probe(
        EffectKind::OutputOffset,
        offset,
        Some(mean(e)),
        bound,
    ));
    if let Some((q, grid_fraction)) = quantization_step(ctx.output) {
        let acf1 = autocorrelation(e, 1).get(1).copied().unwrap_or(0.0);
        let on_grid = grid_fraction > 0.99;
        out.push(Probe {
            kind: EffectKind::Quantization,
            statistic: acf1,
            parameter: Some(q),
            significant: on_grid && acf1 < -bound,
        });
    }
    let outliers = outlier_indices(e).len();
    out.push(Probe {
        kind: EffectKind::Outliers,
        statistic: outliers as f64 / n as f64,
        parameter: Some(outliers as f64),
        significant: outliers > 0,
    });
    out
}

/// (lag, value) of the largest |x| from index `from` on.
fn peak(x: &[f64], from: usize) -> (usize, f64) {
    x.iter()
        .enumerate()
        .skip(from)
        .fold((from, 0.0), |best, (k, v)| {
            if v.abs() > best.1.abs() {
                (k, *v)
            } else {
                best
            }
        })
}

/// Whiteness, independence and the probes of residual `e`.
pub fn summarize(e: &[f64], ctx: &ProbeContext<'_>) -> ResidualSummary {
    let n = e.len();
    let bound = Z99 / (n as f64).sqrt();
    let acf = autocorrelation(e, MAX_LAG);
    let (ljung_box_q, ljung_box_p) = ljung_box(&acf, n);
    let ccf = ctx
        .input
        .map(|u| cross_correlation(e, u, MAX_LAG))
        .unwrap_or_default();
    let (ccf_peak_lag, ccf_peak) = peak(&ccf, 0);
    // corr(e(t), u(t + k)) is the CCF with the roles swapped; its lag 0 is the one above.
    // Both series go through the input's whitening filter first: the chi-square law of the
    // test needs one of them white, and a slowly varying input (steps) would otherwise smear
    // any positive-lag model error onto the negative lags.
    let ccf_negative: Vec<f64> = ctx
        .input
        .map(|u| {
            let whiten = whitening_filter(u, WHITENING_ORDER);
            cross_correlation(&filter_fir(&whiten, u), &filter_fir(&whiten, e), MAX_LAG)
                .into_iter()
                .skip(1)
                .collect()
        })
        .unwrap_or_default();
    let (independence_q, independence_p) = ctx
        .input
        .map(|u| {
            let whiten = whitening_filter(u, WHITENING_ORDER);
            let r = cross_correlation(&filter_fir(&whiten, e), &filter_fir(&whiten, u), MAX_LAG);
            let q = n as f64 * r.iter().map(|v| v * v).sum::<f64>();
            (q, chi_square_sf(q, r.len().max(1)))
        })
        .unwrap_or((0.0, 1.0));
    let feedback_p = if ccf_negative.is_empty() {
        1.0
    } else {
        feedback_test(&ccf_negative, n).1
    };
    let m = mean(e);
    ResidualSummary {
        samples: n,
        bound,
        mean: m,
        std: (e.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64).sqrt(),
        kurtosis: kurtosis(e),
        acf_outside: acf.iter().skip(1).filter(|r| r.abs() > bound).count(),
        ljung_box_q,
        ljung_box_p,
        white: ljung_box_p > 0.01,
        independent: ccf.iter().all(|r| r.abs() <= bound),
        independence_q,
        independence_p,
        ccf_peak_lag,
        ccf_peak,
        acf,
        ccf,
        closed_loop: feedback_p < 0.01,
        feedback_p,
        ccf_negative,
        probes: run_probes(e, ctx),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acf_of_alternating_sequence_is_minus_one() {
        let e: Vec<f64> = (0..100)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let r = autocorrelation(&e, 2);
        assert!((r[0] - 1.0).abs() < 1e-12 && (r[1] + 0.99).abs() < 1e-9);
    }

    #[test]
    fn ccf_finds_a_shift() {
        let u: Vec<f64> = (0..500).map(|k| ((k * 7919) % 101) as f64).collect();
        let mut e = vec![0.0; 500];
        e[3..].copy_from_slice(&u[..497]);
        let c = cross_correlation(&e, &u, 6);
        assert_eq!(peak(&c, 0).0, 3);
        assert!(c[3] > 0.95);
    }

    #[test]
    fn feedback_shows_at_negative_lags_only() {
        // u(t) = 0.8 e(t - 2) + its own white part: the input answers the residual.
        let mut s = 0x2545f4914f6cdd1d_u64;
        let mut white = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let e: Vec<f64> = (0..3000).map(|_| white()).collect();
        let u: Vec<f64> = (0..3000_usize)
            .map(|k| 0.8 * k.checked_sub(2).map_or(0.0, |i| e[i]) + white())
            .collect();
        let ctx = ProbeContext {
            input: Some(&u),
            velocity: None,
            output: &e,
        };
        let summary = summarize(&e, &ctx);
        assert!(summary.closed_loop && summary.feedback_p < 1e-6);
        assert!(
            summary.ccf_negative[1] > 0.5,
            "{:?}",
            &summary.ccf_negative[..3]
        );
        let open: Vec<f64> = (0..3000).map(|_| white()).collect();
        let ctx = ProbeContext {
            input: Some(&open),
            ..ctx
        };
        assert!(!summarize(&e, &ctx).closed_loop);
    }

    #[test]
    fn ljung_box_of_white_sequence_is_not_significant() {
        let mut s = 0x2545f4914f6cdd1d_u64;
        let e: Vec<f64> = (0..2000)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let (_, p) = ljung_box(&autocorrelation(&e, MAX_LAG), e.len());
        assert!(p > 0.01, "p = {p}");
        let smooth: Vec<f64> = e.windows(5).map(|w| w.iter().sum()).collect();
        let (_, p) = ljung_box(&autocorrelation(&smooth, MAX_LAG), smooth.len());
        assert!(p < 1e-6, "p = {p}");
    }

    #[test]
    fn probes_shapes() {
        assert_eq!(deadband_probe(&[0.1, -0.5, 2.0], 1.0), vec![0.1, -0.5, 0.0]);
        assert_eq!(
            saturation_probe(&[0.5, 3.0, -4.0], 2.0),
            vec![0.0, 1.0, -2.0]
        );
        assert_eq!(
            backlash_probe(&[0.0, 1.0, 1.0, 0.5, 0.5]),
            vec![0.0, 1.0, 1.0, -1.0, -1.0]
        );
        let (q, frac) = quantization_step(&[0.0, 0.25, 0.75, 0.5, 1.5]).unwrap();
        assert!((q - 0.25).abs() < 1e-12 && (frac - 1.0).abs() < 1e-12);
        let mut e = vec![0.1, -0.1, 0.2, -0.2, 0.05, 0.0, -0.05, 0.15];
        e.push(10.0);
        assert_eq!(outlier_indices(&e), vec![8]);
        assert_eq!(distinct_events(&[3, 4, 9, 20, 21, 22], 1), 3);
        assert_eq!(distinct_events(&[3, 4, 9], 0), 3);
        // A spike of 100 at 10 through [1, -0.8, 0.06]: echoes -80 and 6 are one event; a
        // second spike two samples later is an event of its own.
        let mut e: Vec<f64> = (0..40).map(|k| ((k * 7 % 5) as f64 - 2.0) * 0.5).collect();
        e[10] += 100.0;
        e[11] -= 80.0;
        e[12] += 6.0 + 50.0;
        let flagged = outlier_indices(&e);
        assert_eq!(flagged, vec![10, 11, 12]);
        assert_eq!(spike_events(&e, &flagged, &[1.0, -0.8, 0.06]), 2);
        assert_eq!(spike_events(&e, &flagged[..2], &[1.0, -0.8, 0.06]), 1);
    }
}
