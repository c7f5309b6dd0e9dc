//! The identification report: the JSON interface fixed by DESIGN.md (samples, dt, model,
//! before, after, effects, residual), plus the series the HTML report plots.

use crate::arx::ArxModel;
use crate::data::Dataset;
use crate::identify::IdentifyOptions;
use crate::inverse_model::IdimModel;
use crate::kind::EffectKind;
use crate::metrics::relative_error_percent;
use crate::residual::{summarize, ResidualSummary};
use crate::structure::{Evaluation, FittedModel, Prepared};
use crate::tails::TailVerdict;
use crate::trace::{Implausible, Trace, TraceStep, BIC_MARGIN};
use crate::unexplained::Unexplained;
use crate::units::Signal;
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;

/// Free-run error on the validation data.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    /// 100 (1 - ||y - ŷ|| / ||y - mean y||).
    pub fit_percent: f64,
    /// Root mean square error, output units.
    pub rmse: f64,
}

/// One identified effect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffectReport {
    /// Effect kind (`deadband`, `saturation`, ...).
    pub kind: EffectKind,
    /// Parameter name to value, in input or output units as DESIGN.md names them.
    pub parameters: BTreeMap<String, f64>,
    /// Why the effect was accepted.
    pub evidence: Map<String, Value>,
}

/// Residual statistics of the declared and the final model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualPair {
    /// Declared model.
    pub before: ResidualSummary,
    /// Final model.
    pub after: ResidualSummary,
}

/// The series the HTML report draws (not part of the JSON; serialized on their own to save a
/// whole report, see [`Report`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlotData {
    /// Sample time of the plotted series.
    pub dt: f64,
    /// Measured validation output.
    pub measured: Vec<f64>,
    /// Free-run (static, for the inverse model) output of the declared model.
    pub predicted_before: Vec<f64>,
    /// Same for the final model.
    pub predicted_after: Vec<f64>,
    /// Declared model's residual.
    pub residual_before: Vec<f64>,
    /// Probe axis for the first effect (input, velocity or time) and its label.
    pub probe_axis: Vec<f64>,
    /// Label of the probe axis.
    pub probe_label: String,
    /// The first effect's curve as (x, y) points, and its label.
    pub effect_curve: Vec<(f64, f64)>,
    /// Label of the effect curve.
    pub effect_label: String,
    /// The input signal: its column name and unit.
    pub input: Signal,
    /// The output signal: its column name and unit.
    pub output: Signal,
    /// The declared model is the inverse dynamic model (its velocity is the input's rate).
    pub inverse_model: bool,
    /// What the probe plot's x axis carries.
    pub probe_x: PlotAxis,
    /// What the effect curve's x axis carries.
    pub effect_x: PlotAxis,
    /// What the effect curve's y axis carries, and its name (`"effective input"`).
    pub effect_y: (PlotAxis, String),
}

/// The signal a plot axis carries, which gives it its unit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlotAxis {
    /// Time from the start of the validation data, seconds.
    #[default]
    Time,
    /// The input, in its units.
    Input,
    /// The output, in its units.
    Output,
    /// The velocity friction acts on: the output itself for ARX (a velocity model), the
    /// position's rate for the inverse model.
    Velocity,
}

/// The full report.
///
/// Serializes to the JSON interface (without [`Self::plots`]) and deserializes from it, the
/// plots then left empty: a whole report is saved as the report and its plots side by side, in
/// a format that keeps every `f64` bit (the Python wheel pickles it so).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Samples in the data set.
    pub samples: usize,
    /// Sample time, seconds.
    pub dt: f64,
    /// The declared and identified model.
    pub model: Map<String, Value>,
    /// Declared model on validation data.
    pub before: FitSummary,
    /// Final model on validation data.
    pub after: FitSummary,
    /// Effects found, most important first; empty when the declared model explains the data.
    pub effects: Vec<EffectReport>,
    /// Residual statistics before and after.
    pub residual: ResidualPair,
    /// Data quality: timing and warnings (e.g. resampling of irregular timestamps).
    pub data: Map<String, Value>,
    /// The measurement noise as the final model's residual shows it: `gaussian` or
    /// `heavy_tailed` with its kurtosis, and whether large residuals are friction switching.
    pub noise: TailVerdict,
    /// Candidates left out as unphysical (an offset beyond the output's range, a delay longer
    /// than the data's correlation time, ...), with the bound each broke.
    pub implausible: Vec<Implausible>,
    /// When the final residual is still not white or not independent of the input: the test
    /// statistics and what the residual correlates with (null otherwise).
    pub unexplained: Option<Unexplained>,
    /// Series for the HTML report.
    #[serde(skip)]
    pub plots: PlotData,
}

