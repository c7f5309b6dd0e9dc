//! The names of the effects the tracer knows, as fixed by the report interface.

use serde::{Deserialize, Serialize};

/// An unmodeled effect (see `reference/unmodeled-effects.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EffectKind {
    /// Input deadband: zero for |u| <= width, u - sign(u)·width beyond.
    Deadband,
    /// Input clipped to ±limit.
    Saturation,
    /// Extra samples of input delay beyond nk.
    InputDelay,
    /// A term -level·sign(velocity) in the output equation.
    CoulombFriction,
    /// Coulomb friction with a viscous coefficient of its own on each side of zero velocity
    /// (inverse models, once Coulomb friction is in).
    AsymmetricFriction,
    /// Play of the given width between command and drive.
    Backlash,
    /// A constant added to the output.
    OutputOffset,
    /// The measured output clipped at a rail (`low` and/or `high`).
    OutputSaturation,
    /// A static input nonlinearity f(u) = u + quadratic·u² + cubic·u³ (Hammerstein), tried
    /// only when no named kind is significant.
    InputCurve,
    /// Output rounded to a step.
    Quantization,
    /// Isolated residual spikes.
    Outliers,
}

impl EffectKind {
    /// Every kind, in the order candidates are tried (ties keep this order).
    pub const ALL: [EffectKind; 11] = [
        EffectKind::Deadband,
        EffectKind::Saturation,
        EffectKind::InputDelay,
        EffectKind::CoulombFriction,
        EffectKind::AsymmetricFriction,
        EffectKind::Backlash,
        EffectKind::OutputOffset,
        EffectKind::OutputSaturation,
        EffectKind::Quantization,
        EffectKind::Outliers,
        EffectKind::InputCurve,
    ];

    /// The report's name for the kind.
    pub fn name(self) -> &'static str {
        match self {
            EffectKind::Deadband => "deadband",
            EffectKind::Saturation => "saturation",
            EffectKind::InputDelay => "input_delay",
            EffectKind::CoulombFriction => "coulomb_friction",
            EffectKind::AsymmetricFriction => "asymmetric_friction",
            EffectKind::Backlash => "backlash",
            EffectKind::OutputOffset => "output_offset",
            EffectKind::OutputSaturation => "output_saturation",
            EffectKind::InputCurve => "input_curve",
            EffectKind::Quantization => "quantization",
            EffectKind::Outliers => "outliers",
        }
    }

    /// The name of the kind's main parameter in the report (asymmetric friction also reports
    /// `viscous_positive` and `level`; output saturation reports `high` and/or `low`, the input curve `cubic`).
    pub fn parameter_name(self) -> &'static str {
        match self {
            EffectKind::Deadband | EffectKind::Backlash => "width",
            EffectKind::Saturation => "limit",
            EffectKind::InputDelay => "samples",
            EffectKind::CoulombFriction => "level",
            EffectKind::AsymmetricFriction => "viscous_negative",
            EffectKind::OutputOffset => "value",
            EffectKind::OutputSaturation => "high",
            EffectKind::InputCurve => "quadratic",
            EffectKind::Quantization => "step",
            EffectKind::Outliers => "count",
        }
    }
}
