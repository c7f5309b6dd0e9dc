//! Any backend with the statistics of a run around it: the tilt channel's statistics of every
//! cycle (with the config's push cycle and last second) and a cycle counter others may watch
//! (the progress bar). The hardware node of a robot that is files only runs its simulation
//! through this; the simulation itself applies the push.

use super::balance_stats::BalanceStats;
use crate::config::RobotConfig;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use upright_core::{CommandFrame, Hardware, SensorFrame};

/// A backend that keeps a run's tilt statistics and a cycle counter (the hardware node reports
/// both): [`Watched`].
pub trait RunWatch {
    /// Commands written so far, shared (for a progress display).
    fn counter(&self) -> Arc<AtomicU64>;
    /// The tilt statistics so far.
    fn stats(&self) -> BalanceStats;
}

/// `inner` behind [`Hardware`], measuring the tilt channel as the config's scenario says.
pub struct Watched<H> {
    inner: H,
    tilt: usize,
    push_cycle: Option<u64>,
    tail_start: u64,
    reads: u64,
    writes: Arc<AtomicU64>,
    stats: BalanceStats,
}

impl<H> Watched<H> {
    /// Wraps `inner` for a run of `cycles` cycles of `config`, whose tilt is sensor `tilt`.
    pub fn new(inner: H, config: &RobotConfig, tilt: usize, cycles: u64) -> Self {
        let rate = *config.loop_.rate_hz.get_ref();
        Self {
            inner,
            tilt,
            push_cycle: config.sim.push_at_s.map(|t| (t * rate).round() as u64),
            tail_start: cycles.saturating_sub(rate as u64),
            reads: 0,
            writes: Arc::new(AtomicU64::new(0)),
            stats: BalanceStats::default(),
        }
    }
}

impl<H> RunWatch for Watched<H> {
    fn counter(&self) -> Arc<AtomicU64> {
        self.writes.clone()
    }

    fn stats(&self) -> BalanceStats {
        self.stats
    }
}

impl<H: Hardware<NY, NU>, const NY: usize, const NU: usize> Hardware<NY, NU> for Watched<H> {
    type Error = H::Error;

    fn read(&mut self, sensors: &mut SensorFrame<NY>) -> Result<(), Self::Error> {
        self.inner.read(sensors)?;
        let tilt = sensors.values.get(self.tilt).copied().unwrap_or(0.0);
        self.stats
            .add(self.reads, tilt, self.push_cycle, self.tail_start);
        self.reads += 1;
        Ok(())
    }

    fn write(&mut self, command: &CommandFrame<NU>) -> Result<(), Self::Error> {
        self.inner.write(command)?;
        self.writes.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
}
