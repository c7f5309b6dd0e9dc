//! The tracer: add the candidate effect that explains the validation residual best, if the
//! improvement is significant, and repeat until nothing significant is left.
//!
//! Criterion: the BIC of the held-out innovation, n ln(SSE/n) + k ln n, with k the number of
//! parameters (model coefficients, searched nonlinear parameters, one dummy per outlier). The
//! innovation is the free-run error of the deterministic part (least squares or instrumental
//! variables, whichever whitens better on the estimation data) whitened by an AR noise model
//! identified on the estimation data (`predictor.rs` says why: the one-step ARX residual is
//! white only under equation error). An effect is accepted when it lowers the BIC by more
//! than [`BIC_MARGIN`]. Scoring held-out data penalises a term that only fits the estimation
//! noise; the ln n penalty, unlike AIC's 2, keeps false detections rare as n grows. A margin
//! of 10 is "very strong" evidence on the Kass-Raftery scale (a likelihood ratio above
//! e⁵ ≈ 150). Outliers are a candidate only when the large residuals are isolated spikes
//! (`tails.rs`), not heavy-tailed noise or friction switching. When the current residual is
//! heavy-tailed, Huber's loss at [`HUBER_CLIP`] robust σ replaces every sum of squares: in the
//! parameter search, in the choice among the estimators and in the BIC. A candidate must also
//! keep its parameter within physical bounds (`plausibility.rs`), not lose free-run fit (an
//! input-side effect must gain [`MIN_INPUT_FIT_GAIN`] points of it, and a saturation, deadband
//! or backlash must change [`MIN_ACTING_SHARE`] of the validation input), and leave a model
//! whose free-run fit is positive. Output saturation is read from the data before the first
//! round.

use crate::effects::{applies, propose, Candidate};
use crate::error::SysidError;
use crate::kind::EffectKind;
use crate::residual::{quantization_step, run_probes, Probe};
use crate::structure::{evaluate, Evaluation, Prepared, Structure};
use crate::tails::TailVerdict;

/// Minimum BIC decrease for an effect to be accepted.
pub const BIC_MARGIN: f64 = 10.0;
/// Most a candidate may lower the free-run validation fit (percentage points) and still be
/// accepted: the one-step criterion alone can reward a model that predicts one step well but
/// simulates badly (an unstable pole, say), and the simulation is what control relies on.
pub const MAX_FIT_LOSS: f64 = 1.0;
/// Under heavy-tailed noise, the robust σ at which Huber's loss turns from square to linear.
pub const HUBER_CLIP: f64 = 2.5;
/// How much lower the input curve's BIC must be than the best significant named kind's for the
/// curve to go first. On the injected battery an expanding curve u + c u³ beats the deadband
/// that stands in for it by 69 to 325, and on every data set with a named kind injected the
/// curve scores worse than that kind: a lead of three margins lies well between.
pub const CURVE_LEAD: f64 = 3.0 * BIC_MARGIN;
/// Least gain of free-run validation fit (percentage points) for an input-side effect.
pub const MIN_INPUT_FIT_GAIN: f64 = 0.2;
/// Least share of the validation samples a saturation, deadband or backlash must change.
pub const MIN_ACTING_SHARE: f64 = 0.01;
/// Least free-run validation fit (percent) of a model an effect may be attached to.
pub const MIN_FIT_PERCENT: f64 = 0.0;
/// Quantization is reported when its variance q²/12 is at least this share of the residual's.
const QUANTIZATION_SHARE: f64 = 0.01;
/// Share of output steps that must be whole multiples of the smallest one.
const QUANTIZATION_GRID: f64 = 0.99;

/// The score of one candidate in one round.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateScore {
    /// Effect tried.
    pub kind: EffectKind,
    /// Its searched parameter (NaN for linear terms).
    pub parameter: f64,
    /// BIC(candidate) - BIC(current): negative is better.
    pub delta_bic: f64,
    /// Free-run validation fit percent with the effect.
    pub fit_percent: f64,
}

