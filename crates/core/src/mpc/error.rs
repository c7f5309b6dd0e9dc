//! Why an MPC could not be built or could not solve.

use crate::dims::{NonFiniteError, ShapeError};

/// Why an [`super::Mpc`] could not be built, or a solve could not start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MpcError {
    /// A matrix or vector has the wrong shape.
    Shape(ShapeError),
    /// A matrix or vector (the model, the weights, the bounds' order, the measured state) holds
    /// NaN, or an infinity where one is not allowed.
    NonFinite(NonFiniteError),
    /// A bound is NaN or its lower end is above its upper end.
    BadBound {
        /// `"input"`, `"state"` or `"rate"` (a rate limit that is not > 0).
        kind: &'static str,
        /// The input or state whose window is bad.
        index: usize,
    },
    /// The horizon asked for is 0 or longer than the stage buffer the caller provided.
    BadHorizon {
        /// Stages asked for.
        horizon: usize,
        /// Stages the buffer holds.
        capacity: usize,
    },
    /// A setting is out of its range (see [`super::MpcSettings`]).
    BadSetting {
        /// The setting's name.
        name: &'static str,
    },
    /// `R + Bᵀ P_{k+1} B` (with the ADMM penalty) is not positive definite at a stage of the
    /// backward recursion: the weights do not make the problem convex.
    NotConvex {
        /// The stage (0 = first input of the horizon).
        stage: usize,
    },
    /// The iterates became non-finite (an overflow): the data is too badly scaled.
    Diverged {
        /// The iteration at which it happened.
        iteration: u32,
    },
}

impl From<ShapeError> for MpcError {
    fn from(e: ShapeError) -> Self {
        Self::Shape(e)
    }
}

impl From<NonFiniteError> for MpcError {
    fn from(e: NonFiniteError) -> Self {
        Self::NonFinite(e)
    }
}

impl core::fmt::Display for MpcError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Shape(e) => e.fmt(f),
            Self::NonFinite(e) => e.fmt(f),
            Self::BadBound {
                kind: "rate",
                index,
            } => write!(
                f,
                "rate limit of input {index}: it must be > 0 (+inf for none), not NaN"
            ),
            Self::BadBound { kind, index } => write!(
                f,
                "{kind} {index}: the bound is NaN or its minimum is above its maximum"
            ),
            Self::BadHorizon { horizon, capacity } => write!(
                f,
                "horizon {horizon} does not fit: it must be at least 1 and at most the {capacity} \
                 stages of the buffer"
            ),
            Self::BadSetting { name } => write!(f, "MPC setting {name} is out of range"),
            Self::NotConvex { stage } => write!(
                f,
                "R + BᵀPB is not positive definite at stage {stage}: the weights do not make the \
                 problem convex"
            ),
            Self::Diverged { iteration } => write!(
                f,
                "the MPC iterates overflowed at iteration {iteration}: the problem is too badly \
                 scaled"
            ),
        }
    }
}
