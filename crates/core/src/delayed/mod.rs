//! Delayed and multi-rate measurements: each sample fused against the state of the cycle it
//! was taken in.
//!
//! Each channel declares its latency and its rate in loop cycles ([`Channel`]). A sample taken
//! in cycle `k − d` that reaches the loop in cycle `k` is fused by rewinding the filter to the
//! state it had before cycle `k − d`'s update, updating it with every sample now known for that
//! cycle, and propagating again to `k` with the inputs that were applied and the samples of the
//! cycles in between ([`DelayedKalman`]). The filter inside is the plain [`crate::Kalman`]:
//! its predict, its masked update and its gate are used as they are, and the result is the
//! plain filter's, to the last bit, as if every sample had been on time.
//!
//! # Why a fixed-lag buffer with re-propagation, not state augmentation
//!
//! For Doggo (6–7 states, 5 channels), motion capture 50 ms late is 10 cycles at 200 Hz and 50
//! at 1 kHz. Augmenting the state with a delay line of the late channel's output (one state per
//! cycle of lag) makes a 16- to 57-state filter whose covariance propagation, `A P Aᵀ`, costs
//! `O((n + d)³)` every cycle: at 1 kHz about 57³ ≈ 185 000 multiply-adds a cycle, whether or
//! not a sample arrived, and a 57 × 57 covariance to keep symmetric and positive definite. The
//! buffer instead stores, per cycle, the 6-state estimate, covariance, gate memory, input and
//! samples (about 0.8 kB); a cycle without a late sample costs one ordinary step plus a copy,
//! and a late sample costs `d` ordinary 6-state steps (50 × ~500 multiply-adds at 1 kHz), only
//! in the cycles it arrives in (MoCap at 100 Hz: one cycle in ten). Re-propagation also takes
//! any per-sample delay (jitter, a packet overtaken by a later one) without changing the
//! filter's shape, keeps the gate's verdicts on the original channels, and is exactly the plain
//! filter run with the samples at their true times, which is what the tests check against.
//! The price is memory (`L` slots) and a worst-case cycle of `L − 1` steps; both are fixed at
//! compile time by `L`.
//!
//! # Losses, order, and age
//!
//! - A sample that never arrives (or arrives too late) is counted lost once its cycle has left
//!   the buffer (before, it might still come): [`ChannelStats::lost`].
//! - A sample taken before one of the same channel already fused (overtaken on the radio) is
//!   fused in its place and counted in [`ChannelStats::out_of_order`].
//! - A sample older than the buffer is rejected and counted in [`ChannelStats::too_old`]; a
//!   second sample of a channel for one cycle in [`ChannelStats::duplicates`]. Neither is an
//!   error: both happen on a good radio link.
//! - A non-finite value or input, an unknown channel or a stamp after the current cycle is a
//!   typed [`DelayError`], returned before the filter changes.
//!
//! # In the loop
//!
//! `DelayedKalman` is an [`crate::estimator::Estimator`]: `Controller::new(delayed, gain, maps,
//! safety)` runs it in place of the plain filter, each fresh channel of a frame taken its
//! nominal latency ago.

mod channel;
mod error;
mod estimator;
mod filter;
mod losses;
mod measurement;
mod ring;
mod stats;

pub use channel::Channel;
pub use error::DelayError;
pub use filter::DelayedKalman;
pub use measurement::{Measurement, StepReport};
pub use stats::{ChannelStats, DelayStats};
