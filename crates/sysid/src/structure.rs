//! A model structure (the declared model plus the effects accepted so far), fitted on
//! estimation data and scored on validation data.

use crate::arx::{ArxModel, ArxOrders, ArxTerms};
use crate::error::SysidError;
use crate::inverse_model::{FrictionTerm, IdimModel, IdimSignals};
use crate::metrics::{fit_percent, rmse};
use crate::predictor::{noise_order, Whitened};
use crate::rails::Rails;
use crate::residual::{distinct_events, outlier_indices, spike_events, ProbeContext};
use crate::tails::{classify, TailVerdict};
use crate::terms;

/// Input and output of an input-output data segment.
#[derive(Debug, Clone, PartialEq)]
pub struct IoData {
    /// Input (command).
    pub u: Vec<f64>,
    /// Output (measurement).
    pub y: Vec<f64>,
}

/// Estimation and validation data, prepared for the declared model's kind.
#[derive(Debug, Clone)]
pub enum Prepared {
    /// Input-output data for an ARX model.
    Arx {
        /// Declared orders.
        orders: ArxOrders,
        /// Estimation segment.
        est: IoData,
        /// Validation segment.
        val: IoData,
        /// Whether validation continues the estimation segment in time (a split of one
        /// record), so input effects with memory (backlash) carry their state across.
        contiguous: bool,
    },
    /// Filtered and decimated signals for the inverse model.
    Idim {
        /// Estimation segment (boxed: far larger than the ARX variant).
        est: Box<IdimSignals>,
        /// Validation segment.
        val: Box<IdimSignals>,
    },
}

/// The declared model's structure with the effects accepted so far.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Structure {
    /// Input samples of delay beyond the declared nk.
    pub extra_delay: usize,
    /// Input saturation limit.
    pub saturation: Option<f64>,
    /// Input deadband width.
    pub deadband: Option<f64>,
    /// Backlash (play) width on the input.
    pub backlash: Option<f64>,
    /// Coulomb friction term.
    pub coulomb: bool,
    /// Separate viscous coefficients for each sign of the velocity (inverse model only).
    pub asymmetric: bool,
    /// Output offset (intercept); always on for the inverse model.
    pub offset: bool,
    /// Outlier rejection by robust z-score.
    pub outliers: bool,
    /// Rails at which the measured output is clipped (ARX only).
    pub output_rails: Option<Rails>,
    /// A static input curve (u² and u³ terms, Hammerstein), for a shape no named kind has.
    pub input_curve: bool,
}

impl Structure {
    /// The declared structure: the inverse model always carries its offset.
    pub fn default_for(prepared: &Prepared) -> Self {
        Structure {
            offset: matches!(prepared, Prepared::Idim { .. }),
            ..Structure::default()
        }
    }

    /// Number of nonlinear parameters searched outside the LS (each costs one in the BIC).
    fn searched_parameters(&self) -> usize {
        usize::from(self.extra_delay > 0)
            + usize::from(self.saturation.is_some())
            + usize::from(self.deadband.is_some())
            + usize::from(self.backlash.is_some())
            + self.output_rails.map_or(0, |r| r.count())
    }

    /// Which estimation samples sit at a rail of the output (all false without rails).
    fn at_rails(&self, y: &[f64]) -> Vec<bool> {
        y.iter()
            .map(|v| self.output_rails.is_some_and(|r| r.at_rail(*v)))
            .collect()
    }

    /// The input after the structure's input effects, in the order a command meets them:
    /// saturation in the driver, then its deadband, then play in the drivetrain.
    pub fn transform_input(&self, u: &[f64]) -> Vec<f64> {
        let mut v = u.to_vec();
        if let Some(s) = self.saturation {
            v = terms::saturation(&v, s);
        }
        if let Some(d) = self.deadband {
            v = terms::deadband(&v, d);
        }
        if let Some(b) = self.backlash {
            v = terms::backlash(&v, b);
        }
        v
    }
}

/// A fitted model of either kind.
#[derive(Debug, Clone, PartialEq)]
pub enum FittedModel {
    /// ARX on the transformed input.
    Arx(ArxModel),
    /// Inverse dynamic model.
    Idim(IdimModel),
}