impl Report {
    /// Assembles the report from a finished trace.
    pub fn build(
        data: &Dataset,
        options: &IdentifyOptions,
        prepared: &Prepared,
        trace: &Trace,
    ) -> Self {
        let mut effects: Vec<EffectReport> = trace
            .steps
            .iter()
            .map(|s| effect_report(s, &trace.last, model_dt(data, prepared)))
            .collect();
        if let Some(q) = trace.quantization {
            let mut evidence = Map::new();
            evidence.insert("grid_fraction".into(), json!(q.grid_fraction));
            evidence.insert("variance_share".into(), json!(q.variance_share));
            evidence.insert("residual_acf_lag1".into(), json!(q.acf1));
            evidence.insert(
                "rule".into(),
                json!("steps of the output are multiples of the smallest; q²/12 is at least 1 % of the residual variance"),
            );
            effects.push(EffectReport {
                kind: EffectKind::Quantization,
                parameters: BTreeMap::from([("step".to_string(), q.step)]),
                evidence,
            });
        }
        let before = summarize(
            &trace.declared.val_residual,
            &trace.declared.probe_context(),
        );
        let after = summarize(&trace.last.val_residual, &trace.last.probe_context());
        let unexplained = crate::unexplained::unexplained(&trace.last, &after);
        let mut data_quality = data_report(data, options);
        if before.closed_loop {
            if let Some(Value::Array(w)) = data_quality.get_mut("warnings") {
                w.push(json!(format!(
                    "closed loop: the input follows the residual at negative lags (p = {:.1e}); \
                     the data were taken under feedback, so the fit is an open-loop view of \
                     closed-loop data",
                    before.feedback_p
                )));
            }
        }
        Report {
            samples: data.len(),
            dt: data.dt(),
            model: model_report(data, options, prepared, trace),
            before: fit_summary(&trace.declared),
            after: fit_summary(&trace.last),
            effects,
            residual: ResidualPair { before, after },
            data: data_quality,
            noise: trace.noise.clone(),
            implausible: trace.implausible.clone(),
            unexplained,
            plots: plot_data(data, options, prepared, trace),
        }
    }

    /// The report as pretty-printed JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// Sets the units the HTML report's axes print for the input and the output (overriding a
    /// unit read from the column name; `None` keeps it). For the inverse model the output's
    /// unit is the force's (the effort column times the spec's gain).
    pub fn set_units(&mut self, input: Option<&str>, output: Option<&str>) {
        for (signal, unit) in [
            (&mut self.plots.input, input),
            (&mut self.plots.output, output),
        ] {
            if let Some(unit) = unit {
                signal.unit = Some(unit.to_string());
            }
        }
    }

    /// The report as a self-contained HTML page with inline SVG plots.
    pub fn to_html(&self) -> String {
        crate::html::render(self)
    }
}

fn fit_summary(e: &Evaluation) -> FitSummary {
    FitSummary {
        fit_percent: e.fit_percent,
        rmse: e.rmse,
    }
}

/// Sample time of the model's equations: the decimated one for the inverse model.
fn model_dt(data: &Dataset, prepared: &Prepared) -> f64 {
    match prepared {
        Prepared::Idim { est, .. } => est.dt,
        Prepared::Arx { .. } => data.dt(),
    }
}