/// One accepted effect.
#[derive(Debug, Clone)]
pub struct TraceStep {
    /// The effect.
    pub kind: EffectKind,
    /// Its searched parameter (NaN for linear terms).
    pub parameter: f64,
    /// The winning BIC decrease.
    pub delta_bic: f64,
    /// The probe for this effect on the residual before it was added.
    pub probe: Option<Probe>,
    /// All candidates of the round, best first.
    pub round: Vec<CandidateScore>,
    /// The model before the effect.
    pub before: Evaluation,
    /// The model with the effect.
    pub after: Evaluation,
}

/// Quantization found on the output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuantizationFinding {
    /// Smallest output step.
    pub step: f64,
    /// Share of output steps that are whole multiples of it.
    pub grid_fraction: f64,
    /// q²/12 over the final residual variance.
    pub variance_share: f64,
    /// Lag-1 autocorrelation of the final residual.
    pub acf1: f64,
}

/// The declared model, the accepted effects in order, and the final model.
#[derive(Debug, Clone)]
pub struct Trace {
    /// The declared model fitted as is.
    pub declared: Evaluation,
    /// Accepted effects, in order of acceptance (most important first).
    pub steps: Vec<TraceStep>,
    /// The final model.
    pub last: Evaluation,
    /// Quantization of the output, when it is a visible part of the residual.
    pub quantization: Option<QuantizationFinding>,
    /// The candidates of the last round, none of which was significant.
    pub rejected: Vec<CandidateScore>,
    /// The tails of the final structure's residual, fitted with outliers flagged to
    /// convergence (so spikes cannot pull the model that judges them).
    pub noise: TailVerdict,
    /// Candidates left out because their parameter is unphysical (`plausibility.rs`).
    pub implausible: Vec<Implausible>,
}

/// A candidate whose parameter is outside physical bounds: never a finding.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Implausible {
    /// The effect tried.
    pub kind: EffectKind,
    /// Its searched parameter (NaN for linear terms).
    pub parameter: f64,
    /// Which bound it broke.
    pub reason: String,
}

/// Which effects the tracer may try, and how many it may accept.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceOptions {
    /// Effects to try (default: all).
    pub candidates: Vec<EffectKind>,
    /// Most effects to accept.
    pub max_effects: usize,
}

impl Default for TraceOptions {
    fn default() -> Self {
        Self {
            candidates: EffectKind::ALL.to_vec(),
            max_effects: 4,
        }
    }
}

/// Runs the trace. `progress` receives a fraction in [0, 1] and a short stage name.
pub fn trace(
    prepared: &Prepared,
    options: &TraceOptions,
    progress: &mut dyn FnMut(f64, &str),
) -> Result<Trace, SysidError> {
    trace_with(prepared, options, progress, &|| false)
}

