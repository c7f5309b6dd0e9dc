//! Innovation gating that rejects spikes, never the truth.
//!
//! A channel whose normalized innovation `ν_i² / S_ii` exceeds the threshold is an *outlier*.
//! An isolated outlier is a spike: it is rejected and counted. But an outlier is also what the
//! truth looks like right after a real disturbance (a push moves the robot faster than the
//! filter's covariance expects), and rejecting it then locks the estimate out of the robot's
//! state: the estimate drifts while every sample that could correct it is refused. So an
//! outlier is *re-admitted*:
//!
//! - when its channel has been rejected `resync_after` updates in a row (a spike does not
//!   persist; a jump in the truth does);
//! - at once when channels measuring several different directions of the state are outliers
//!   in the same update (a real disturbance moves several sensors; a spike hits one). Channels
//!   that measure the same thing count once: two encoders on one wheel speed spiking together
//!   (a shared-cable glitch, or chance) are not a jump, and a real jump that only they see is
//!   re-admitted by the first rule;
//! - while its channel, once re-admitted, has not yet come back within the gate.
//!
//! A re-admitted sample comes with covariance inflation: along each re-admitted channel's row
//! of `C`, the covariance gets the variance its innovation says is missing (`ν_i² / χ² - S_ii`),
//! so the filter believes the measurement instead of averaging it away. Only measured
//! directions are inflated: scaling the whole covariance would also inflate states no sensor
//! sees (Bbot's wheel angle), which no later measurement shrinks back, and whose estimate then
//! runs away.

use crate::kalman::MAX_OUTPUTS;

/// 99.9 % quantile of chi-square with 1 degree of freedom (|ν| > 3.29 σ).
pub const CHI2_1DOF_999: f64 = 10.827_566_170_662_733;

/// 99.9 % quantiles of chi-square with 1 to 12 degrees of freedom, for joint gating.
pub const CHI2_999: [f64; 12] = [
    10.828, 13.816, 16.266, 18.467, 20.515, 22.458, 24.322, 26.124, 27.877, 29.588, 31.264, 32.909,
];

/// Consecutive rejections of a channel after which its next outlier is re-admitted: a spike is
/// one bad sample, so three in a row are the estimate that has drifted from the truth.
pub const DEFAULT_RESYNC_AFTER: u32 = 3;

/// Different measured directions (channels with non-parallel rows of `C`) that must be
/// outliers in one update for the update to be taken as a jump in the truth and re-admitted
/// at once.
pub const DEFAULT_JUMP_CHANNELS: u32 = 2;

/// Largest covariance inflation of one channel in one update, as a multiple of its innovation
/// variance: keeps the covariance finite whatever the innovation (10¹² already makes any
/// channel's noise negligible).
pub const MAX_INFLATION: f64 = 1e12;

/// How innovations are screened before they update the estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gate {
    /// Every fresh, finite measurement is used.
    Off,
    /// Reject channel `i` when `ν_i² / S_ii` exceeds the threshold (e.g. [`CHI2_1DOF_999`]),
    /// unless it is re-admitted (see the module documentation).
    PerChannel(f64),
    /// Reject the whole update when `νᵀ S⁻¹ ν` exceeds the threshold (see [`CHI2_999`]), unless
    /// `resync_after` whole updates in a row were rejected.
    Joint(f64),
}

/// One channel's innovation, as the gate sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Innovation {
    /// Fresh and finite.
    pub present: bool,
    /// `ν_i`.
    pub value: f64,
    /// `S_ii`, the innovation variance.
    pub variance: f64,
    /// `R_ii`, the measurement noise variance (`S_ii - R_ii` is what the state contributes).
    pub noise: f64,
    /// The first channel whose row of `C` is parallel to this one's: channels that measure
    /// the same thing (two encoders on one wheel speed) share it.
    pub direction: usize,
}

impl Innovation {
    /// `ν_i² > threshold · S_ii`.
    fn outside(&self, threshold: f64) -> bool {
        self.value * self.value > threshold * self.variance
    }

    /// The state's part of the variance, `c_i P c_iᵀ`: zero for a channel that sees no state.
    fn state_part(&self) -> f64 {
        self.variance - self.noise
    }

    /// The variance to add along this channel's row of `C` that brings `ν_i² / S_ii` to the
    /// threshold: zero when it is already within, or when the channel sees no state (nothing
    /// to inflate); at most [`MAX_INFLATION`] times `S_ii`, so the covariance stays finite.
    pub fn missing_variance(&self, threshold: f64) -> f64 {
        if self.state_part() <= 0.0 {
            return 0.0;
        }
        let needed = self.value * self.value / threshold - self.variance;
        let most = MAX_INFLATION * self.variance;
        if needed.is_nan() {
            0.0
        } else {
            needed.clamp(0.0, most)
        }
    }
}

/// What the gate decided for one channel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// Not fresh or not finite: out of the update.
    #[default]
    Missing,
    /// Within the gate (or no gate): used.
    Used,
    /// An outlier used anyway.
    Readmitted,
    /// An outlier taken for a spike.
    Rejected,
}

impl Verdict {
    /// Whether the channel updates the estimate.
    pub fn kept(self) -> bool {
        matches!(self, Self::Used | Self::Readmitted)
    }
}