fn effect_report(step: &TraceStep, last: &Evaluation, dt: f64) -> EffectReport {
    let value = match step.kind {
        EffectKind::AsymmetricFriction => match &last.model {
            FittedModel::Idim(m) => m.viscous_negative.unwrap_or(f64::NAN),
            FittedModel::Arx(_) => f64::NAN,
        },
        EffectKind::CoulombFriction => match &last.model {
            FittedModel::Arx(m) => m.coulomb,
            FittedModel::Idim(m) => m.coulomb,
        }
        .unwrap_or(f64::NAN),
        EffectKind::OutputOffset => match &last.model {
            FittedModel::Arx(m) => m.output_offset().unwrap_or(f64::NAN),
            FittedModel::Idim(m) => m.offset,
        },
        EffectKind::Outliers => last.outlier_events as f64,
        _ => step.parameter,
    };
    let mut evidence = Map::new();
    evidence.insert("delta_bic".into(), json!(step.delta_bic));
    evidence.insert(
        "criterion".into(),
        json!(format!(
            "BIC of the held-out innovation (free-run error whitened by an AR noise model) drops by more than {BIC_MARGIN}"
        )),
    );
    if let Some(p) = &step.probe {
        evidence.insert("probe_statistic".into(), json!(p.statistic));
        evidence.insert("probe_significant".into(), json!(p.significant));
        if let Some(x) = p.parameter {
            evidence.insert("probe_parameter".into(), json!(x));
        }
    }
    evidence.insert("fit_percent_before".into(), json!(step.before.fit_percent));
    evidence.insert("fit_percent_after".into(), json!(step.after.fit_percent));
    evidence.insert("rmse_before".into(), json!(step.before.rmse));
    evidence.insert("rmse_after".into(), json!(step.after.rmse));
    let round: Vec<Value> = step
        .round
        .iter()
        .map(|c| json!({"kind": c.kind.name(), "delta_bic": c.delta_bic}))
        .collect();
    evidence.insert("candidates".into(), Value::Array(round));
    evidence.insert("model_after".into(), parameters(&step.after, dt));
    let mut parameters = BTreeMap::from([(step.kind.parameter_name().to_string(), value)]);
    if let (EffectKind::InputCurve, FittedModel::Arx(m)) = (step.kind, &last.model) {
        if let Some((quadratic, cubic)) = m.input_curve() {
            parameters.insert("quadratic".into(), quadratic);
            parameters.insert("cubic".into(), cubic);
        }
    }
    if step.kind == EffectKind::OutputSaturation {
        parameters.clear();
        let rails = last.structure.output_rails.unwrap_or_default();
        evidence.insert(
            "criterion".into(),
            json!("read from the data: many samples sit at exactly the output's extreme, more than twice as many as in the 2 % of its range inside it (a continuous measurement never ties at its maximum); samples at the rail are left out of the fits and the simulated output is clipped there"),
        );
        evidence.insert("samples_at_high".into(), json!(rails.at_high));
        evidence.insert("samples_at_low".into(), json!(rails.at_low));
        parameters.extend(rails.high.map(|h| ("high".to_string(), h)));
        parameters.extend(rails.low.map(|l| ("low".to_string(), l)));
    }
    if let (EffectKind::CoulombFriction, FittedModel::Arx(m)) = (step.kind, &last.model) {
        // The friction's constant part: half the difference of the two directions' levels.
        if let Some(c) = m.intercept {
            parameters.insert("intercept".into(), c);
        }
    }
    if let (EffectKind::AsymmetricFriction, FittedModel::Idim(m)) = (step.kind, &last.model) {
        parameters.insert("viscous_positive".into(), m.viscous);
        parameters.insert("level".into(), m.coulomb.unwrap_or(f64::NAN));
    }
    EffectReport {
        kind: step.kind,
        parameters,
        evidence,
    }
}

fn arx_parameters(m: &ArxModel, dt: f64) -> Value {
    let mut p = Map::new();
    for (i, a) in m.a.iter().enumerate() {
        p.insert(format!("a{}", i + 1), json!(a));
    }
    for (j, b) in m.b.iter().enumerate() {
        p.insert(format!("b{}", j + 1), json!(b));
    }
    p.insert("nk".into(), json!(m.orders.nk));
    if let Some(c) = m.intercept {
        p.insert("intercept".into(), json!(c));
    }
    if let Some(c) = m.coulomb {
        p.insert("coulomb_level".into(), json!(c));
    }
    if let Some((quadratic, cubic)) = m.input_curve() {
        p.insert("curve_quadratic".into(), json!(quadratic));
        p.insert("curve_cubic".into(), json!(cubic));
    }
    p.insert("dc_gain".into(), json!(m.dc_gain()));
    if let Some(v) = m.first_order(dt) {
        p.insert("time_constant".into(), json!(v.time_constant));
    }
    Value::Object(p)
}

