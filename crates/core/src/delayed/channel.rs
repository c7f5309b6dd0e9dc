//! A sensor channel's timing, in loop cycles: how late its samples arrive and how often it
//! samples.

use super::error::DelayError;

/// One sensor channel's latency and sampling period, in loop cycles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Channel {
    /// Nominal cycles between a sample being taken and it reaching the loop (0: on time). Used
    /// to stamp a frame's fresh samples ([`super::DelayedKalman::step_frame`]) and to size the
    /// buffer.
    pub latency: u32,
    /// Loop cycles between two samples (1 at the loop rate, 10 for 100 Hz at 1 kHz); need not be
    /// whole. Used to count samples that never arrived.
    pub period: f64,
}

impl Channel {
    /// A channel sampled every cycle and read at once (an encoder polled by the loop).
    pub const ON_TIME: Self = Self {
        latency: 0,
        period: 1.0,
    };

    /// A channel sampled at `rate_hz` whose samples arrive `latency_s` seconds after they were
    /// taken, in a loop running at `loop_hz`; the latency is rounded to the nearest cycle. A
    /// channel faster than the loop is read once a cycle (period 1). A sensor that declares
    /// neither is `from_seconds(i, 0.0, loop_hz, loop_hz)`, i.e. [`Self::ON_TIME`]. `index`
    /// names the channel in the error.
    pub fn from_seconds(
        index: usize,
        latency_s: f64,
        rate_hz: f64,
        loop_hz: f64,
    ) -> Result<Self, DelayError> {
        if !(loop_hz.is_finite() && loop_hz > 0.0) {
            return Err(DelayError::BadLoopRate { hz: loop_hz });
        }
        if !(latency_s.is_finite() && latency_s >= 0.0) {
            return Err(DelayError::BadLatency {
                channel: index,
                seconds: latency_s,
            });
        }
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(DelayError::BadRate {
                channel: index,
                hz: rate_hz,
            });
        }
        let cycles = libm::round(latency_s * loop_hz);
        if cycles > f64::from(u32::MAX) {
            return Err(DelayError::BadLatency {
                channel: index,
                seconds: latency_s,
            });
        }
        Ok(Self {
            latency: cycles as u32,
            // The loop reads the latest sample once a cycle, whatever the sensor's rate.
            period: (loop_hz / rate_hz).max(1.0),
        })
    }

    /// Checks a channel given directly in cycles.
    pub(crate) fn check(&self, index: usize) -> Result<(), DelayError> {
        if self.period.is_finite() && self.period >= 1.0 {
            Ok(())
        } else {
            Err(DelayError::BadPeriod {
                channel: index,
                cycles: self.period,
            })
        }
    }
}
