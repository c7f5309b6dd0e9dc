//! Counting samples that were never fused.
//!
//! A sample can arrive late and out of order, so a gap in a channel's stream is not a loss
//! until nothing can fill it any more: until its cycle has left the buffer. The filter hands
//! each channel's fused samples to its tracker in taken order as their cycles leave the
//! buffer; the gap to the previous one, divided by the channel's period and rounded (sampling
//! jitter under half a period does not count), says how many samples were missed in between:
//! samples that never came, and samples that came too late to be used (which are also counted
//! as too old). Telling those two apart would need a history of every fused cycle beyond the
//! buffer (a resent copy of a sample already fused is also too old); the count that matters
//! to the estimate is the one of samples it did not get.

/// One channel's loss accounting.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct LossTracker {
    /// Taken cycle of the last fused sample whose cycle has left the buffer.
    closed_until: Option<u64>,
}

impl LossTracker {
    /// A fused sample taken in `cycle` has left the buffer; returns how many samples of a
    /// channel sampled every `period` cycles were missed since the previous one.
    pub fn close(&mut self, cycle: u64, period: f64) -> u64 {
        let lost = match self.closed_until {
            Some(last) if cycle > last => {
                libm::round((cycle - last) as f64 / period).max(1.0) as u64 - 1
            }
            _ => 0,
        };
        self.closed_until = Some(cycle);
        lost
    }
}

#[cfg(test)]
mod tests {
    use super::LossTracker;

    #[test]
    fn gaps_count_the_samples_missed_in_them() {
        let mut t = LossTracker::default();
        assert_eq!(t.close(10, 10.0), 0);
        assert_eq!(t.close(20, 10.0), 0);
        assert_eq!(t.close(49, 10.0), 2); // 30 and 40 missed, 49 is 50 with jitter
        assert_eq!(t.close(52, 10.0), 0); // jitter the other way
        assert_eq!(t.close(55, 3.3), 0);
    }
}