fn idim_parameters(m: &IdimModel) -> Value {
    let mut p = Map::new();
    p.insert("M".into(), json!(m.mass));
    p.insert("Fv".into(), json!(m.viscous));
    if let Some(fv) = m.viscous_negative {
        p.insert("Fv_negative".into(), json!(fv));
    }
    if let Some(fc) = m.coulomb {
        p.insert("Fc".into(), json!(fc));
    }
    p.insert("offset".into(), json!(m.offset));
    if let Some((sin, cos)) = m.gravity {
        p.insert("gravity_sin".into(), json!(sin));
        p.insert("gravity_cos".into(), json!(cos));
    }
    Value::Object(p)
}

fn parameters(e: &Evaluation, dt: f64) -> Value {
    match &e.model {
        FittedModel::Arx(m) => arx_parameters(m, dt),
        FittedModel::Idim(m) => idim_parameters(m),
    }
}

fn model_report(
    data: &Dataset,
    options: &IdentifyOptions,
    prepared: &Prepared,
    trace: &Trace,
) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("spec".into(), json!(options.model.to_string()));
    let kind = match prepared {
        Prepared::Idim { .. } => "idim",
        Prepared::Arx { .. } => "arx",
    };
    let dt = model_dt(data, prepared);
    m.insert("kind".into(), json!(kind));
    m.insert("input".into(), json!(options.input));
    m.insert("output".into(), json!(options.output));
    m.insert("declared".into(), parameters(&trace.declared, dt));
    m.insert("identified".into(), parameters(&trace.last, dt));
    m.insert("validation_samples".into(), json!(trace.last.val_samples));
    m.insert(
        "validation".into(),
        json!(if options.validation.is_some() {
            "separate data set".to_string()
        } else {
            format!(
                "last {} % of the samples",
                fmt_percent(100.0 * (1.0 - options.estimation_fraction))
            )
        }),
    );
    if let Prepared::Idim { est, val } = prepared {
        let relerr = |e: &Evaluation, s: &crate::inverse_model::IdimSignals| match &e.model {
            FittedModel::Idim(model) => relative_error_percent(&s.force, &model.predict(s)),
            FittedModel::Arx(_) => f64::NAN,
        };
        m.insert("decimated_dt".into(), json!(est.dt));
        m.insert(
            "relative_error_percent".into(),
            json!({
                "estimation": {"before": relerr(&trace.declared, est), "after": relerr(&trace.last, est)},
                "validation": {"before": relerr(&trace.declared, val), "after": relerr(&trace.last, val)},
            }),
        );
    }
    m
}

fn data_report(data: &Dataset, options: &IdentifyOptions) -> Map<String, Value> {
    let t = data.timing();
    let mut m = Map::new();
    m.insert("resampled".into(), json!(t.resampled));
    m.insert("original_samples".into(), json!(t.original_samples));
    m.insert("min_dt".into(), json!(t.min_dt));
    m.insert("max_dt".into(), json!(t.max_dt));
    let mut warnings: Vec<String> = data.warnings().to_vec();
    if let Some(v) = &options.validation {
        warnings.extend(v.warnings().iter().map(|w| format!("validation data: {w}")));
    }
    m.insert("warnings".into(), json!(warnings));
    m
}

/// A name the report writes from a fixed set (a distribution, a signal). Spelled through this
/// alias so that serde reads it with [`known_name`] instead of borrowing it from the input
/// (which a `&'static str` field would require to live forever).
pub type KnownName = &'static str;

/// Deserializes a name the report writes from a fixed set (`names`), as the `&'static str` the
/// report holds; any other name is an error naming the ones expected.
pub(crate) fn known_name<'de, D: Deserializer<'de>>(
    deserializer: D,
    names: &'static [&'static str],
) -> Result<&'static str, D::Error> {
    let name = String::deserialize(deserializer)?;
    names
        .iter()
        .copied()
        .find(|n| *n == name)
        .ok_or_else(|| serde::de::Error::unknown_variant(&name, names))
}