/// A structure fitted on estimation data and run on validation data.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// The structure that was fitted.
    pub structure: Structure,
    /// The fitted model.
    pub model: FittedModel,
    /// Parameters counted by the information criterion (LS, searched, outlier dummies).
    pub parameters: usize,
    /// Sum of squared innovations on the estimation data.
    pub est_sse: f64,
    /// Validation samples scored.
    pub val_samples: usize,
    /// Innovation (whitened free-run error; for the inverse model the static residual) on
    /// validation data.
    pub val_residual: Vec<f64>,
    /// Validation samples flagged as outliers (scored as dummies, out of the SSE).
    pub val_outliers: Vec<usize>,
    /// Distinct outlier events: estimation ones left out of the fit plus validation ones.
    pub outlier_events: usize,
    /// Measured validation output, aligned with the residual.
    pub val_measured: Vec<f64>,
    /// Free-run simulated validation output, aligned with the residual.
    pub val_simulated: Vec<f64>,
    /// Input aligned with the residual (as it enters the first input coefficient).
    pub val_input: Option<Vec<f64>>,
    /// Velocity aligned with the residual.
    pub val_velocity: Vec<f64>,
    /// Free-run fit percent on validation data.
    pub fit_percent: f64,
    /// Free-run RMSE on validation data.
    pub rmse: f64,
    /// The tails of the estimation residual: spikes, heavy-tailed noise or friction switching.
    pub tails: TailVerdict,
    /// How the deterministic part was estimated: `least_squares`, `instrumental_variable` or
    /// `output_error`.
    pub estimator: &'static str,
    /// The prediction-error filter of the noise model, [1, d_1, ..] ([1] for inverse models,
    /// whose residual is static).
    pub noise_filter: Vec<f64>,
}

impl Evaluation {
    /// [`Evaluation::bic`] with the squares replaced by Huber's loss at `clip` (e² within
    /// ±clip, 2·clip·|e| - clip² beyond): under heavy-tailed noise the sum of squares is ruled
    /// by a few huge samples, and a term that happens to shrink them would pass for an effect.
    /// The loss keeps growing beyond the clip, so a candidate whose innovation is larger
    /// everywhere still scores worse (a loss held flat there would call every model equal once
    /// most samples are beyond the clip).
    pub fn bic_huber(&self, clip: f64) -> f64 {
        let kept: f64 = self
            .val_residual
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.val_outliers.contains(i))
            .map(|(_, e)| huber(*e, clip))
            .sum();
        let n = self.val_samples as f64;
        n * (kept.max(self.rounding_floor()) / n).ln() + self.parameters as f64 * n.ln()
    }

    /// BIC of the validation innovation: n ln(SSE/n) + k ln n, outliers scored as dummies (the
    /// noise model's order is the same for every structure, so it is left out of k).
    pub fn bic(&self) -> f64 {
        let kept: f64 = self
            .val_residual
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.val_outliers.contains(i))
            .map(|(_, e)| e * e)
            .sum();
        let n = self.val_samples as f64;
        n * (kept.max(self.rounding_floor()) / n).ln() + self.parameters as f64 * n.ln()
    }

    /// The smallest sum of squares the BIC tells apart: errors below [`ROUNDING`] of the
    /// output's RMS are rounding, not a fit. A model that reproduces noise-free data exactly
    /// leaves an innovation of 1e-19, and a term that turns it into an exact 0 (an output
    /// offset of 0.0) would otherwise win by ΔBIC -90,000.
    fn rounding_floor(&self) -> f64 {
        let n = self.val_measured.len().max(1) as f64;
        let power = self.val_measured.iter().map(|v| v * v).sum::<f64>() / n;
        (self.val_samples as f64 * ROUNDING * ROUNDING * power).max(f64::MIN_POSITIVE)
    }

    /// The signals the residual probes need.
    pub fn probe_context(&self) -> ProbeContext<'_> {
        ProbeContext {
            input: self.val_input.as_deref(),
            velocity: Some(&self.val_velocity),
            output: &self.val_measured,
        }
    }
}

/// Relative size of an error that is floating-point rounding, not model error (well above the
/// 2e-16 of one operation, as errors pass through a simulation and a noise filter).
pub const ROUNDING: f64 = 1e-9;

