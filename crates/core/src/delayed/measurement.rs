//! A sample as it reaches the loop: which channel, what value, when it was taken.

/// One sample of one channel, stamped with the loop cycle it was taken in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Channel index, in the filter's channel order.
    pub channel: usize,
    /// Measured value, in model units.
    pub value: f64,
    /// Loop cycle the sample was taken in (the first step is cycle 1; see
    /// [`super::DelayedKalman::now`]). A sample taken `d` cycles before the one it arrives in
    /// has `taken = now - d`.
    pub taken: u64,
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepReport {
    /// The update of the current cycle, as the plain filter reports it.
    pub update: crate::kalman::UpdateReport,
    /// Samples fused this step.
    pub fused: u32,
    /// Samples rejected this step (too old or duplicates).
    pub rejected: u32,
    /// Cycles re-propagated to fuse late samples (0 when every sample was on time).
    pub replayed: u32,
}
