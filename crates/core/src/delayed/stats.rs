//! Counts of what happened to the measurements a delayed-measurement filter was given.

/// One channel's counts since the filter was built.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChannelStats {
    /// Samples put into the buffer and fused (on time or late).
    pub fused: u64,
    /// Of `fused`, samples taken before the cycle they arrived in (fused by rewinding).
    pub delayed: u64,
    /// Of `fused`, samples taken before a sample of the same channel that had already
    /// arrived (a later packet overtook them).
    pub out_of_order: u64,
    /// Samples the channel's rate says were taken but that were not fused: they never came,
    /// or came too late (those are also in `too_old`). Counted once their cycle has left the
    /// buffer, when nothing can fill the gap any more, and only between fused samples.
    pub lost: u64,
    /// Samples that arrived after their cycle had left the buffer: rejected.
    pub too_old: u64,
    /// Second samples of a channel for a cycle that already had one: rejected.
    pub duplicates: u64,
}

impl ChannelStats {
    /// Adds another channel's counts.
    fn add(&mut self, o: &Self) {
        self.fused += o.fused;
        self.delayed += o.delayed;
        self.out_of_order += o.out_of_order;
        self.lost += o.lost;
        self.too_old += o.too_old;
        self.duplicates += o.duplicates;
    }
}

/// Every channel's counts, and how much rewinding they cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DelayStats<const NY: usize> {
    /// Per channel, in the filter's channel order.
    pub channels: [ChannelStats; NY],
    /// Steps that rewound the filter to fuse a late sample.
    pub replays: u64,
    /// Cycles re-propagated by those rewinds, in all.
    pub replayed_cycles: u64,
}

impl<const NY: usize> Default for DelayStats<NY> {
    fn default() -> Self {
        Self {
            channels: [ChannelStats::default(); NY],
            replays: 0,
            replayed_cycles: 0,
        }
    }
}

impl<const NY: usize> DelayStats<NY> {
    /// The counts of all channels added together.
    pub fn total(&self) -> ChannelStats {
        let mut sum = ChannelStats::default();
        for c in &self.channels {
            sum.add(c);
        }
        sum
    }
}
