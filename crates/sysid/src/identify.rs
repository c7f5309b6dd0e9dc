//! The public entry point: data set + options in, report out.

use crate::data::{too_few, Dataset};
use crate::error::SysidError;
use crate::inverse_model::IdimSignals;
use crate::report::Report;
use crate::spec::ModelSpec;
use crate::structure::{IoData, Prepared};
use crate::trace::{trace_with, TraceOptions};

/// Fewest samples an estimation or validation segment may have.
pub const MIN_SEGMENT: usize = 20;

/// What to identify and how.
#[derive(Debug, Clone)]
pub struct IdentifyOptions {
    /// Input column (for `idim`: the position).
    pub input: String,
    /// Output column (for `idim`: the effort, scaled by the spec's gain).
    pub output: String,
    /// The declared model.
    pub model: ModelSpec,
    /// A separate validation data set; without it the last 30 % of the data validate.
    pub validation: Option<Dataset>,
    /// Share of samples that estimate when no validation set is given.
    pub estimation_fraction: f64,
    /// Which effects to try and how many to accept.
    pub trace: TraceOptions,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            input: "u".into(),
            output: "y".into(),
            model: ModelSpec::default(),
            validation: None,
            estimation_fraction: 0.7,
            trace: TraceOptions::default(),
        }
    }
}

/// Identifies the declared model, traces the effects it lacks and reports before and after.
pub fn identify(data: &Dataset, options: &IdentifyOptions) -> Result<Report, SysidError> {
    identify_with_progress(data, options, &mut |_, _| {})
}

/// [`identify`] with a progress callback receiving a fraction in [0, 1] and a stage name.
pub fn identify_with_progress(
    data: &Dataset,
    options: &IdentifyOptions,
    progress: &mut dyn FnMut(f64, &str),
) -> Result<Report, SysidError> {
    identify_cancellable(data, options, progress, &|| false)
}

/// [`identify_with_progress`] that asks `cancel` between model fits (each well under a second at
/// [`crate::data::MAX_SAMPLES`] samples) and returns [`SysidError::Cancelled`] once it says stop.
pub fn identify_cancellable(
    data: &Dataset,
    options: &IdentifyOptions,
    progress: &mut dyn FnMut(f64, &str),
    cancel: &dyn Fn() -> bool,
) -> Result<Report, SysidError> {
    if cancel() {
        return Err(SysidError::Cancelled);
    }
    if !(options.estimation_fraction > 0.0 && options.estimation_fraction < 1.0) {
        return Err(SysidError::InvalidOption {
            name: "estimation_fraction".into(),
            reason: format!("{} is not in (0, 1)", options.estimation_fraction),
        });
    }
    let prepared = prepare(data, options)?;
    let trace = trace_with(&prepared, &options.trace, progress, cancel)?;
    Ok(Report::build(data, options, &prepared, &trace))
}

/// Reads the input and output columns, checked non-empty, finite and exciting.
fn io_columns(data: &Dataset, options: &IdentifyOptions) -> Result<IoData, SysidError> {
    if data.is_empty() {
        return Err(SysidError::EmptyData);
    }
    let u = data.column(&options.input)?.to_vec();
    let y = data.column(&options.output)?.to_vec();
    let (lo, hi) = u
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let varies = hi - lo > 1e-12 * hi.abs().max(lo.abs()).max(1e-300);
    if !varies {
        return Err(SysidError::NotPersistentlyExciting {
            regressor: format!("input `{}` (constant)", options.input),
        });
    }
    Ok(IoData { u, y })
}

fn split(io: IoData, fraction: f64) -> (IoData, IoData) {
    let at = ((io.u.len() as f64) * fraction).round() as usize;
    let at = at.min(io.u.len());
    let (eu, vu) = io.u.split_at(at);
    let (ey, vy) = io.y.split_at(at.min(io.y.len()));
    (
        IoData {
            u: eu.to_vec(),
            y: ey.to_vec(),
        },
        IoData {
            u: vu.to_vec(),
            y: vy.to_vec(),
        },
    )
}

/// A discrete-time model only transfers between data sets sampled at the same rate.
fn check_validation_rate(data: &Dataset, validation: &Dataset) -> Result<(), SysidError> {
    let (a, b) = (data.dt(), validation.dt());
    if (a - b).abs() > 0.01 * a {
        return Err(SysidError::InvalidOption {
            name: "validation".into(),
            reason: format!("sample time {b} s differs from the estimation data's {a} s"),
        });
    }
    Ok(())
}

fn prepare(data: &Dataset, options: &IdentifyOptions) -> Result<Prepared, SysidError> {
    let io = io_columns(data, options)?;
    let validation = options
        .validation
        .as_ref()
        .map(|v| io_columns(v, options))
        .transpose()?;
    match options.model {
        ModelSpec::Arx(orders) => {
            if let Some(v) = &options.validation {
                check_validation_rate(data, v)?;
            }
            let contiguous = validation.is_none();
            let (est, val) = match validation {
                Some(val) => (io, val),
                None => split(io, options.estimation_fraction),
            };
            let needed = MIN_SEGMENT.max(5 * (orders.na + orders.nb + 2) + orders.nk);
            for (segment, what) in [(&est, "estimation"), (&val, "validation")] {
                if segment.y.len() < needed {
                    return Err(too_few(segment.y.len(), needed, what));
                }
            }
            Ok(Prepared::Arx {
                orders,
                est,
                val,
                contiguous,
            })
        }
        ModelSpec::Idim(idim) => {
            let est = IdimSignals::prepare(&io.u, &io.y, data.dt(), &idim)?;
            let (est, val) = match (validation, &options.validation) {
                (Some(v), Some(ds)) => {
                    let val = IdimSignals::prepare(&v.u, &v.y, ds.dt(), &idim)?;
                    (est, val)
                }
                _ => split_idim(est, options.estimation_fraction),
            };
            for (segment, what) in [(&est, "estimation"), (&val, "validation")] {
                if segment.len() < MIN_SEGMENT {
                    return Err(too_few(segment.len(), MIN_SEGMENT, what));
                }
            }
            Ok(Prepared::Idim {
                est: Box::new(est),
                val: Box::new(val),
            })
        }
    }
}

/// Splits prepared inverse-model signals (filtering first keeps the filter edges out of the
/// split point).
fn split_idim(s: IdimSignals, fraction: f64) -> (IdimSignals, IdimSignals) {
    let at = ((s.len() as f64) * fraction).round() as usize;
    s.split_at(at)
}