/// [`trace`] that asks `cancel` between model fits and returns [`SysidError::Cancelled`] once it
/// says stop.
pub fn trace_with(
    prepared: &Prepared,
    options: &TraceOptions,
    progress: &mut dyn FnMut(f64, &str),
    cancel: &dyn Fn() -> bool,
) -> Result<Trace, SysidError> {
    let stop = || {
        if cancel() {
            Err(SysidError::Cancelled)
        } else {
            Ok(())
        }
    };
    progress(0.0, "fitting the declared model");
    let declared = evaluate(prepared, &Structure::default_for(prepared))?;
    let mut current = declared.clone();
    let mut steps = Vec::new();
    let mut rejected = Vec::new();
    let mut implausible = Vec::new();
    let mut robust: Option<(Structure, TailVerdict)> = None;
    let rounds = options.max_effects.max(1);
    if let Some(step) = rails_step(prepared, options, &current, cancel) {
        current = step.after.clone();
        steps.push(step);
    }
    for round in steps.len()..options.max_effects {
        let kinds: Vec<EffectKind> = options
            .candidates
            .iter()
            .copied()
            .filter(|k| applies(*k, prepared, &current.structure))
            .collect();
        let mut scored: Vec<(CandidateScore, Evaluation)> = Vec::new();
        for (i, kind) in kinds.iter().enumerate() {
            stop()?;
            let fraction = (round as f64 + i as f64 / kinds.len().max(1) as f64) / rounds as f64;
            progress(fraction, kind.name());
            let scored_candidate = score(
                prepared,
                &current,
                *kind,
                cancel,
                &mut implausible,
                &mut robust,
            );
            // A search cut short by `cancel` scores nothing; it must not pass for a result.
            stop()?;
            if let Some(scored_candidate) = scored_candidate {
                scored.push(scored_candidate);
            }
        }
        scored.sort_by(|a, b| a.0.delta_bic.total_cmp(&b.0.delta_bic));
        // The input curve is for a shape no named kind explains: any significant named kind
        // goes first, even when the curve's extra terms fit a little better, but not when the
        // curve fits far better ([`CURVE_LEAD`]): then the named kind explains only part of
        // the shape.
        let named = |c: &CandidateScore| c.kind != EffectKind::InputCurve;
        if let Some(i) = scored
            .iter()
            .position(|(c, _)| named(c) && c.delta_bic < -BIC_MARGIN)
        {
            let leads = scored.first().is_some_and(|(c, _)| {
                !named(c) && c.delta_bic < scored[i].0.delta_bic - CURVE_LEAD
            });
            if !leads {
                let chosen = scored.remove(i);
                scored.insert(0, chosen);
            }
        }
        let round_scores: Vec<CandidateScore> = scored.iter().map(|s| s.0.clone()).collect();
        let Some((best, after)) = scored.into_iter().next() else {
            break;
        };
        if best.delta_bic >= -BIC_MARGIN {
            rejected = round_scores;
            break;
        }
        let probe = run_probes(&current.val_residual, &current.probe_context())
            .into_iter()
            .find(|p| p.kind == best.kind);
        steps.push(TraceStep {
            kind: best.kind,
            parameter: best.parameter,
            delta_bic: best.delta_bic,
            probe,
            round: round_scores,
            before: current.clone(),
            after: after.clone(),
        });
        current = after;
    }
    let noise = if current.structure.outliers {
        current.tails.clone()
    } else {
        let structure = Structure {
            outliers: true,
            ..current.structure
        };
        match robust {
            Some((s, tails)) if s == structure => tails,
            _ => evaluate(prepared, &structure)
                .map(|e| e.tails)
                .unwrap_or_else(|_| current.tails.clone()),
        }
    };
    progress(1.0, "done");
    let quantization = quantization_finding(&current);
    Ok(Trace {
        declared,
        steps,
        last: current,
        quantization,
        rejected,
        noise,
        implausible,
    })
}

/// Output saturation is read from the data, not from a criterion: a continuous measurement
/// never puts many samples at exactly its extreme, a clipped one does (`rails.rs`). Its rails
/// go into the structure before the first round, so that no other effect stands in for them
/// (the outliers at the rail's edges, an offset for the level where the output sticks).
fn rails_step(
    prepared: &Prepared,
    options: &TraceOptions,
    declared: &Evaluation,
    cancel: &dyn Fn() -> bool,
) -> Option<TraceStep> {
    let kind = EffectKind::OutputSaturation;
    if options.max_effects == 0
        || !options.candidates.contains(&kind)
        || !applies(kind, prepared, &declared.structure)
    {
        return None;
    }
    let candidate = propose(kind, prepared, &declared.structure, false, cancel)?;
    let after = evaluate(prepared, &candidate.structure).ok()?;
    let delta_bic = after.bic() - declared.bic();
    Some(TraceStep {
        kind,
        parameter: candidate.parameter,
        delta_bic,
        probe: None,
        round: vec![CandidateScore {
            kind,
            parameter: candidate.parameter,
            delta_bic,
            fit_percent: after.fit_percent,
        }],
        before: declared.clone(),
        after,
    })
}