/// Huber's loss at `clip`: e² within ±clip, linear (2·clip·|e| - clip²) beyond.
pub fn huber(e: f64, clip: f64) -> f64 {
    let a = e.abs();
    if a <= clip {
        a * a
    } else {
        clip * (2.0 * a - clip)
    }
}

/// Fits `structure` on the estimation data and scores it on the validation data.
pub fn evaluate(prepared: &Prepared, structure: &Structure) -> Result<Evaluation, SysidError> {
    match prepared {
        Prepared::Arx {
            orders,
            est,
            val,
            contiguous,
        } => evaluate_arx(*orders, est, val, *contiguous, structure),
        Prepared::Idim { est, val } => evaluate_idim(est, val, structure),
    }
}

/// Only the estimation cost (one-step SSE), for parameter searches.
pub fn estimation_cost(prepared: &Prepared, structure: &Structure) -> f64 {
    estimation_loss(prepared, structure, None)
}

/// The estimation cost with the squares replaced by Huber's loss at `clip` when it is given
/// (for the inverse model, and without a clip, the one-step SSE).
pub fn estimation_loss(prepared: &Prepared, structure: &Structure, clip: Option<f64>) -> f64 {
    let cost = match prepared {
        Prepared::Arx { orders, est, .. } => fit_arx(*orders, est, structure).map(|f| match clip {
            Some(c) => f.kept_residual().map(|e| huber(e, c)).sum(),
            None => f.cost,
        }),
        Prepared::Idim { est, .. } => fit_idim(est, structure).map(|f| f.1),
    };
    cost.unwrap_or(f64::INFINITY)
}

/// The robust scale of the one-step estimation residual of `structure` (ARX only): what a
/// Huber clip for a parameter search is measured in.
pub fn estimation_scale(prepared: &Prepared, structure: &Structure) -> Option<f64> {
    let Prepared::Arx { orders, est, .. } = prepared else {
        return None;
    };
    let fit = fit_arx(*orders, est, structure).ok()?;
    let kept: Vec<f64> = fit.kept_residual().collect();
    Some(crate::stats::robust_scale(&kept)).filter(|s| *s > 0.0)
}

fn arx_layout(orders: ArxOrders, s: &Structure) -> (ArxOrders, ArxTerms) {
    (
        ArxOrders {
            nk: orders.nk + s.extra_delay,
            ..orders
        },
        ArxTerms {
            intercept: s.offset,
            coulomb: s.coulomb,
            curve: s.input_curve,
        },
    )
}

/// Flag, refit and repeat until the flagged set stops changing (at most
/// [`crate::tails::MAX_PASSES`] passes): the flags of a fit the outliers pulled away from the
/// plant mark samples the clean model predicts well (after input steps, say), so only the final
/// model's residual decides. `fit` fits with the excluded samples (those of `base`, one per
/// sample, plus the flagged ones) and returns the residual of every row (rows start at sample
/// `start`). Returns the model, its residual and the flagged residual indices.
pub(crate) fn fit_without_outliers<M>(
    base: &[bool],
    start: usize,
    mut fit: impl FnMut(&[bool]) -> Result<(M, Vec<f64>), SysidError>,
) -> Result<(M, Vec<f64>, Vec<usize>), SysidError> {
    let mut excluded = base.to_vec();
    let (mut model, mut residual) = fit(&excluded)?;
    let mut flagged: Vec<usize> = Vec::new();
    for _ in 0..crate::tails::MAX_PASSES {
        let now = outlier_indices(&residual);
        if now == flagged {
            break;
        }
        flagged = now;
        excluded.copy_from_slice(base);
        for &i in &flagged {
            if let Some(x) = excluded.get_mut(i + start) {
                *x = true;
            }
        }
        (model, residual) = fit(&excluded)?;
    }
    Ok((model, residual, flagged))
}

/// The one-step residual of `m` on rows `start..` of the estimation data.
fn arx_residual(m: &ArxModel, u: &[f64], y: &[f64], start: usize) -> Vec<f64> {
    let p = m.predict(u, y);
    y[start..]
        .iter()
        .zip(&p[start..])
        .map(|(a, b)| a - b)
        .collect()
}

