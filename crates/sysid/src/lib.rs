//! upright-sysid: fit a declared model, analyse the residual, trace it to the physical effect the
//! model lacks, add that effect, and report the error before and after.
//!
//! Entry point: [`identify()`] (or [`identify_with_progress`]) on a [`Dataset`] with
//! [`IdentifyOptions`]; the [`Report`] serialises to the JSON interface of DESIGN.md
//! ([`Report::to_json`]) and renders as a self-contained HTML page ([`Report::to_html`]).
//!
//! ```
//! use upright_sysid::{identify, Dataset, EffectKind, IdentifyOptions};
//! // A first-order plant behind a deadband of 0.2 the declared ARX(1,1,1) model knows nothing of.
//! let u: Vec<f64> = (0..1500).map(|k| ((k / 7 * 7919) % 200) as f64 / 100.0 - 1.0).collect();
//! let mut y = vec![0.0; u.len()];
//! for k in 1..u.len() {
//!     let drive = if u[k - 1].abs() <= 0.2 { 0.0 } else { u[k - 1] - 0.2 * u[k - 1].signum() };
//!     y[k] = 0.8 * y[k - 1] + drive + 0.01 * ((k * 37 % 11) as f64 - 5.0) / 5.0;
//! }
//! let data = Dataset::from_columns(vec!["u".into(), "y".into()], vec![u, y], 0.01)?;
//! let report = identify(&data, &IdentifyOptions::default())?;
//! assert_eq!(report.effects[0].kind, EffectKind::Deadband);
//! assert!(report.after.fit_percent > report.before.fit_percent);
//! # Ok::<(), upright_sysid::SysidError>(())
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod arx;
pub mod data;
pub mod effects;
pub mod error;
pub mod filter;
mod html;
pub mod identify;
pub mod instrumental;
pub mod inverse_model;
pub mod kind;
pub mod linalg;
pub mod metrics;
pub mod output_error;
pub mod plausibility;
pub mod predictor;
pub mod rails;
pub mod report;
pub mod residual;
pub mod spec;
pub mod static_curve;
pub mod stats;
pub mod structure;
pub mod tails;
pub mod terms;
mod text;
pub mod trace;
pub mod unexplained;
pub mod units;

pub use data::Dataset;
pub use error::SysidError;
pub use identify::{identify, identify_cancellable, identify_with_progress, IdentifyOptions};
pub use kind::EffectKind;
pub use report::Report;
pub use spec::ModelSpec;
