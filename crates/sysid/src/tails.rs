//! What the large residuals of a robustly fitted model are: isolated gross errors (spikes), the
//! tail of a heavy-tailed noise distribution, or friction switching near zero velocity.
//!
//! All three put samples beyond [`OUTLIER_Z`] robust standard deviations, so the count beyond
//! the threshold cannot tell them apart (a Laplace noise puts 0.6 % of its samples there, a
//! Student-t(3) 1 %, as many as a data set with 1 % spikes). What differs is the shoulder and
//! where the large residuals sit:
//! - spikes on Gaussian noise leave a gap: the band 3.5-5 σ holds what a Gaussian puts there
//!   (0.046 % of the samples) and the spikes lie well beyond it;
//! - a heavy-tailed distribution is continuous: its shoulder holds 2 % of the samples
//!   (Laplace), 45 times the Gaussian share;
//! - friction switching puts the large residuals where the velocity is near zero, where the
//!   sign of a noisy measured velocity is wrong and a dry-friction term jumps.

use crate::residual::OUTLIER_Z;
use crate::stats::{kurtosis, robust_scale};
use serde::{Deserialize, Deserializer, Serialize};

/// Inner edge of the shoulder band, in robust standard deviations.
pub const SHOULDER_Z: f64 = 3.5;
/// Gaussian probability of 3.5 < |z| <= 5: 2 (Φ(-3.5) - Φ(-5)).
const GAUSSIAN_SHOULDER: f64 = 4.647e-4;
/// Share of the samples, by |velocity|, that count as "near zero velocity".
const LOW_VELOCITY_SHARE: f64 = 0.1;
/// Share of the large residuals at low velocity above which they are friction switching (five
/// times the share of the samples that are there).
const SWITCHING_SHARE: f64 = 0.5;
/// Samples beyond 5 σ that a smooth tail puts per sample in the shoulder (generous: Laplace
/// 0.28, Student-t(3) about 0.6 for a scale taken from the MAD).
const TAIL_PER_SHOULDER: f64 = 0.5;
/// Most flag-and-refit passes before the flagged set is taken as final.
pub const MAX_PASSES: usize = 10;

/// The verdict on a residual's tails.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TailVerdict {
    /// `gaussian` (a Gaussian core, any large residual isolated) or `heavy_tailed`.
    #[serde(deserialize_with = "distribution")]
    pub distribution: crate::report::KnownName,
    /// Kurtosis of the whole residual (3 for Gaussian, 6 for Laplace).
    pub kurtosis: f64,
    /// Samples analysed.
    pub samples: usize,
    /// Samples beyond 5 robust σ.
    pub beyond: usize,
    /// Samples between 3.5 and 5 robust σ.
    pub shoulder: usize,
    /// What a Gaussian puts in that band.
    pub shoulder_expected: f64,
    /// Samples beyond 5 σ where |velocity| is in its lowest 10 % (None without a velocity).
    pub at_low_velocity: Option<usize>,
    /// Most of the samples beyond 5 σ are at low velocity: friction switching, not spikes.
    pub friction_switching: bool,
}

/// [`TailVerdict::distribution`] read back: one of the two names it is written with.
fn distribution<'de, D: Deserializer<'de>>(d: D) -> Result<&'static str, D::Error> {
    crate::report::known_name(d, &["gaussian", "heavy_tailed"])
}

impl TailVerdict {
    /// Whether the samples beyond the threshold are isolated gross errors that an outlier
    /// model may remove: a Gaussian core, not concentrated near zero velocity, and more of
    /// them than a smooth tail continuing the shoulder would put there. That continuation is
    /// taken generously, at half the shoulder's count (a Laplace tail puts 0.28 of it beyond
    /// 5 σ, a Gaussian 0.001), so two 5.2 σ residuals of a slightly non-Gaussian innovation
    /// are not a finding.
    pub fn isolated_spikes(&self) -> bool {
        let tail = TAIL_PER_SHOULDER * self.shoulder as f64;
        self.distribution == "gaussian"
            && !self.friction_switching
            && self.beyond as f64 > tail + 2.0 * tail.sqrt() + 2.0
    }
}