/// Proposes, fits and scores one candidate; None when it cannot be fitted.
fn score(
    prepared: &Prepared,
    current: &Evaluation,
    kind: EffectKind,
    cancel: &dyn Fn() -> bool,
    implausible: &mut Vec<Implausible>,
    robust: &mut Option<(Structure, TailVerdict)>,
) -> Option<(CandidateScore, Evaluation)> {
    let heavy = current.tails.distribution == "heavy_tailed";
    let Candidate {
        structure,
        parameter,
        ..
    } = propose(kind, prepared, &current.structure, heavy, cancel)?;
    if cancel() {
        return None;
    }
    let after = evaluate(prepared, &structure).ok()?;
    if kind == EffectKind::Outliers {
        // The final report's noise verdict needs this very fit when no effect follows.
        *robust = Some((structure, after.tails.clone()));
    }
    let clip = HUBER_CLIP * crate::stats::robust_scale(&current.val_residual);
    let delta_bic = if heavy && clip > 0.0 {
        after.bic_huber(clip) - current.bic_huber(clip)
    } else {
        after.bic() - current.bic()
    };

    if let Some(reason) = crate::plausibility::violation(kind, parameter, &after, prepared) {
        implausible.push(Implausible {
            kind,
            parameter,
            reason,
        });
        return None;
    }
    // A model that simulates no better than the output's mean (free-run fit at or below 0 %)
    // does not describe the data: an effect attached to it would be no finding.
    let simulates = after.fit_percent >= current.fit_percent - MAX_FIT_LOSS
        && (after.fit_percent > MIN_FIT_PERCENT || matches!(prepared, Prepared::Idim { .. }));
    // An input-side effect changes what drives the model: if it is there, the simulation
    // shows it. One whose free-run fit gains less than this has only reshaped the noise model.
    let input_side = matches!(
        kind,
        EffectKind::Deadband
            | EffectKind::Saturation
            | EffectKind::InputDelay
            | EffectKind::Backlash
            | EffectKind::InputCurve
    );
    let simulates = simulates
        && (!input_side
            || matches!(prepared, Prepared::Idim { .. })
            || after.fit_percent >= current.fit_percent + MIN_INPUT_FIT_GAIN)
        && acts_on_validation(prepared, &current.structure, &structure);
    // Dummies for samples beyond 5 σ always win the BIC; they are an effect only when those
    // samples are isolated gross errors, not the tail of the noise or friction switching.
    if kind == EffectKind::Outliers && !after.tails.isolated_spikes() {
        return None;
    }
    let score = CandidateScore {
        kind,
        parameter,
        delta_bic,
        fit_percent: after.fit_percent,
    };
    (delta_bic.is_finite() && simulates).then_some((score, after))
}

/// Whether the candidate's input effect changes at least [`MIN_ACTING_SHARE`] of the validation
/// input: held-out data can confirm only an effect that acts there. A saturation limit no
/// validation sample reaches still changes the linear coefficients fitted on the estimation
/// data (it takes the largest inputs out of the gain), and where the validation fit is
/// sensitive to the gain that alone can pass for a finding.
fn acts_on_validation(prepared: &Prepared, current: &Structure, candidate: &Structure) -> bool {
    let Prepared::Arx {
        est,
        val,
        contiguous,
        ..
    } = prepared
    else {
        return true;
    };
    if candidate.saturation == current.saturation
        && candidate.deadband == current.deadband
        && candidate.backlash == current.backlash
    {
        return true;
    }
    // On a split record the play operator carries its state across the split.
    let skip = if *contiguous { est.u.len() } else { 0 };
    let record: Vec<f64> = if *contiguous {
        est.u.iter().chain(&val.u).copied().collect()
    } else {
        val.u.clone()
    };
    let before = current.transform_input(&record);
    let after = candidate.transform_input(&record);
    let scale = record.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let changed = before[skip..]
        .iter()
        .zip(&after[skip..])
        .filter(|(a, b)| (*a - *b).abs() > 1e-9 * scale)
        .count();
    changed as f64 >= MIN_ACTING_SHARE * val.u.len() as f64
}

fn quantization_finding(last: &Evaluation) -> Option<QuantizationFinding> {
    let (step, grid_fraction) = quantization_step(&last.val_measured)?;
    let e = &last.val_residual;
    let mean = crate::stats::mean(e);
    let variance = e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / e.len() as f64;
    let variance_share = step * step / 12.0 / variance;
    let acf1 = crate::residual::autocorrelation(e, 1)
        .get(1)
        .copied()
        .unwrap_or(0.0);
    (grid_fraction >= QUANTIZATION_GRID && variance_share >= QUANTIZATION_SHARE).then_some(
        QuantizationFinding {
            step,
            grid_fraction,
            variance_share,
            acf1,
        },
    )
}