/// An ARX fit on estimation data (with outlier rejection: flagged to convergence).
struct ArxFit {
    model: ArxModel,
    /// One-step SSE over the rows kept.
    cost: f64,
    /// Distinct outlier events.
    events: usize,
    /// Flagged residual indices.
    flagged: Vec<usize>,
    /// One-step residual of every row from the first full one.
    residual: Vec<f64>,
    /// Rows out of the cost (flagged, at a rail, or with such a sample in their history).
    excluded: Vec<bool>,
}

impl ArxFit {
    /// The one-step residual of the rows in the cost.
    fn kept_residual(&self) -> impl Iterator<Item = f64> + '_ {
        self.residual
            .iter()
            .zip(&self.excluded)
            .filter(|(_, x)| !**x)
            .map(|(e, _)| *e)
    }
}

fn fit_arx(orders: ArxOrders, est: &IoData, s: &Structure) -> Result<ArxFit, SysidError> {
    let (orders, terms) = arx_layout(orders, s);
    let u = s.transform_input(&est.u);
    let start = orders.first_index(terms).min(est.y.len());
    let fit = |excluded: &[bool]| {
        let m = ArxModel::fit(orders, terms, &u, &est.y, excluded)?;
        let r = arx_residual(&m, &u, &est.y, start);
        Ok((m, r))
    };
    // Samples at a rail of the output say only "at least this much": out of every fit.
    let rails = s.at_rails(&est.y);
    let (model, residual, flagged) = if s.outliers {
        fit_without_outliers(&rails, start, fit)?
    } else {
        let (m, r) = fit(&rails)?;
        (m, r, Vec::new())
    };
    // Rows whose output or past outputs were flagged or at a rail are out of the fit and of
    // the cost.
    let mut excluded = vec![false; residual.len()];
    let bad = flagged.iter().copied().chain(
        (0..rails.len())
            .filter(|&k| rails[k] && k >= start)
            .map(|k| k - start),
    );
    for i in bad {
        for lag in 0..=orders.na {
            if let Some(x) = excluded.get_mut(i + lag) {
                *x = true;
            }
        }
    }
    let cost = residual
        .iter()
        .zip(&excluded)
        .filter(|(_, x)| !**x)
        .map(|(e, _)| e * e)
        .sum();
    Ok(ArxFit {
        model,
        cost,
        events: distinct_events(&flagged, orders.na),
        flagged,
        residual,
        excluded,
    })
}