/// Classifies residual `e` (of a model fitted without its flagged samples), with the velocity
/// aligned to it when the model has one. `echo` is how many samples after a large residual
/// carry its echo through the model's noise filter: those are left out of the shoulder, where
/// a 300 σ spike's 1 % echo would otherwise pass for a heavy tail.
pub fn classify(e: &[f64], velocity: Option<&[f64]>, echo: usize) -> TailVerdict {
    let n = e.len();
    let scale = robust_scale(e);
    let centre = crate::data::median(e).unwrap_or(0.0);
    let z: Vec<f64> = e
        .iter()
        .map(|v| {
            if scale > 0.0 {
                ((v - centre) / scale).abs()
            } else {
                0.0
            }
        })
        .collect();
    let beyond: Vec<usize> = (0..n).filter(|&i| z[i] > OUTLIER_Z).collect();
    let mut last_beyond: Option<usize> = None;
    let mut shoulder = 0;
    for (i, v) in z.iter().enumerate() {
        if *v > OUTLIER_Z {
            last_beyond = Some(i);
        } else if *v > SHOULDER_Z && last_beyond.is_none_or(|b| i > b + echo) {
            shoulder += 1;
        }
    }
    let expected = GAUSSIAN_SHOULDER * n as f64;
    // A Poisson count above its mean by 3 of its standard deviations, plus a few samples of
    // slack for the residual's own estimation error.
    let heavy = shoulder as f64 > expected + 3.0 * expected.sqrt() + 3.0;
    let at_low_velocity = velocity.map(|v| {
        let threshold = low_velocity_threshold(v);
        beyond
            .iter()
            .filter(|&&i| v.get(i).is_some_and(|x| x.abs() <= threshold))
            .count()
    });
    let friction_switching = at_low_velocity.is_some_and(|low| {
        beyond.len() >= 3 && low as f64 >= SWITCHING_SHARE * beyond.len() as f64
    });
    TailVerdict {
        distribution: if heavy { "heavy_tailed" } else { "gaussian" },
        kurtosis: kurtosis(e),
        samples: n,
        beyond: beyond.len(),
        shoulder,
        shoulder_expected: expected,
        at_low_velocity,
        friction_switching,
    }
}

/// The |velocity| below which [`LOW_VELOCITY_SHARE`] of the samples lie.
fn low_velocity_threshold(v: &[f64]) -> f64 {
    let mut a: Vec<f64> = v.iter().map(|x| x.abs()).collect();
    a.sort_by(f64::total_cmp);
    let at = ((a.len() as f64 * LOW_VELOCITY_SHARE) as usize).min(a.len().saturating_sub(1));
    a.get(at).copied().unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn normals(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut uniform = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let (a, b) = (uniform(), uniform());
                (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
            })
            .collect()
    }

    #[test]
    fn spikes_on_gaussian_noise_are_isolated() {
        let mut e = normals(5000, 0x9e37_79b9_7f4a_7c15);
        for k in (0..50).map(|i| 37 + 97 * i) {
            e[k] += 30.0;
        }
        let v = classify(&e, None, 0);
        assert_eq!(v.distribution, "gaussian", "{v:?}");
        assert_eq!(v.beyond, 50);
        assert!(v.isolated_spikes());
    }

    #[test]
    fn laplace_noise_is_heavy_tailed() {
        // Laplace from the difference of two exponentials.
        let u = normals(10_000, 0x2545_f491_4f6c_dd1d);
        let e: Vec<f64> = u
            .chunks(4)
            .map(|c| 0.5 * ((c[0] * c[0] + c[1] * c[1]) - (c[2] * c[2] + c[3] * c[3])))
            .collect();
        let v = classify(&e, None, 0);
        assert_eq!(v.distribution, "heavy_tailed", "{v:?}");
        assert!(v.kurtosis > 4.5 && !v.isolated_spikes(), "{v:?}");
    }

    #[test]
    fn large_residuals_at_zero_velocity_are_friction_switching() {
        let mut e = normals(4000, 0x1234_5678_9abc_def1);
        let velocity: Vec<f64> = (0..4000).map(|k| (k as f64 * 0.01).sin()).collect();
        for (k, x) in e.iter_mut().enumerate() {
            if velocity[k].abs() < 0.005 {
                *x += 20.0;
            }
        }
        let v = classify(&e, Some(&velocity), 0);
        assert!(v.friction_switching && !v.isolated_spikes(), "{v:?}");
    }
}