/// The gate's memory between updates.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct GateState {
    /// Re-admit a channel after this many consecutive rejections.
    pub resync_after: u32,
    /// Re-admit every outlier of an update with outliers in at least this many different
    /// directions (at least 2).
    pub jump_channels: u32,
    /// Per channel: rejections in a row.
    runs: [u32; MAX_OUTPUTS],
    /// Per channel: re-admitted and not yet back within the gate.
    resyncing: [bool; MAX_OUTPUTS],
    /// Joint gate: whole updates rejected in a row.
    joint_run: u32,
    /// Joint gate: re-admitted and not yet back within the gate.
    joint_resyncing: bool,
}

impl Default for GateState {
    fn default() -> Self {
        Self {
            resync_after: DEFAULT_RESYNC_AFTER,
            jump_channels: DEFAULT_JUMP_CHANNELS,
            runs: [0; MAX_OUTPUTS],
            resyncing: [false; MAX_OUTPUTS],
            joint_run: 0,
            joint_resyncing: false,
        }
    }
}

impl GateState {
    /// Decides every channel of one update under a per-channel gate of `threshold`.
    pub fn screen_channels(
        &mut self,
        threshold: f64,
        channels: &[Innovation],
        verdicts: &mut [Verdict; MAX_OUTPUTS],
    ) {
        // A jump counts only channels that see the state (a channel outside every state's
        // reach, S_ii = R_ii, cannot tell a disturbance from a spike), each direction once.
        let mut seen = [false; MAX_OUTPUTS];
        let mut directions = 0usize;
        for c in channels {
            let informative = c.present && c.outside(threshold) && c.state_part() > 0.0;
            if let Some(first) = seen.get_mut(c.direction).filter(|_| informative) {
                directions += usize::from(!*first);
                *first = true;
            }
        }
        let jump = directions >= self.jump_channels.max(2) as usize;
        for (i, c) in channels.iter().enumerate().take(MAX_OUTPUTS) {
            verdicts[i] = self.screen_one(i, c, threshold, jump);
        }
    }

    fn screen_one(&mut self, i: usize, c: &Innovation, threshold: f64, jump: bool) -> Verdict {
        if !c.present {
            // A missing sample neither breaks nor extends a run of rejections.
            return Verdict::Missing;
        }
        if !c.outside(threshold) {
            self.runs[i] = 0;
            self.resyncing[i] = false;
            return Verdict::Used;
        }
        if jump || self.resyncing[i] || self.runs[i] >= self.resync_after {
            self.runs[i] = 0;
            self.resyncing[i] = true;
            return Verdict::Readmitted;
        }
        self.runs[i] = self.runs[i].saturating_add(1);
        Verdict::Rejected
    }

    /// Decides a whole update under a joint gate: `outside` says whether `νᵀ S⁻¹ ν` exceeds
    /// the threshold. Returns the verdict for every present channel.
    pub fn screen_joint(&mut self, outside: bool) -> Verdict {
        if !outside {
            self.joint_run = 0;
            self.joint_resyncing = false;
            return Verdict::Used;
        }
        if self.joint_resyncing || self.joint_run >= self.resync_after {
            self.joint_run = 0;
            self.joint_resyncing = true;
            return Verdict::Readmitted;
        }
        self.joint_run = self.joint_run.saturating_add(1);
        Verdict::Rejected
    }
}

#[cfg(test)]
mod tests {
    use super::{GateState, Innovation, Verdict, MAX_INFLATION, MAX_OUTPUTS};

    fn channel(value: f64) -> Innovation {
        Innovation {
            present: true,
            value,
            variance: 2.0,
            noise: 1.0,
            direction: 0,
        }
    }

    #[test]
    fn the_missing_variance_puts_the_innovation_on_the_gate() {
        // 100 / (2 + 23) = 4.
        assert!((channel(10.0).missing_variance(4.0) - 23.0).abs() < 1e-12);
        assert_eq!(channel(1.0).missing_variance(4.0), 0.0);
        assert_eq!(channel(1e200).missing_variance(4.0), 2.0 * MAX_INFLATION);
    }

    #[test]
    fn a_channel_that_sees_no_state_is_not_inflated_nor_part_of_a_jump() {
        let blind = Innovation {
            variance: 1.0,
            direction: 1,
            ..channel(100.0)
        };
        assert_eq!(blind.missing_variance(4.0), 0.0);
        let mut g = GateState::default();
        let mut v = [Verdict::Missing; MAX_OUTPUTS];
        g.screen_channels(4.0, &[blind, channel(100.0)], &mut v);
        assert_eq!(v[..2], [Verdict::Rejected, Verdict::Rejected]);
    }

    #[test]
    fn channels_measuring_one_direction_are_one_witness_of_a_jump() {
        let twin = Innovation {
            direction: 0,
            ..channel(100.0)
        };
        let other = Innovation {
            direction: 2,
            ..channel(100.0)
        };
        let mut g = GateState::default();
        let mut v = [Verdict::Missing; MAX_OUTPUTS];
        g.screen_channels(4.0, &[channel(100.0), twin], &mut v);
        assert_eq!(v[..2], [Verdict::Rejected, Verdict::Rejected]);
        let mut g = GateState::default();
        g.screen_channels(4.0, &[channel(100.0), twin, other], &mut v);
        assert_eq!(v[..3], [Verdict::Readmitted; 3]);
    }
}