fn evaluate_arx(
    orders: ArxOrders,
    est: &IoData,
    val: &IoData,
    contiguous: bool,
    s: &Structure,
) -> Result<Evaluation, SysidError> {
    // Estimation outliers are left out of the fit; only validation ones are scored as dummies.
    let fit = fit_arx(orders, est, s)?;
    let (full, terms) = arx_layout(orders, s);
    let u_est = s.transform_input(&est.u);
    let u = if contiguous {
        let joined: Vec<f64> = est.u.iter().chain(&val.u).copied().collect();
        let mut transformed = s.transform_input(&joined);
        transformed.split_off(est.u.len().min(transformed.len()))
    } else {
        s.transform_input(&val.u)
    };
    let start = full.first_index(terms);
    let order = noise_order(orders.na);
    let first = start + order;
    if val.y.len() < first + 10 {
        return Err(crate::data::too_few(val.y.len(), first + 10, "validation"));
    }
    // Spikes are out of the fits and of the noise model; samples at a rail only out of the
    // fits (the clipped simulation models them, so their error is a real one).
    let mut spikes = vec![false; est.y.len()];
    for &i in &fit.flagged {
        if let Some(x) = spikes.get_mut(i + start) {
            *x = true;
        }
    }
    let flagged: Vec<bool> = spikes
        .iter()
        .zip(s.at_rails(&est.y))
        .map(|(a, b)| *a || b)
        .collect();
    // The deterministic part from least squares or from instrumental variables, whichever
    // leaves the smaller whitened error on the estimation data: LS where the noise is equation
    // error (it is then the efficient estimate), IV where it is on the output (LS is biased).
    let iv = crate::instrumental::refine(&fit.model, &u_est, &est.y, &flagged);
    // The output-error fit from the IV estimate (or from LS when IV failed), with dry friction
    // too: its term switches on the sign of the simulated output, which noise on the
    // measurement does not flip. LS and IV regress on the measured sign, wrong wherever
    // |velocity| is within the noise, and overstate the level (a level of 0.0036 under white
    // output noise of 0.01: LS 0.0078, IV 0.0046, output error 0.0036). The sign term is
    // piecewise constant in θ, so its sensitivity is just its column, and a step that moves
    // a switching instant the wrong way raises the cost and is refused.
    let oe =
        crate::output_error::refine(iv.as_ref().unwrap_or(&fit.model), &u_est, &est.y, &flagged);
    let fits = [
        (Some(fit.model.clone()), "least_squares"),
        (iv, "instrumental_variable"),
        (oe, "output_error"),
    ]
    .into_iter()
    .filter_map(|(m, name)| m.map(|m| (m, name)));
    let whitened: Vec<(Whitened, &str)> = fits
        .filter_map(|(m, name)| {
            Whitened::fit(m, &u_est, &est.y, start, &spikes, order, s.output_rails)
                .map(|w| (w, name))
        })
        .collect();
    let loss = estimator_loss(whitened.first().map(|w| &w.0), order);
    let (whitened, estimator) = whitened
        .into_iter()
        .map(|(w, name)| (loss(&w), w, name))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, w, name)| (w, name))
        .ok_or_else(|| SysidError::NotPersistentlyExciting {
            regressor: "(the fitted model's simulation diverges)".into(),
        })?;
    // On a split of one record the simulation runs on through the estimation segment, so the
    // validation starts from the model's own state: restarting it from measured (noisy)
    // outputs would put an initial-condition transient, slow for poles near 1, into the first
    // validation samples and let any term that happens to shrink it pass for an effect. The
    // first validation samples are scored too, their noise filter taking its history from the
    // end of the estimation segment (a spike two samples after the split went uncounted when
    // the first start + na + 2 were dropped). A separate validation set starts its own
    // simulation and drops them.
    let (record_u, record_y, head) = if contiguous {
        let joined_u: Vec<f64> = u_est.iter().chain(&u).copied().collect();
        let joined_y: Vec<f64> = est.y.iter().chain(&val.y).copied().collect();
        (joined_u, joined_y, est.y.len())
    } else {
        (u.clone(), val.y.clone(), first)
    };
    let mut free_run = whitened.model.simulate(&record_u, &record_y);
    if let Some(r) = s.output_rails {
        free_run.iter_mut().for_each(|v| *v = r.clip(*v));
    }
    let error: Vec<f64> = record_y
        .iter()
        .zip(&free_run)
        .skip(head - order)
        .map(|(a, b)| a - b)
        .collect();
    let val_residual = crate::residual::filter_fir(&whitened.filter, &error);
    let simulated = free_run[head..].to_vec();
    let measured = record_y[head..].to_vec();
    let val_outliers = if s.outliers {
        outlier_indices(&val_residual)
    } else {
        Vec::new()
    };
    let lagged = |x: &[f64], lag: usize| -> Vec<f64> {
        (head..record_y.len())
            .map(|k| {
                k.checked_sub(lag)
                    .and_then(|i| x.get(i))
                    .copied()
                    .unwrap_or(0.0)
            })
            .collect()
    };
    let aligned_input = lagged(&record_u, full.nk);
    let velocity = lagged(&record_y, 1);
    // The tails are judged on the innovation, where a spike stands alone (or with its echo
    // through D), against the velocity of the same samples.
    let val_events = spike_events(&val_residual, &val_outliers, &whitened.filter);
    let est_velocity: Vec<f64> = (first..est.y.len()).map(|k| est.y[k - 1]).collect();
    // Estimation and validation together: friction switching at a few reversals per segment
    // only shows in the sum.
    let both: Vec<f64> = whitened
        .innovation
        .iter()
        .chain(&val_residual)
        .copied()
        .collect();
    let both_velocity: Vec<f64> = est_velocity.iter().chain(&velocity).copied().collect();
    let tails = classify(&both, Some(&both_velocity), order);
    Ok(Evaluation {
        structure: *s,
        parameters: full.parameter_count(terms) + s.searched_parameters() + val_outliers.len(),
        est_sse: whitened.cost,
        val_samples: measured.len(),
        fit_percent: fit_percent(&measured, &simulated),
        rmse: rmse(&measured, &simulated),
        val_residual,
        outlier_events: fit.events + val_events,
        val_outliers,
        val_input: Some(aligned_input),
        val_velocity: velocity,
        val_measured: measured,
        val_simulated: simulated,
        tails,
        estimator,
        noise_filter: whitened.filter.clone(),
        model: FittedModel::Arx(whitened.model),
    })
}

