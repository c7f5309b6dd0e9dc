//! What can go wrong building or stepping a delayed-measurement filter.

use crate::kalman::KalmanError;

/// Why a delayed-measurement filter could not be built or stepped.
///
/// Every input error is found before the filter changes: a step refused for bad input has not
/// happened (the cycle count has not moved), and can be retried without the bad measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DelayError {
    /// The underlying filter failed (a covariance lost positive definiteness).
    Kalman(KalmanError),
    /// The loop rate is not a positive finite number.
    BadLoopRate {
        /// The rate given, in Hz.
        hz: f64,
    },
    /// A channel's latency is negative, not finite, or too large to count in cycles.
    BadLatency {
        /// Channel index.
        channel: usize,
        /// The latency given, in seconds.
        seconds: f64,
    },
    /// A channel's rate is not positive and finite.
    BadRate {
        /// Channel index.
        channel: usize,
        /// The rate given, in Hz.
        hz: f64,
    },
    /// A channel's period is not at least one cycle.
    BadPeriod {
        /// Channel index.
        channel: usize,
        /// The period given, in cycles.
        cycles: f64,
    },
    /// A channel's latency does not fit in the buffer: its samples would all be too old.
    BufferTooShort {
        /// Channel index.
        channel: usize,
        /// Its latency in cycles.
        latency: u32,
        /// Cycles the buffer holds (latencies must be below it).
        capacity: usize,
    },
    /// The input applied last cycle holds NaN or an infinity.
    NonFiniteInput {
        /// Input index.
        input: usize,
    },
    /// A measurement holds NaN or an infinity.
    NonFiniteMeasurement {
        /// Channel index.
        channel: usize,
        /// Cycle the sample was taken in.
        taken: u64,
    },
    /// A measurement names a channel the filter does not have.
    UnknownChannel {
        /// The channel given.
        channel: usize,
        /// How many channels the filter has.
        channels: usize,
    },
    /// A measurement claims to have been taken after the cycle it arrived in (a clock error).
    FromTheFuture {
        /// Channel index.
        channel: usize,
        /// Cycle the sample claims to have been taken in.
        taken: u64,
        /// The cycle it arrived in.
        now: u64,
    },
}

impl From<KalmanError> for DelayError {
    fn from(e: KalmanError) -> Self {
        Self::Kalman(e)
    }
}

impl core::fmt::Display for DelayError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Self::Kalman(e) => e.fmt(f),
            Self::BadLoopRate { hz } => write!(f, "loop rate {hz} Hz is not positive and finite"),
            Self::BadLatency { channel, seconds } => write!(
                f,
                "channel {channel}: latency {seconds} s is not a finite, non-negative number of cycles"
            ),
            Self::BadRate { channel, hz } => {
                write!(f, "channel {channel}: rate {hz} Hz is not positive and finite")
            }
            Self::BadPeriod { channel, cycles } => write!(
                f,
                "channel {channel}: period {cycles} cycles is not finite and at least 1"
            ),
            Self::BufferTooShort { channel, latency, capacity } => write!(
                f,
                "channel {channel}: latency {latency} cycles does not fit a buffer of {capacity} cycles"
            ),
            Self::NonFiniteInput { input } => write!(f, "input {input} is not finite"),
            Self::NonFiniteMeasurement { channel, taken } => write!(
                f,
                "channel {channel}: the measurement taken in cycle {taken} is not finite"
            ),
            Self::UnknownChannel { channel, channels } => write!(
                f,
                "channel {channel} does not exist (the filter has {channels})"
            ),
            Self::FromTheFuture { channel, taken, now } => write!(
                f,
                "channel {channel}: measurement stamped cycle {taken} arrived in cycle {now}"
            ),
        }
    }
}