/// A share in percent without trailing zeros (30, 12.5).
fn fmt_percent(p: f64) -> String {
    let text = format!("{:.2}", p);
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Keeps the last `n` samples of each series so they line up at the end.
fn tail(x: &[f64], n: usize) -> Vec<f64> {
    x[x.len().saturating_sub(n)..].to_vec()
}

fn plot_data(
    data: &Dataset,
    options: &IdentifyOptions,
    prepared: &Prepared,
    trace: &Trace,
) -> PlotData {
    let (d, l) = (&trace.declared, &trace.last);
    let n = d.val_measured.len().min(l.val_measured.len());
    let dt = model_dt(data, prepared);
    let mut plots = PlotData {
        dt,
        measured: tail(&l.val_measured, n),
        predicted_before: tail(&d.val_simulated, n),
        predicted_after: tail(&l.val_simulated, n),
        residual_before: d.val_residual.clone(),
        input: Signal::from_column(&options.input),
        output: Signal::from_column(&options.output),
        inverse_model: matches!(prepared, Prepared::Idim { .. }),
        ..PlotData::default()
    };
    if let Some(step) = trace.steps.first() {
        let (axis, x, label) = match step.kind {
            EffectKind::CoulombFriction => (d.val_velocity.clone(), PlotAxis::Velocity, "velocity"),
            EffectKind::Deadband | EffectKind::Saturation | EffectKind::Backlash => (
                d.val_input.clone().unwrap_or_default(),
                PlotAxis::Input,
                "input",
            ),
            _ => (
                (0..d.val_residual.len()).map(|k| k as f64 * dt).collect(),
                PlotAxis::Time,
                "time",
            ),
        };
        plots.probe_axis = axis;
        plots.probe_x = x;
        plots.probe_label = label.to_string();
        let (curve, label) = effect_curve(step, l);
        plots.effect_curve = curve;
        plots.effect_label = label;
        (plots.effect_x, plots.effect_y) = effect_axes(step.kind);
    }
    plots
}

/// The axes of the effect curve: command against what reaches the plant, or velocity against
/// friction (a force for the inverse model, a change of the output per sample for ARX).
fn effect_axes(kind: EffectKind) -> (PlotAxis, (PlotAxis, String)) {
    match kind {
        EffectKind::CoulombFriction => (PlotAxis::Velocity, (PlotAxis::Output, "friction".into())),
        EffectKind::Backlash => (PlotAxis::Input, (PlotAxis::Input, "drive".into())),
        _ => (PlotAxis::Input, (PlotAxis::Input, "effective input".into())),
    }
}

/// The identified nonlinearity as a curve: input → effective input for input effects, velocity
/// → friction for Coulomb friction.
fn effect_curve(step: &TraceStep, last: &Evaluation) -> (Vec<(f64, f64)>, String) {
    let input = last.val_input.as_deref().unwrap_or_default();
    let span = input.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
    let xs: Vec<f64> = (0..=200).map(|i| span * (i as f64 / 100.0 - 1.0)).collect();
    let p = step.parameter;
    match step.kind {
        EffectKind::Deadband => (
            xs.iter()
                .copied()
                .zip(crate::terms::deadband(&xs, p))
                .collect(),
            format!("deadband of width {p:.4}: effective input against command"),
        ),
        EffectKind::Saturation => (
            xs.iter()
                .copied()
                .zip(crate::terms::saturation(&xs, p))
                .collect(),
            format!("saturation at ±{p:.4}: effective input against command"),
        ),
        EffectKind::Backlash => {
            // A triangle wave up and down shows the play loop.
            let tri: Vec<f64> = xs.iter().copied().chain(xs.iter().rev().copied()).collect();
            (
                tri.iter()
                    .copied()
                    .zip(crate::terms::backlash(&tri, p))
                    .collect(),
                format!("backlash of width {p:.4}: drive against command"),
            )
        }
        EffectKind::CoulombFriction => {
            let vmax = last
                .val_velocity
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()))
                .max(1e-12);
            let (level, viscous) = match &last.model {
                FittedModel::Idim(m) => (m.coulomb.unwrap_or(0.0), m.viscous),
                FittedModel::Arx(m) => (m.coulomb.unwrap_or(0.0), 0.0),
            };
            let curve = (0..=200)
                .map(|i| {
                    let v = vmax * (i as f64 / 100.0 - 1.0);
                    (v, level * crate::arx::signum0(v) + viscous * v)
                })
                .collect();
            (
                curve,
                format!("friction against velocity (Coulomb level {level:.4})"),
            )
        }
        other => (Vec::new(), other.name().to_string()),
    }
}