/// The loss that picks among the estimates: the whitened estimation error's sum of squares, or,
/// when the first estimate's innovation is heavy-tailed, Huber's loss at
/// [`crate::trace::HUBER_CLIP`] of its robust σ (the clip the same for every estimate). With
/// a few huge errors (a push the model cannot follow) the sum of squares picks the estimate
/// that shrinks those at the expense of every other sample.
fn estimator_loss(first: Option<&Whitened>, order: usize) -> impl Fn(&Whitened) -> f64 {
    let clip = first
        .filter(|w| classify(&w.scored, None, order).distribution == "heavy_tailed")
        .map(|w| crate::trace::HUBER_CLIP * crate::stats::robust_scale(&w.scored))
        .filter(|c| *c > 0.0);
    move |w: &Whitened| match clip {
        Some(c) => w.scored.iter().map(|e| huber(*e, c)).sum(),
        None => w.cost,
    }
}

fn friction_of(s: &Structure) -> FrictionTerm {
    if s.asymmetric {
        FrictionTerm::Asymmetric
    } else if s.coulomb {
        FrictionTerm::Coulomb
    } else {
        FrictionTerm::None
    }
}

/// The inverse model fitted on estimation data (outliers flagged to convergence): the model,
/// the SSE over the samples kept, the distinct outlier events and the final residual.
fn fit_idim(
    est: &IdimSignals,
    s: &Structure,
) -> Result<(IdimModel, f64, usize, Vec<f64>), SysidError> {
    let friction = friction_of(s);
    let fit = |excluded: &[bool]| {
        let m = IdimModel::fit(est, friction, excluded)?;
        let r: Vec<f64> = est
            .force
            .iter()
            .zip(m.predict(est))
            .map(|(a, b)| a - b)
            .collect();
        Ok((m, r))
    };
    let (model, residual, flagged) = if s.outliers {
        fit_without_outliers(&vec![false; est.len()], 0, fit)?
    } else {
        let (m, r) = fit(&[])?;
        (m, r, Vec::new())
    };
    let cost = residual
        .iter()
        .enumerate()
        .filter(|(i, _)| flagged.binary_search(i).is_err())
        .map(|(_, e)| e * e)
        .sum();
    Ok((model, cost, flagged.len(), residual))
}

fn evaluate_idim(
    est: &IdimSignals,
    val: &IdimSignals,
    s: &Structure,
) -> Result<Evaluation, SysidError> {
    let (model, est_sse, est_outliers, est_residual) = fit_idim(est, s)?;
    let predicted = model.predict(val);
    let val_residual: Vec<f64> = val
        .force
        .iter()
        .zip(&predicted)
        .map(|(a, b)| a - b)
        .collect();
    let val_outliers = if s.outliers {
        outlier_indices(&val_residual)
    } else {
        Vec::new()
    };
    let both: Vec<f64> = est_residual.iter().chain(&val_residual).copied().collect();
    let both_velocity: Vec<f64> = est.velocity.iter().chain(&val.velocity).copied().collect();
    let tails = classify(&both, Some(&both_velocity), 0);
    let echo = 0;
    Ok(Evaluation {
        structure: *s,
        parameters: model.parameter_count() + val_outliers.len(),
        model: FittedModel::Idim(model),
        est_sse,
        val_samples: val.len(),
        fit_percent: fit_percent(&val.force, &predicted),
        rmse: rmse(&val.force, &predicted),
        val_residual,
        outlier_events: est_outliers + distinct_events(&val_outliers, echo),
        val_outliers,
        val_input: None,
        val_velocity: val.velocity.clone(),
        val_measured: val.force.clone(),
        val_simulated: predicted,
        tails,
        estimator: "least_squares",
        noise_filter: vec![1.0],
    })
}
